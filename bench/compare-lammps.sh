#!/usr/bin/env bash
# Runs LAMMPS (Debian package `lammps`) and cemdem on the same settled bed of 7,200 spheres
# (bench/reference: the LAMMPS inputs and the bed, copied from the team's reference shelf), one
# thread or process each and then two, checks that they end in the same state, and prints both
# throughputs and their ratio; frictionless (in.bench against configs/bench-lammps-bed.toml)
# and with sliding friction and rolling resistance (in.bench-friction, mu = 0.5, mu_roll = 0.1,
# against configs/bench-lammps-bed-friction.toml).
#
#   bash bench/compare-lammps.sh [steps] [repeats] [frictionless|friction|both]
#                                (defaults 5000, as in.bench, 3 and both)
#
# Each measurement is repeated, the codes taking turns, and the median is reported with the
# range: on a shared VM a single run can be off by a factor of two either way.
#
# Needs: lmp (apt-get install lammps), mpirun for the two-process LAMMPS run, and a release
# build of cemdem (cargo build --release).
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-5000}
repeats=${2:-3}
modes=${3:-both}
shared=bench/reference
cemdem=./target/release/cemdem
[ -x "$cemdem" ] || cargo build --release
command -v lmp >/dev/null || { echo "lmp not found: apt-get install -y lammps" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp "$shared/lammps/bed.data" "$shared/lammps/in.bench" "$shared/lammps/in.bench-friction" "$work/"

compare() { # lammps-input cemdem-scene state-tolerance
input=$1 scene=$2 tolerance=$3
cat > "$work/in.compare" <<LMP
include $input
write_dump all custom final.dump id x y z modify sort id format float %.17g
LMP

lammps() { # drag procs -> "particle_steps_per_s kinetic_energy_j"
  local drag=$1 procs=$2 launcher=()
  if [ "$procs" -gt 1 ]; then launcher=(mpirun --allow-run-as-root --oversubscribe -np "$procs"); fi
  (cd "$work" && "${launcher[@]}" lmp -in in.compare -var drag "$drag" -var nsteps "$steps" -var mu 0.5 -var mur 0.1 -log none -screen lammps.out >/dev/null 2>&1 || true)
  python3 - "$work/lammps.out" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
m = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", text)
if not m:
    sys.exit("LAMMPS did not finish:\n" + text[-2000:])
t, steps, atoms = float(m.group(1)), int(m.group(3)), int(m.group(4))
rows = [l.split() for l in text.splitlines() if re.match(r"^\s+\d+\s+[0-9.eE+-]+\s+[0-9.eE+-]+\s*$", l)]
ke = float(rows[-1][1]) * 1e-15  # micro units: pg um^2 / us^2 = 1e-15 J
print(atoms * steps / t, ke)
PY
}

cemdem_run() { # threads -> "particle_steps_per_s kinetic_energy_j"
  "$cemdem" bench "$scene" --steps "$steps" --threads "$1" --dump "$work/cemdem-$1.csv" --json \
    | python3 -c "import json,sys; d=json.load(sys.stdin); print(d['particle_steps_per_s'], d['kinetic_energy_j'])"
}

read -r l_exact1 ke_exact <<<"$(lammps exact 1)"
cp "$work/final.dump" "$work/lammps-exact.dump"
read -r c1 ke_c1 <<<"$(cemdem_run 1)"
cp "$work/cemdem-1.csv" "$work/cemdem-1-first.csv"
read -r c2 ke_c2 <<<"$(cemdem_run 2)"
runs=(); for ((r = 0; r < repeats; r++)); do
  read -r l_single1 _ <<<"$(lammps single 1)"
  [ "$r" -gt 0 ] && read -r l_exact1 _ <<<"$(lammps exact 1)"
  [ "$r" -gt 0 ] && read -r c1 _ <<<"$(cemdem_run 1)"
  read -r l_single2 _ <<<"$(lammps single 2)"
  read -r l_exact2 _ <<<"$(lammps exact 2)"
  [ "$r" -gt 0 ] && read -r c2 _ <<<"$(cemdem_run 2)"
  runs+=("$l_exact1 $l_exact2 $l_single1 $l_single2 $c1 $c2")
done

echo "== $input against $scene =="
python3 - "$work" "$ke_exact" "$ke_c1" "$ke_c2" "$tolerance" <<'PY'
import sys
work, ke_l, ke1, ke2, tol = sys.argv[1], *map(float, sys.argv[2:])
def lammps_positions(path):
    lines = open(path).read().splitlines()
    start = lines.index(next(l for l in lines if l.startswith("ITEM: ATOMS"))) + 1
    return {int(r.split()[0]): [float(x) * 1e-6 for x in r.split()[1:4]] for r in lines[start:]}
def cemdem_positions(path):
    rows = open(path).read().splitlines()[1:]
    return {int(r.split(",")[0]) + 1: [float(x) for x in r.split(",")[1:4]] for r in rows}
lp = lammps_positions(f"{work}/lammps-exact.dump")
cp = cemdem_positions(f"{work}/cemdem-1-first.csv")
cp2 = cemdem_positions(f"{work}/cemdem-2.csv")
dev = max(max(abs(a - b) for a, b in zip(lp[i], cp[i])) for i in lp)
print(f"same final state: kinetic energy LAMMPS {ke_l:.6e} J, cemdem {ke1:.6e} J (relative difference {abs(ke1 - ke_l) / ke_l:.2e})")
print(f"                  largest position difference {dev:.3e} m = {dev / 0.75e-6:.2e} of the smallest radius")
print(f"                  cemdem 1 vs 2 threads identical: {cp == cp2 and ke1 == ke2}")
ok = abs(ke1 - ke_l) / ke_l < tol and (tol > 1e-3 or dev < 1e-3 * 0.75e-6)
what = "positions to 1e-3 of the smallest radius" if tol <= 1e-3 else "positions not compared: frictional contacts amplify rounding"
print("state check:", "PASS" if ok else "FAIL", f"(tolerance: kinetic energy to {tol:g}, {what})")
PY
printf '%s\n' "${runs[@]}" | python3 -c '
import statistics, sys
rows = [list(map(float, l.split())) for l in sys.stdin if l.strip()]
cols = list(zip(*rows))
med = [statistics.median(c) for c in cols]
def cell(i):
    return f"{med[i]:.3e} ({min(cols[i]):.2e}-{max(cols[i]):.2e})"
print(f"\nparticle-steps/s, median of {len(rows)} turns (range)   1 thread/proc               2 threads/procs")
for name, i in [("LAMMPS drag exact", 0), ("LAMMPS drag single (fastest)", 2), ("cemdem (exact drag, recording on)", 4)]:
    print(f"{name:<40} {cell(i):>28} {cell(i + 1):>28}")
print(f"ratio of medians cemdem / LAMMPS single: {med[4] / med[2]:.2f} (1), {med[5] / med[3]:.2f} (2); "
      f"cemdem / LAMMPS exact: {med[4] / med[0]:.2f} (1), {med[5] / med[1]:.2f} (2)")
pairs = sorted(c / l for c, l in zip(cols[4], cols[2]))
print(f"ratio cemdem / LAMMPS single per turn (1 thread): " + ", ".join(f"{p:.2f}" for p in pairs))
'
}

case "$modes" in
  frictionless) compare in.bench configs/bench-lammps-bed.toml 1e-3 ;;
  friction) compare in.bench-friction configs/bench-lammps-bed-friction.toml 1e-2 ;;
  both)
    compare in.bench configs/bench-lammps-bed.toml 1e-3
    compare in.bench-friction configs/bench-lammps-bed-friction.toml 1e-2
    ;;
  *) echo "mode: frictionless, friction or both, got $modes" >&2; exit 2 ;;
esac
