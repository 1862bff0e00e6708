#!/usr/bin/env bash
# Speed against error on the reduced paper scene (configs/paper-reduced.toml: the paper's mix
# and physics, 448 particles, 1 s): every speed option against the reference at the paper's
# own settings (dt = 4e-8 s), run for the same seeds. Per option it reports
#   - the time step, the wall time and the speed-up over the reference (floor-Nx: the Stokes
#     time floor at N times the largest particle's own relaxation time, 4.08e-5 s),
#   - (a) the error of the finest pair's overlap history against Eq 23 (cemdem bench
#     --overlap-history), relative to the final overlap,
#   - (b) the packing error: per level of seven over 0-100 um, the mean over seeds of the
#     difference to the reference run of the same seed, with its standard error; the largest
#     over the levels, and the mean over the lowest three (the paper's bed).
# Runs are kept in recordings/study/ and reused when their command is unchanged; delete that
# folder after changing the engine. The table goes to stdout and recordings/study/study.json,
# the plot to docs/speed-vs-error.png (examples/speed_vs_error_plot.rs).
#
# With `no-adhesion` the same study runs without van der Waals and double layer (the paper's
# comparison run), into recordings/study-no-adhesion/ and docs/speed-vs-error-no-adhesion.png.
# Its options are those the paper runs use, with the time step fixed as there: the scene's own
# limit without adhesion is c = 10 on the contact itself, where the scheme is stable but the
# finest pair's restitution is far from e (BENCHMARKS.md). It has no Eq 23 column: Eq 23 is the
# adhesive pair's history, the same for both runs at the same dt and floor.
#
# With `friction` the adhesive study runs with sliding friction 0.5 and rolling resistance 0.1
# on every contact and wall (the packing study's point of both, bench/packing-study.py), for the
# options the packing study and the paper pair use, into recordings/study-friction/ and
# docs/speed-vs-error-friction.png: friction may change what added inertia costs. Beside them
# the 16x floor with the half step, the quarter and eighth floors (a half and a quarter of the
# inertia the half floor adds, at
# their automatic steps, the close-packed cluster bound) and the reference's own settings
# with the half-step damping velocity, which tell the cost of the added inertia from that of
# the damping velocity, and the half floor at the reference's step, which tells it from that of
# the step. With
# `friction-no-adhesion` the same without adhesion (recordings/study-friction-no-adhesion/).
#
# Seeds are 1..N, or pieces joined by commas, each a seed A or the seeds A to B as A-B
# (1-2,7-34). OPTIONS="floor-1x reference" runs only those options (the reference always
# runs: the errors are differences to it), for example to add seeds to one option's
# statistics without running the others again.
#
#   bash bench/reduced-paper-study.sh [N | A-B,C,...] [no-adhesion | friction | friction-no-adhesion]
#   (BENCHMARKS.md: 6, and 7-22)
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-4}
[[ "$seeds" =~ ^[0-9]+$ ]] && seeds="1-$seeds"
seed_list=()
for piece in ${seeds//,/ }; do
  case "$piece" in
    *-*) a=${piece%-*} b=${piece#*-} ;;
    *) a=$piece b=$piece ;;
  esac
  if ! [[ "$a" =~ ^[0-9]+$ && "$b" =~ ^[0-9]+$ ]] || [ "$a" -lt 1 ] || [ "$b" -lt "$a" ]; then
    echo "seeds: give N (seeds 1 to N), or pieces A-B or A joined by commas with 1 <= A <= B, not '$seeds'" >&2
    exit 2
  fi
  seed_list+=($(seq "$a" "$b"))
done
# A seed named twice would count its pair twice in the statistics.
seed_list=($(printf '%s\n' "${seed_list[@]}" | sort -nu))
variant=${2:-}
cemdem=${CEMDEM:-./target/release/cemdem}
[ -x "$cemdem" ] || cargo build --release
scene=configs/paper-reduced.toml

# name, then the --set overrides of the option. The steps are Eq 28's for each option's masses,
# the automatic step when the study ran; the automatic step is now capped at the close-packed
# cluster bound (about half of these with the predicted damping velocity), so they are given.
# The reference runs last, the slowest options before it: the others show their results first.
# c = 5 is not among them: cemdem refuses it (the integrator's stability limit for the damped
# contacts of e = 0.01 needs c >= 9.99); BENCHMARKS.md gives its four seeds run before that.
case "$variant" in
  "" | no-adhesion | friction | friction-no-adhesion) ;;
  *)
    echo "usage: bash bench/reduced-paper-study.sh [N | A-B,C,...] [no-adhesion | friction | friction-no-adhesion]" >&2
    exit 2
    ;;
esac
work=recordings/study${variant:+-$variant}
plot=docs/speed-vs-error${variant:+-$variant}.png
common=()
if [[ "$variant" == friction* ]]; then
  common+=(--set contact.sliding_friction=0.5 --set contact.rolling_friction=0.1)
fi
if [ "$variant" = friction ]; then
# The 1x and 16x floors' steps are past the double-layer wall's bound, as below; the 16x floor
# is the frictionless runs' option (README "Reproducing the paper"), with the half step.
options=(
  "floor-16x-skin-1um-half-step|time.stokes_time_floor_s=6.53e-4 time.dt_s=1.53e-6 neighbours.skin_um=1.0 watchdog.max_overlap_over_rmin=0.9 time.allow_unstable_dt=true time.damping_velocity=half_step"
  "floor-1x|time.stokes_time_floor_s=4.08e-5 time.dt_s=3.839736789785047e-7 watchdog.max_overlap_over_rmin=0.9 time.allow_unstable_dt=true"
  "floor-0.5x-half-step|time.stokes_time_floor_s=2.04e-5 time.dt_s=2.722026596291578e-7 watchdog.max_overlap_over_rmin=0.9 time.damping_velocity=half_step"
  "floor-0.25x-half-step|time.stokes_time_floor_s=1.02e-5 time.dt_s=1.8659972198783239e-7 watchdog.max_overlap_over_rmin=0.9 time.damping_velocity=half_step"
  "floor-0.125x-half-step|time.stokes_time_floor_s=5.1e-6 time.dt_s=1.3195302042948796e-7 watchdog.max_overlap_over_rmin=0.9 time.damping_velocity=half_step"
  "floor-0.5x-half-step-dt-4e-8|time.stokes_time_floor_s=2.04e-5 time.dt_s=4e-8 watchdog.max_overlap_over_rmin=0.9 time.damping_velocity=half_step"
  "reference-half-step|time.damping_velocity=half_step"
  "reference|"
)
elif [[ "$variant" == *no-adhesion ]]; then
common+=(--set forces.van_der_waals=false --set forces.double_layer=false)
options=(
  "floor-16x-skin-1um|time.stokes_time_floor_s=6.53e-4 time.dt_s=1.53e-6 neighbours.skin_um=1.0 watchdog.max_overlap_over_rmin=0.9"
  "floor-4x|time.stokes_time_floor_s=1.63e-4 time.dt_s=7.66e-7"
  "floor-1x|time.stokes_time_floor_s=4.08e-5 time.dt_s=3.83e-7 watchdog.max_overlap_over_rmin=0.9"
  "reference|"
)
else
# The steps of the 16x, 4x and 1x floors and of mass scale 100 are past the bound of the
# double-layer wall of the finest pair (7.38e-7 s at the 16x floor, 3.76e-7 s at the 1x, at
# c = 10), which cemdem enforces since these rows were measured: they run as they were, past
# it (time.allow_unstable_dt).
options=(
  "floor-16x-skin-1um|time.stokes_time_floor_s=6.53e-4 time.dt_s=1.53e-6 neighbours.skin_um=1.0 watchdog.max_overlap_over_rmin=0.9 time.allow_unstable_dt=true"
  "floor-16x|time.stokes_time_floor_s=6.53e-4 time.dt_s=1.5354245200616066e-6 time.allow_unstable_dt=true"
  "floor-4x|time.stokes_time_floor_s=1.63e-4 time.dt_s=7.671241999981062e-7 time.allow_unstable_dt=true"
  "floor-1x|time.stokes_time_floor_s=4.08e-5 time.dt_s=3.839736789785047e-7 watchdog.max_overlap_over_rmin=0.9 time.allow_unstable_dt=true"
  "floor-0.5x|time.stokes_time_floor_s=2.04e-5 time.dt_s=2.722026596291578e-7 watchdog.max_overlap_over_rmin=0.9"
  "floor-0.5x-half-step|time.stokes_time_floor_s=2.04e-5 time.dt_s=2.722026596291578e-7 watchdog.max_overlap_over_rmin=0.9 time.damping_velocity=half_step"
  "floor-16x-safety-20|time.stokes_time_floor_s=6.53e-4 time.dt_s=7.677122600308033e-7 time.safety_factor=20 time.allow_unstable_dt=true"
  "floor-16x-cutoff-10pc|time.stokes_time_floor_s=6.53e-4 time.dt_s=1.5354245200616066e-6 adhesion.cutoff_weight_fraction=0.1 time.allow_unstable_dt=true"
  "mass-100|time.mass_scale=100 time.dt_s=4.229032548472352e-7 time.allow_unstable_dt=true"
  "reference|"
)
fi
mkdir -p "$work"

names=()
for entry in "${options[@]}"; do
  name=${entry%%|*}
  if [ -n "${OPTIONS:-}" ] && [ "$name" != reference ] && ! [[ " $OPTIONS " == *" $name "* ]]; then
    continue
  fi
  sets=()
  sets=(${common[@]+"${common[@]}"})
  for s in ${entry#*|}; do sets+=(--set "$s"); done
  names+=("$name")
  if [[ "$variant" != *no-adhesion ]]; then
    "$cemdem" bench "$scene" --overlap-history --json "${sets[@]}" > "$work/$name.eq23.json"
  fi
  for seed in "${seed_list[@]}"; do
    base="$work/$name-$seed"
    cmd="$cemdem run $scene --set seed=$seed ${sets[*]} --threads 1 --quiet --json"
    if [ -f "$base.replay.json" ] && [ "$(cat "$base.cmd" 2>/dev/null)" = "$cmd" ]; then
      continue
    fi
    rm -f "$base.mcap"
    # A run the watchdog stops still leaves its recording and summary; the table marks it.
    $cmd --out "$base.mcap" > "$base.json" || true
    if [ ! -s "$base.json" ]; then
      echo "$name, seed $seed: cemdem refused the option (its message is above)" >&2
      exit 1
    fi
    # An interrupted run (Ctrl-C, SIGTERM) is not its seed's packing: it is not marked done,
    # and the next call runs it again.
    if [ "$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["end"])' "$base.json")" = interrupted ]; then
      echo "$name, seed $seed: interrupted; the next call runs it again" >&2
      exit 130
    fi
    "$cemdem" replay "$base.mcap" --zmin 0 --zmax 100 --json > "$base.replay.json"
    echo "$cmd" > "$base.cmd"
    echo "ran $name, seed $seed" >&2
  done
done

python3 - "$work" "$seeds" "${seed_list[*]}" "${names[@]}" <<'PY'
import json, math, os, sys
work, label, seeds, names = sys.argv[1], sys.argv[2], [int(s) for s in sys.argv[3].split()], sys.argv[4:]
n = len(seeds)
load = lambda path: json.load(open(path))
def runs(name):
    out = []
    for s in seeds:
        run = load(f"{work}/{name}-{s}.json")
        phi = [l["packing_density"] for l in load(f"{work}/{name}-{s}.replay.json")["levels"]]
        out.append((run, phi))
    return out
ref = runs("reference")
levels = len(ref[0][1])
mean = lambda xs: sum(xs) / len(xs)
se = lambda xs: math.sqrt(sum((x - mean(xs)) ** 2 for x in xs) / (len(xs) - 1) / len(xs)) if len(xs) > 1 else float("nan")
ref_wall = mean([r[0]["wall_time_s"] for r in ref])
# Seed-to-seed spread of the reference: what a different random packing alone changes.
spread = [math.sqrt(sum((r[1][l] - mean([q[1][l] for q in ref])) ** 2 for r in ref) / (n - 1)) if n > 1 else float("nan") for l in range(levels)]
stopped = lambda run: run[0]["end"].startswith("aborted")
rows = []
for name in sorted(names, key=lambda n: n != "reference"):
    rs = runs(name)
    wall = mean([r[0]["wall_time_s"] for r in rs])
    # A run the watchdog stopped ends early: its packing is not the 1 s packing of its seed, so
    # the pair is left out of the errors (and counted).
    pairs = [(o, r) for o, r in zip(rs, ref) if not stopped(o) and not stopped(r)]
    diffs = [[o[1][l] - r[1][l] for o, r in pairs] for l in range(levels)]
    per_level = [(mean(d), se(d)) for d in diffs]
    worst = max(range(levels), key=lambda l: abs(per_level[l][0]))
    bed = [mean(d[:3]) for d in zip(*diffs)]
    eq23_path = f"{work}/{name}.eq23.json"
    eq23 = load(eq23_path)["max_overlap_error_relative"] if os.path.exists(eq23_path) else None
    rows.append({
        "option": name,
        "dt_s": rs[0][0]["dt_s"],
        "wall_time_s": wall,
        "speed_up": ref_wall / wall,
        "overlap_history_error": eq23,
        "packing_error_per_level": [m for m, _ in per_level],
        "packing_error_per_level_se": [e for _, e in per_level],
        "max_level_error": per_level[worst][0],
        "max_level_error_se": per_level[worst][1],
        "lowest_three_error": mean(bed),
        "lowest_three_error_se": se(bed),
        "mean_coordination": mean([r[0]["mean_coordination"] for r in rs]),
        "pairs": len(pairs),
        "pairs_left_out": n - len(pairs),
    })
# JSON has no NaN: a study of one seed writes its missing standard errors as null.
clean = lambda v: None if isinstance(v, float) and math.isnan(v) else [clean(x) for x in v] if isinstance(v, list) else {k: clean(x) for k, x in v.items()} if isinstance(v, dict) else v
json.dump(clean({"seeds": seeds, "reference_spread_per_level": spread, "reference_packing": [mean([r[1][l] for r in ref]) for l in range(levels)], "options": rows}), open(f"{work}/study.json", "w"), indent=1)
print(f"{n} seeds ({label}); reference seed-to-seed spread per level: " + " ".join(f"{s:.3f}" for s in spread))
print(f"{'option':<28} {'dt [s]':>9} {'wall [s]':>9} {'speed-up':>8} {'Eq 23 err':>9} {'max level dphi':>16} {'lowest 3 dphi':>16} {'Z':>5}")
for r in rows:
    eq23 = f"{r['overlap_history_error']:>9.2e}" if r["overlap_history_error"] is not None else f"{'-':>9}"
    print(f"{r['option']:<28} {r['dt_s']:>9.3e} {r['wall_time_s']:>9.1f} {r['speed_up']:>8.1f} {eq23} "
          f"{r['max_level_error']:>+8.4f}+-{r['max_level_error_se']:.4f} {r['lowest_three_error']:>+8.4f}+-{r['lowest_three_error_se']:.4f} {r['mean_coordination']:>5.2f}"
          + (f"  ({r['pairs_left_out']} of {n} pairs left out: a run stopped by the watchdog)" if r["pairs_left_out"] else ""))
PY
# A study of some options only is drawn beside its runs, not over the full study's plot.
[ -n "${OPTIONS:-}" ] && plot="$work/speed-vs-error.png"
[[ "$seeds" =~ ^1-[0-9]+$ ]] && seed_label="${seeds#1-} seeds" || seed_label="seeds $seeds"
case "$variant" in
  no-adhesion) what=" without adhesion" ;;
  friction) what=" with friction" ;;
  friction-no-adhesion) what=" with friction, without adhesion" ;;
  *) what="" ;;
esac
title="Speed against error, reduced paper scene$what, $seed_label"
cargo run --release --quiet --example speed_vs_error_plot -- "$work/study.json" "$plot" "$title"
