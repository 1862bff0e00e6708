#!/usr/bin/env bash
# What the live Rerun stream costs the paper scene: `cemdem bench` runs configs/paper.toml
# twice in one process, the two taking turns one frame interval at a time, one side streaming
# live (to an .rrd file, as `cemdem run --rrd` does: the same logging as a viewer, without a
# network), the other not, and prints the ratio of their times per step.
#
#   bash bench/live-cost.sh [rate_hz] [warmup_steps] [steps]   (defaults 10, 200000, 250000)
#
# The warm-up (untimed, unstreamed) brings the bed into settling, with contacts; the frame
# interval is cut to 1 ms of simulated time (25,000 steps) so that the timed steps fall into
# ten slices per side. Both sides run the same modified copy of the scene.
set -euo pipefail
cd "$(dirname "$0")/.."
rate=${1:-10}
warmup=${2:-200000}
steps=${3:-250000}
cemdem=./target/release/cemdem
[ -x "$cemdem" ] || cargo build --release
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sed 's/^frame_interval_s = .*/frame_interval_s = 0.001/' configs/paper.toml > "$work/paper.toml"
grep -q '^frame_interval_s = 0.001$' "$work/paper.toml"
"$cemdem" bench "$work/paper.toml" --against "$work/paper.toml" --live-rate "$rate" \
  --warmup "$warmup" --steps "$steps"
