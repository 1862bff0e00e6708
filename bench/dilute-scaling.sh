#!/usr/bin/env bash
# Throughput against the number of particles on freshly inserted (dilute) beds: clinker of
# uniform radius 0.8-7.5 um at solid fraction 0.2 in a box 600 um high, whose square footprint
# grows with N, between walls, with the paper's adhesion and contact, benchmarked on 1 thread
# without recording. It complements bench/scaling.sh (settled beds): here few particles touch,
# the state is read once per step, and the cost per particle shows the caches' effect alone.
#
#   bash bench/dilute-scaling.sh          (BENCHMARKS.md, "Dilute beds")
set -euo pipefail
cd "$(dirname "$0")/.."
cemdem=${CEMDEM:-./target/release/cemdem}
[ -x "$cemdem" ] || cargo build --release
work=recordings/dilute
mkdir -p "$work"

# scene N: the footprint side from N times the mean volume of a sphere of uniform radius in
# [0.8, 7.5] um, 4/3 pi (7.5^4 - 0.8^4) / (4 (7.5 - 0.8)) um^3, over 0.2 of the 600 um height.
scene() {
  local side
  side=$(python3 -c "import math; v = 4 / 3 * math.pi * (7.5**4 - 0.8**4) / (4 * 6.7); print(f'{math.sqrt($1 * v / (0.2 * 600.0)):.1f}')")
  sed -e "s/^name = \"quick\"/name = \"dilute-$1\"/" \
      -e "s/^size_um = \[70.0, 70.0, 150.0\]/size_um = [$side, $side, 600.0]/" \
      -e '/^\[\[particles\]\]/,$d' configs/quick.toml > "$work/dilute-$1.toml"
  cat >> "$work/dilute-$1.toml" <<EOF
[[particles]]
material = "clinker"
count = $1
radius = { distribution = "uniform", min_um = 0.8, max_um = 7.5 }

[time]
duration_s = 1.0
EOF
}

echo "| particles | steps | particle-steps/s, whole run | ns per particle-step, forces and integration | us per step: neighbours, forces, integration | pairs per particle | engine bytes per particle | peak RSS per particle |"
echo "| ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: |"
# CASES="N STEPS;..." picks other sizes.
IFS=';' read -ra cases <<< "${CASES:-1000 5000;10000 2000;100000 200;1000000 40}"
for case in "${cases[@]}"; do
  read -r n steps <<< "$case"
  scene "$n"
  "$cemdem" bench "$work/dilute-$n.toml" --no-record --threads 1 --steps "$steps" --json > "$work/bench-$n.json"
  python3 bench/table-row.py "$work/bench-$n.json" --rss
done
