#!/usr/bin/env bash
# Speed against error on the quick scene (200 adhesive particles, radius 5-7.5 um): each speed
# option against the reference settings, run to settling. The error is the largest difference
# of the packing density over the seven levels of a fixed height range (0-84 um) against the
# reference run; a second seed at the reference settings gives the noise floor, the error that
# a different random packing alone makes.
#
#   bash bench/speed-vs-error.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cemdem=./target/release/cemdem
[ -x "$cemdem" ] || cargo build --release
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

variant() { # name, then sed expressions applied to configs/quick.toml
  local name=$1; shift
  sed "$@" configs/quick.toml > "$work/$name.toml"
  "$cemdem" run "$work/$name.toml" --out "$work/$name.mcap" --quiet --threads 1 --json > "$work/$name.json"
  "$cemdem" replay "$work/$name.mcap" --zmin 0 --zmax 84 --json > "$work/$name.replay.json"
  echo "$name"
}

names=()
names+=("$(variant reference -e 's/^seed = 7/seed = 7/')")
names+=("$(variant other-seed -e 's/^seed = 7/seed = 8/')")
names+=("$(variant safety-5 -e 's/^duration_s = 1.0/duration_s = 1.0\nsafety_factor = 5.0/')")
names+=("$(variant safety-20 -e 's/^duration_s = 1.0/duration_s = 1.0\nsafety_factor = 20.0/')")
names+=("$(variant cutoff-10pc -e 's/^\[time\]/[adhesion]\ncutoff_weight_fraction = 0.1\n\n[time]/')")
names+=("$(variant cutoff-0.1pc -e 's/^\[time\]/[adhesion]\ncutoff_weight_fraction = 0.001\n\n[time]/')")
names+=("$(variant skin-1um -e 's/^\[time\]/[neighbours]\nskin_um = 1.0\n\n[time]/')")
names+=("$(variant mass-10 -e 's/^duration_s = 1.0/duration_s = 1.0\nmass_scale = 10.0/')")
names+=("$(variant mass-100 -e 's/^duration_s = 1.0/duration_s = 1.0\nmass_scale = 100.0/')")
names+=("$(variant mass-1000 -e 's/^duration_s = 1.0/duration_s = 1.0\nmass_scale = 1000.0/')")

python3 - "$work" "${names[@]}" <<'PY'
import json, sys
work, names = sys.argv[1], sys.argv[2:]
load = lambda n, ext: json.load(open(f"{work}/{n}.{ext}"))
ref = [l["packing_density"] for l in load("reference", "replay.json")["levels"]]
print(f"{'option':<14} {'wall [s]':>9} {'steps':>9} {'dt [s]':>10} {'end':>9} {'t_end [s]':>9} {'max |dphi|':>10} {'levels 1-3':>10} {'Z':>6}")
for n in names:
    run, rep = load(n, "json"), load(n, "replay.json")
    phi = [l["packing_density"] for l in rep["levels"]]
    err = max(abs(a - b) for a, b in zip(phi, ref))
    low = max(abs(a - b) for a, b in zip(phi[:3], ref[:3]))
    print(f"{n:<14} {run['wall_time_s']:>9.2f} {run['steps']:>9} {run['dt_s']:>10.3e} {run['end']:>9} {run['sim_time_s']:>9.4f} {err:>10.4f} {low:>10.4f} {rep['mean_coordination']:>6.2f}")
PY
