#!/usr/bin/env bash
# The error of a speed option as a difference of ensemble means: the quick scene run to
# settling for several seeds at the reference settings and with the option; per level, the
# difference of the mean packing densities and its standard error.
#
#   bash bench/ensemble-error.sh "mass_scale = 100.0" [seeds]
set -euo pipefail
cd "$(dirname "$0")/.."
option=$1
seeds=${2:-6}
cemdem=./target/release/cemdem
[ -x "$cemdem" ] || cargo build --release
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for s in $(seq 1 "$seeds"); do
  for kind in reference option; do
    extra=""
    [ "$kind" = option ] && extra="$option"
    sed -e "s/^seed = 7/seed = $s/" -e "s/^duration_s = 1.0/duration_s = 1.0\n$extra/" configs/quick.toml > "$work/$kind-$s.toml"
    "$cemdem" run "$work/$kind-$s.toml" --out "$work/$kind-$s.mcap" --quiet --threads 1 --json > "$work/$kind-$s.json"
    "$cemdem" replay "$work/$kind-$s.mcap" --zmin 0 --zmax 84 --json > "$work/$kind-$s.replay.json"
  done
done
python3 - "$work" "$seeds" "$option" <<'PY'
import json, math, sys
work, n, option = sys.argv[1], int(sys.argv[2]), sys.argv[3]
def runs(kind):
    return [(json.load(open(f"{work}/{kind}-{s}.json")), json.load(open(f"{work}/{kind}-{s}.replay.json"))) for s in range(1, n + 1)]
ref, opt = runs("reference"), runs("option")
wall = lambda rs: sum(r[0]["wall_time_s"] for r in rs) / len(rs)
print(f"option: {option}; {n} seeds each; mean wall time {wall(ref):.2f} s (reference), {wall(opt):.2f} s (option), speed-up {wall(ref) / wall(opt):.1f}")
print(f"{'level':>5} {'phi ref':>8} {'phi opt':>8} {'diff':>8} {'std err':>8}")
for k in range(7):
    a = [r[1]["levels"][k]["packing_density"] for r in ref]
    b = [r[1]["levels"][k]["packing_density"] for r in opt]
    ma, mb = sum(a) / n, sum(b) / n
    va = sum((x - ma) ** 2 for x in a) / (n - 1)
    vb = sum((x - mb) ** 2 for x in b) / (n - 1)
    print(f"{k + 1:>5} {ma:>8.4f} {mb:>8.4f} {mb - ma:>8.4f} {math.sqrt(va / n + vb / n):>8.4f}")
PY
