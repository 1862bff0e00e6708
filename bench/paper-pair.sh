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
# run's wall time, piece by piece, is in <piece>.seconds (for a piece that was killed, the time
# from its <piece>.start to its file's last write, filled in at the next call). Low priority
# (nice 19), each on THREADS threads (default 1; the recordings are the same bits whatever the
# count, so a run may change it between pieces); RUNS names the runs to advance, in order
# (default "plain adhesive"; RUNS=adhesive and RUNS=plain run the two side by side).
#
#   bash bench/paper-pair.sh --checkpoint NAME
#
# copies each run's last frame so far to recordings/checkpoints/NAME/<run>.mcap (committed, 2.4 MB
# each for the frictional pair, with <run>.seconds, its wall time so far): a run whose working
# folder is gone (a new machine, a fresh clone) continues from its checkpoint, bit for bit, and
# counts its time.
set -euo pipefail
cd "$(dirname "$0")/.."
checkpointing=no
if [ "${1:-}" = --checkpoint ]; then checkpointing=yes; shift; fi
name=${1:?usage: bash bench/paper-pair.sh NAME [KEY=VALUE ...] or bash bench/paper-pair.sh --checkpoint NAME}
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
runs=${RUNS:-plain adhesive}
for kind in $runs; do
  [[ "$kind" =~ ^(plain|adhesive)$ ]] || { echo "RUNS: plain and/or adhesive, not '$kind'" >&2; exit 2; }
done
work=recordings/paper-runs/$name
out=recordings/paper/$name
saved=recordings/checkpoints/$name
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

end_time() { # recording -> the simulated time of its last frame, as `cemdem info` prints it
  "$cemdem" info "$1" 2>/dev/null | awk '$1 == "sim" { print $(NF - 1) }'
}

killed_seconds() { # base -> writes the .seconds of its pieces that were killed running
  local k=0 p
  while [ -e "$(piece "$1" "$k")" ]; do
    p=$(piece "$1" "$k")
    if [ ! -e "$p.seconds" ] && [ -e "$p.start" ] && ! pgrep -f -- "--out $p" > /dev/null; then
      echo $(( $(stat -c %Y "$p") - $(cat "$p.start") )) > "$p.seconds"
    fi
    k=$((k + 1))
  done
}

wall_so_far() { # base -> the run's wall time [s]: its pieces', a running one's until now
  local k=0 p total
  total=$( (cat "$1"*.seconds 2>/dev/null || true) | awk '{ s += $1 } END { print s + 0 }')
  while [ -e "$(piece "$1" "$k")" ]; do
    p=$(piece "$1" "$k")
    if [ ! -e "$p.seconds" ] && [ -e "$p.start" ]; then total=$(( total + $(date +%s) - $(cat "$p.start") )); fi
    k=$((k + 1))
  done
  echo "$total"
}

last_piece() { # base -> its last piece that holds a frame (nothing if none does)
  local n
  n=$(pieces "$1")
  while [ "$n" -gt 0 ] && [ "$(frames "$(piece "$1" $((n - 1)))")" -eq 0 ]; do n=$((n - 1)); done
  [ "$n" -gt 0 ] && piece "$1" $((n - 1))
  return 0
}

# A signal to the script (a scheduler's SIGTERM, a closed terminal) reaches the run too, which
# then ends its recording as on Ctrl-C; the next call continues from its last frame.
child=
on_signal() {
  if [ -n "$child" ]; then kill -INT "$child" 2>/dev/null || true; wait "$child" || true; fi
  exit 130
}
trap on_signal INT TERM HUP

run() { # kind scene-and-sets...
  local kind=$1 base=$work/$1; shift
  while true; do
    local n last next start cmd
    n=$(pieces "$base")
    # A piece killed before its first frame holds nothing to continue from.
    while [ "$n" -gt 0 ] && [ "$(frames "$(piece "$base" $((n - 1)))")" -eq 0 ]; do
      last=$(piece "$base" $((n - 1)))
      rm -f "$last" "$last.txt" "$last.seconds" "$last.start"
      n=$((n - 1))
    done
    killed_seconds "$base"
    next=$(piece "$base" "$n")
    if [ "$n" -eq 0 ] && [ -e "$saved/$kind.mcap" ]; then
      echo "$kind: continuing from $saved/$kind.mcap" >&2
      cp "$saved/$kind.seconds" "$base.checkpoint.seconds"
      cmd=(--resume "$saved/$kind.mcap")
    elif [ "$n" -eq 0 ]; then
      cmd=("$@" "${extra[@]}")
    else
      last=$(piece "$base" $((n - 1)))
      if [ "$(ended "$last")" = finished ]; then return; fi
      cmd=(--resume "$last")
    fi
    echo "$kind: $next" >&2
    start=$(date +%s)
    echo "$start" > "$next.start"
    nice -n 19 "$cemdem" run --threads "$threads" --quiet --out "$next" "${cmd[@]}" > "$next.txt" 2>&1 &
    child=$!
    wait "$child" || true
    child=
    echo $(( $(date +%s) - start )) > "$next.seconds"
    case "$(ended "$next")" in
      finished) ;;
      aborted) echo "$next stopped before 4 s (see $next.txt); run the script again to continue" >&2; exit 1 ;;
      *) echo "$next holds no end: see $next.txt" >&2; exit 1 ;;
    esac
  done
}

if [ "$checkpointing" = yes ]; then
  mkdir -p "$saved"
  for kind in plain adhesive; do
    killed_seconds "$work/$kind"
    last=$(last_piece "$work/$kind")
    [ -n "$last" ] || { echo "$kind: no frame yet in $work" >&2; continue; }
    # Copied anew, the same frame would be new bytes (the header names a temporary file).
    if [ -e "$saved/$kind.mcap" ] && [ "$(end_time "$saved/$kind.mcap")" = "$(end_time "$last")" ]; then
      echo "$kind: $saved/$kind.mcap holds its last frame already"
      continue
    fi
    rm -f "$saved/$kind.mcap"
    "$cemdem" run --resume "$last" --steps 0 --quiet --out "$saved/$kind.mcap" > /dev/null 2>&1
    wall_so_far "$work/$kind" > "$saved/$kind.seconds"
    echo "$kind: $saved/$kind.mcap, $(cat "$saved/$kind.seconds") s of wall time, from $last"
  done
  exit 0
fi

for kind in $runs; do
  if [ "$kind" = plain ]; then run plain "${plain[@]}"; else run adhesive "${adhesive[@]}"; fi
done
p=$(last_piece "$work/plain")
a=$(last_piece "$work/adhesive")
for last in "plain:$p" "adhesive:$a"; do
  kind=${last%%:*} last=${last#*:}
  if [ -z "$last" ] || [ "$(ended "$last")" != finished ]; then
    echo "$kind has not reached 4 s: RUNS=$kind bash bench/paper-pair.sh $name continues it" >&2
    exit 0
  fi
done
mkdir -p "$out"
final=("$out/paper-$name.mcap" "$out/paper-$name-no-adhesion.mcap")
for pair in "adhesive:$a:${final[0]}" "plain:$p:${final[1]}"; do
  IFS=: read -r kind last dest <<< "$pair"
  [ -e "$dest" ] && continue
  # A checkpoint at the run's end is its final frame already: moved, not copied anew, it stays
  # the same object in git's history.
  if [ -e "$saved/$kind.mcap" ] && [ "$(end_time "$saved/$kind.mcap")" = "$(end_time "$last")" ]; then
    mv "$saved/$kind.mcap" "$dest"
  else
    "$cemdem" run --resume "$last" --steps 0 --quiet --out "$dest" > /dev/null
  fi
done
rm -rf "$saved"  # the final frames stand for the checkpoints now
"$cemdem" replay "${final[@]}" --zmin 0 --zmax 250 --json > "$out/packing.json"
rm -f "$out/packing.png"
"$cemdem" replay recordings/paper/paper.mcap recordings/paper/paper-no-adhesion.mcap \
  "${final[@]}" --zmin 0 --zmax 250 --plot "$out/packing.png"
for kind in adhesive plain; do
  total=$(wall_so_far "$work/$kind")
  echo "$kind: $total s of wall time, $(ls "$work/$kind"*.mcap | wc -l) pieces on this machine"
done
"$cemdem" replay "${final[@]}" --zmin 0 --zmax 250
