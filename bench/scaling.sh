#!/usr/bin/env bash
# Throughput against the number of particles on settled adhesive beds made by cemdem: the quick
# scene (200 particles, 70 x 70 um) is run until it settles, its last frame exported as a start
# CSV, and tiled side by side into periodic beds of 1,000 to 1,000,000 particles, each then
# benchmarked for a fixed number of steps on 1 thread (and on 1..N threads at 100,000).
#
#   bash bench/scaling.sh [max-threads]
set -euo pipefail
cd "$(dirname "$0")/.."
threads=${1:-$(nproc)}
cemdem=./target/release/cemdem
[ -x "$cemdem" ] || cargo build --release
work=recordings/scaling
mkdir -p "$work"
if [ ! -f "$work/bed.csv" ]; then
  rm -f "$work/quick.mcap"
  "$cemdem" run configs/quick.toml --out "$work/quick.mcap" --quiet > /dev/null
  "$cemdem" replay "$work/quick.mcap" --export-start "$work/bed.csv" > /dev/null
fi

# tile NX NY: the bed repeated NX x NY times across its 70 x 70 um footprint.
tile() {
  python3 - "$work/bed.csv" "$1" "$2" "$work/bed-$1x$2.csv" <<'PY'
import sys
src, nx, ny, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
lines = open(src).read().split("\n")
header, rows = lines[0], [l.split(",") for l in lines[1:] if l]
with open(out, "w") as f:
    f.write(header + "\n")
    for i in range(nx):
        for j in range(ny):
            for r in rows:
                x, y = float(r[0]) + 70e-6 * i, float(r[1]) + 70e-6 * j
                f.write(",".join([repr(x), repr(y)] + r[2:]) + "\n")
PY
  sed -e "s|^size_um = \[70.0, 70.0, 150.0\]|size_um = [$((70 * $1)).0, $((70 * $2)).0, 150.0]\nperiodic_sides = true\n\n[start]\ncsv = \"bed-$1x$2.csv\"|" \
      -e "s/^name = \"quick\"/name = \"settled-bed-$1x$2\"/" -e '/^\[settle\]/,$d' configs/quick.toml > "$work/bed-$1x$2.toml"
}

echo "| particles | steps | particle-steps/s, whole run | ns per particle-step, forces and integration | us per step: neighbours, forces, integration | pairs per particle | engine bytes per particle |"
echo "| ---: | ---: | ---: | ---: | --- | ---: | ---: |"
# CASES="NX NY STEPS;..." picks other sizes.
IFS=";" read -ra cases <<< "${CASES:-5 1 20000;10 5 4000;25 20 600;100 50 60}"
for case in "${cases[@]}"; do
  read -r nx ny steps <<< "$case"
  tile "$nx" "$ny"
  "$cemdem" bench "$work/bed-${nx}x${ny}.toml" --no-record --threads 1 --steps "$steps" --json > "$work/bench-${nx}x${ny}.json"
  python3 bench/table-row.py "$work/bench-${nx}x${ny}.json"
done

echo
echo "| threads (100,000 particles) | particle-steps/s, whole run |"
echo "| ---: | ---: |"
for t in $(seq 1 "$threads"); do
  "$cemdem" bench "$work/bed-25x20.toml" --no-record --threads "$t" --steps 600 --json > "$work/threads-$t.json"
  python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(f\"| {d['threads']} | {d['particle_steps_per_s']:.3e} |\")" "$work/threads-$t.json"
done
