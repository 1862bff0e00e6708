#!/usr/bin/env bash
# The paper pair (README "Reproducing the paper"): the full scene, 4 s with adhesion and 4 s
# without, with the README's speed options and any further --set values, run or continued to
# the scene's duration, then its final frames, their replay and the Figure 4 drawing.
#
#   bash bench/paper-pair.sh NAME [KEY=VALUE ...]
#   bash bench/paper-pair.sh friction contact.sliding_friction=0.5 contact.rolling_friction=0.1
#
# The runs go to recordings/paper-runs/NAME/ (git-ignored) as pieces adhesive.mcap,
# adhesive.1.mcap, ...: a run that was interrupted or killed (its machine gone) continues from
# its last piece's last frame at the next call, bit for bit as if it had not stopped. Once both
# have reached 4 s, their last frames go to recordings/paper/NAME/ as paper-NAME.mcap and
# paper-NAME-no-adhesion.mcap (committed, beside the frictionless pair of recordings/paper/),
# with packing.json drawn from them and packing.png from them and the frictionless pair. Each
# run's wall time, piece by piece, is in <piece>.seconds. Low priority (nice 19), the run
# without adhesion first, each on THREADS threads (default 1; the recordings are the same bits
# whatever the count, so a run may change it between pieces).
set -euo pipefail
cd "$(dirname "$0")/.."
name=${1:?usage: bash bench/paper-pair.sh NAME [KEY=VALUE ...]}
shift
[[ "$name" =~ ^[a-z0-9-]+$ ]] || { echo "NAME: lower-case letters, digits and '-', not '$name'" >&2; exit 2; }
extra=()
for kv in "$@"; do
  [[ "$kv" == *=* ]] || { echo "'$kv': give KEY=VALUE, as contact.sliding_friction=0.5" >&2; exit 2; }
  extra+=(--set "$kv")
done
cemdem=${CEMDEM:-./target/release/cemdem}
threads=${THREADS:-1}
[[ "$threads" =~ ^[1-9][0-9]*$ ]] || { echo "THREADS: a positive whole number, not '$threads'" >&2; exit 2; }
[ -x "$cemdem" ] || cargo build --release
work=recordings/paper-runs/$name
out=recordings/paper/$name
mkdir -p "$work"

# The README's options for each run (its "Reproducing the paper" commands).
common=(--set neighbours.skin_um=1.0 --set watchdog.max_overlap_over_rmin=0.9)
adhesive=(configs/paper.toml --set time.stokes_time_floor_s=2.04e-5 --set time.dt_s=2.722026596291578e-7
          --set time.damping_velocity=half_step "${common[@]}")
plain=(configs/paper-no-adhesion.toml --set time.stokes_time_floor_s=6.53e-4 --set time.dt_s=1.53e-6 "${common[@]}")

piece() { # base k -> the run's k-th piece: base.mcap, base.1.mcap, ...
  if [ "$2" -eq 0 ]; then echo "$1.mcap"; else echo "$1.$2.mcap"; fi
}

pieces() { # base -> how many pieces the run has
  local k=0
  while [ -e "$(piece "$1" "$k")" ]; do k=$((k + 1)); done
  echo "$k"
}

ended() { # recording -> finished, aborted or no (killed: "no end event")
  "$cemdem" info "$1" 2>/dev/null | awk '$1 == "ended" { sub(":", "", $2); print $2 }'
}

frames() { # recording -> its number of complete frames (0 if it cannot be read)
  "$cemdem" info "$1" 2>/dev/null | awk '$1 == "frames" { n = $2 } END { print n + 0 }'
}

run() { # kind scene-and-sets...
  local kind=$1 base=$work/$1; shift
  while true; do
    local n last next start cmd
    n=$(pieces "$base")
    # A piece killed before its first frame holds nothing to continue from.
    while [ "$n" -gt 0 ] && [ "$(frames "$(piece "$base" $((n - 1)))")" -eq 0 ]; do
      last=$(piece "$base" $((n - 1)))
      rm -f "$last" "$last.txt" "$last.seconds"
      n=$((n - 1))
    done
    next=$(piece "$base" "$n")
    if [ "$n" -eq 0 ]; then
      cmd=("$@" "${extra[@]}")
    else
      last=$(piece "$base" $((n - 1)))
      if [ "$(ended "$last")" = finished ]; then echo "$last"; return; fi
      cmd=(--resume "$last")
    fi
    echo "$kind: $next" >&2
    start=$(date +%s)
    nice -n 19 "$cemdem" run --threads "$threads" --quiet --out "$next" "${cmd[@]}" > "$next.txt" 2>&1 || true
    echo $(( $(date +%s) - start )) > "$next.seconds"
    case "$(ended "$next")" in
      finished) ;;
      aborted) echo "$next stopped before 4 s (see $next.txt); run the script again to continue" >&2; exit 1 ;;
      *) echo "$next holds no end: see $next.txt" >&2; exit 1 ;;
    esac
  done
}

# The short run first: it is done while the long one is still under way.
p=$(run plain "${plain[@]}")
a=$(run adhesive "${adhesive[@]}")
mkdir -p "$out"
final=("$out/paper-$name.mcap" "$out/paper-$name-no-adhesion.mcap")
for pair in "$a:${final[0]}" "$p:${final[1]}"; do
  [ -e "${pair#*:}" ] || "$cemdem" run --resume "${pair%%:*}" --steps 0 --quiet --out "${pair#*:}"
done
"$cemdem" replay "${final[@]}" --zmin 0 --zmax 250 --json > "$out/packing.json"
rm -f "$out/packing.png"
"$cemdem" replay recordings/paper/paper.mcap recordings/paper/paper-no-adhesion.mcap \
  "${final[@]}" --zmin 0 --zmax 250 --plot "$out/packing.png"
for kind in adhesive plain; do
  total=$(cat "$work/$kind"*.seconds 2>/dev/null | awk '{ s += $1 } END { print s + 0 }')
  echo "$kind: $total s of wall time in $(ls "$work/$kind"*.mcap | wc -l) pieces"
done
"$cemdem" replay "${final[@]}" --zmin 0 --zmax 250
