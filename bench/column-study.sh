#!/usr/bin/env bash
# A reduced scene for the study of what halves the packing (issue 23, item 0): the paper
# scene's column. The full scene with its cross-section cut from 100 x 100 um to 40 x 40 um and
# its particle counts by the same 6.25 (1,037 clinker, 75 limestone, 7 quartz: 1,119), so that
# the height, the insertion fill, the levels and the settling path are the full scene's, and
# only the lateral extent differs (walls 40 um apart against 100). Each seed runs with and
# without adhesion for the paper's 4 s, with the speed options of README "Reproducing the
# paper" (with adhesion the half Stokes time floor and the half-step damping velocity; without,
# the 16x floor), and gives the ratio of the packing of the lowest three of seven levels of the
# 0-250 um box, to compare with the full scene's 0.749; Z* is the mean coordination without
# rattlers.
#
#   bash bench/column-study.sh [seeds]      (default 1-3; pieces A-B or A joined by commas)
#
# Resumable: a seed's recording is reused when it exists. Runs at the lowest priority. The
# table (per seed, then the mean ratio with its standard error) goes to stdout and to
# docs/column-study.txt (committed); the rows of that file for seeds not run this time (their
# recordings, git-ignored, may be gone) are kept, and the mean is over every row.
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-1-3}
seed_list=()
for piece in ${seeds//,/ }; do
  case "$piece" in
    *-*) seed_list+=($(seq "${piece%-*}" "${piece#*-}")) ;;
    *) seed_list+=("$piece") ;;
  esac
done
cemdem=${CEMDEM:-./target/release/cemdem}
[ -x "$cemdem" ] || cargo build --release
work=recordings/column-study
mkdir -p "$work"
column=(--set 'box.size_um=[40.0, 40.0, 250.0]' --set particles.0.count=1037 --set particles.1.count=75
  --set particles.2.count=7 --set neighbours.skin_um=1.0 --set watchdog.max_overlap_over_rmin=0.9)
# The full run's step (README): Eq 28's for the floor's masses, past the cluster bound that caps
# the automatic step now, hence given.
adhesive=(--set time.stokes_time_floor_s=2.04e-5 --set time.dt_s=2.722026596291578e-7 --set time.damping_velocity=half_step)
plain=(--set time.stokes_time_floor_s=6.53e-4 --set time.dt_s=1.53e-6)

run() { # scene out extra-sets...
  local scene=$1 out=$2
  shift 2
  # Done when its recording ends with the run's end (a run stopped midway ends without one).
  [ -s "$out" ] && "$cemdem" info "$out" 2>/dev/null | grep -q '^ended       finished' && return
  rm -f "$out"
  local t0=$SECONDS
  nice -n 19 "$cemdem" run "$scene" --threads 1 --quiet --out "$out" "${column[@]}" "$@" > "$out.txt"
  echo "$((SECONDS - t0))" > "$out.seconds"
}

for s in "${seed_list[@]}"; do
  run configs/paper.toml "$work/adhesive-$s.mcap" --set seed="$s" "${adhesive[@]}"
  run configs/paper-no-adhesion.toml "$work/plain-$s.mcap" --set seed="$s" "${plain[@]}"
done

previous=$(cat docs/column-study.txt 2>/dev/null || true)
python3 - "$work" "$cemdem" "$previous" "${seed_list[@]}" <<'EOF' | tee docs/column-study.txt
import json, math, os, subprocess, sys
work, cemdem, previous, seeds = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
kept = {}
for line in previous.splitlines():
    cells = line.split()
    if len(cells) == 8 and cells[0].isdigit() and cells[0] not in seeds:
        kept[int(cells[0])] = line
def lowest3(path):
    out = subprocess.run([cemdem, "replay", path, "--zmin", "0", "--zmax", "250", "--json"],
                         check=True, capture_output=True, text=True).stdout
    r = json.loads(out)
    phi = [l["packing_density"] for l in r["levels"][:3]]
    return sum(phi) / 3, r["structure"]["mean_coordination"], r["structure"]["mean_coordination_without_rattlers"]
print(f"{'seed':>4} {'phi adh':>8} {'phi no':>8} {'ratio':>6} {'Z* adh':>6} {'Z* no':>6} {'wall adh [s]':>12} {'wall no [s]':>11}")
rows = {s: (float(line.split()[3]), line) for s, line in kept.items()}
for s in seeds:
    a, _, za = lowest3(f"{work}/adhesive-{s}.mcap")
    p, _, zp = lowest3(f"{work}/plain-{s}.mcap")
    wall = lambda n: open(f"{work}/{n}-{s}.mcap.seconds").read().strip() if os.path.exists(f"{work}/{n}-{s}.mcap.seconds") else "-"
    rows[int(s)] = (a / p, f"{s:>4} {a:8.3f} {p:8.3f} {a / p:6.3f} {za:6.2f} {zp:6.2f} {wall('adhesive'):>12} {wall('plain'):>11}")
ratios = []
for s in sorted(rows):
    ratios.append(rows[s][0])
    print(rows[s][1])
n = len(ratios)
mean = sum(ratios) / n
se = math.sqrt(sum((r - mean) ** 2 for r in ratios) / (n - 1) / n) if n > 1 else float("nan")
print(f"mean ratio over the lowest three of seven levels: {mean:.3f} +- {se:.3f} (standard error, {n} seeds); full scene 0.749")
EOF
