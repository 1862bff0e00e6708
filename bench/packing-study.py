#!/usr/bin/env python3
"""What halves the packing (issue 23, item 1): the reduced scene of bench/column-study.sh
(the paper scene's 40 x 40 x 250 um column, 1,119 particles) run with and without adhesion
over sliding and rolling friction, the initial fill and the size distribution.

    python3 bench/packing-study.py                    # everything, seeds 1-6
    python3 bench/packing-study.py --points mus0.5-mur0.1 --seeds 1
    python3 bench/packing-study.py --list             # the points and what each sets
    python3 bench/packing-study.py --report           # the tables and plot from what has run
    python3 bench/packing-study.py --settle-check     # what the settling rule costs
    python3 bench/packing-study.py --status           # where each run stands, and what is left
    python3 bench/packing-study.py --seeds-table --points mus0.5-mur0.1 --seeds 1-5   # seed by seed
    python3 bench/packing-study.py --paired --points mus0.5-mur0-fill0.2,mus0.5-mur0 --seeds 1-3  # A - B
    python3 bench/packing-study.py --flocs 390 --points mus0-mur0 --seeds 1   # flocs above the bed
    python3 bench/packing-study.py --sides periodic --points mus0.5-mur0 --seeds 1   # no walls
    python3 bench/packing-study.py --sides attracting --points mus0-mur0 --seeds 1   # clinker walls

With `--sides periodic` the column has periodic sides instead of walls: a bed without walls,
whose friction holds up a quarter to a half of a frictional bed's weight in the 40 um column
(the Janssen effect, `cemdem replay`'s wall support). Its runs and tables are apart from the
walled study's (recordings/packing-study-periodic/, docs/packing-study-periodic.*). With
`--sides attracting` the column keeps its walls and they attract the particles as clinker
does (`walls.material = "clinker"`: the sphere-plane limit of the paper's surface forces, and
Eq 26's wall stiffness from it, in both runs of a pair), where the paper scene's walls do not
attract (recordings/packing-study-attracting/, docs/packing-study-attracting.*).

Points:
  - the grid: mu_s in {0, 0.1, 0.3, 0.5, 1.0} x mu_r in {0, 0.05, 0.1}, particles and walls
    alike (`musX-murY`);
  - at mu = (0, 0), (0.5, 0) and (0.5, 0.1): the fill at insertion halved and cut to a fifth
    (`...-fill0.5`, `...-fill0.2`): the same particles in a box 2 and 5 times as tall, inserted
    through all of it, run 2 and 5 times as long so that each particle has the same time per
    unit of height to fall as in the 250 um box; the levels stay those of 0-250 um, where the
    bed lies in every case;
  - at the same three: a narrower size distribution (`...-narrow`): the log-normal sigma of
    clinker and filler halved (0.5 -> 0.25) and the quartz drawn from 3-5 um (2-7.5 um), the
    medians kept, with as many particles of each material as keep its solid volume (2,187,
    185 and 15 for 1,037, 75 and 7), so that the fill at insertion is the same and the bed is
    as tall as the paper mix's.

Each run is the column's, with its speed options (bench/column-study.sh: with adhesion the
half Stokes time floor and the half-step damping velocity, without it the 16x floor), and the
friction as `--set`. What those options cost is measured on the reduced paper scene (BENCHMARKS
"Speed against error on the reduced paper scene"): without friction the half floor makes the
adhesive bed 0.008 looser on the lowest three levels; with mu_s 0.5 and mu_r 0.1 ("With
friction", three seeds) 0.022 +- 0.008 looser, which may make a frictional point's ratio
0.035-0.05 low (over its bed without adhesion, 0.44-0.62), while the 16x floor of the runs
without adhesion costs +0.002 +- 0.001 there (three seeds). So the study's absolute frictional ratios carry that
caveat; its comparisons between points, which share the options, less so.

A run ends at its duration (4 s, 8 and 20 s for the taller boxes, 8 s for the narrower mix,
whose finer beds settle later) or at the first check,
every half second (stretched with the duration), where the packing of its lowest three levels
at that check and the two before spans 0.002 or less: once they are buried under the bed they
stop changing, long before the bed's top has. On the first five points' runs, which went their
full length, the rule ends the adhesive runs at 1.5-3.5 s of 4 and moves each ratio by less
than 0.001 (`--settle-check` prints that comparison). Runs that went their full length keep
their full-length values.

Resumable at every archived frame: a run interrupted (Ctrl-C, a killed job) leaves a finished
recording up to its last frame, and the next call continues it with `cemdem run --resume` into
the next piece (`adhesive-1.mcap`, `adhesive-1.1.mcap`, ...), bit for bit as if it had not
stopped. Runs at the lowest priority, one at a time (`--jobs N` for more).

Writes, all committed: docs/packing-study.tsv (one row per run: both packing measures, the
packing within 5 um of the side walls and beyond 10 um from them (bench/wall-gap.py, with numpy;
without it those columns stay empty), the coordination with and without rattlers, the bed height, the sliding fraction, the wall time;
rows of runs whose recordings are gone are kept), docs/packing-study.md (per point the mean
ratio over the lowest three of seven levels with its standard error, both measures) and
docs/packing-study.svg (the ratio against mu_s, a curve per mu_r, a panel per fill),
docs/packing-study-profiles.tsv (each run's last frame's packing per 10 um slab of 0-250 um)
and docs/packing-study-profiles.svg (those profiles, mean over seeds, a panel per fill).
"""
import argparse
import collections
import concurrent.futures
import contextlib
import fcntl
import importlib.util
import json
import math
import os
import signal
import subprocess
import sys
import time
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WORK = os.path.join(ROOT, "recordings", "packing-study")
# The walled study's table; `use_sides` points TABLE and the other outputs at another study's.
WALLED_TABLE = os.path.join(ROOT, "docs", "packing-study.tsv")
TABLE = WALLED_TABLE
SUMMARY = os.path.join(ROOT, "docs", "packing-study.md")
PLOT = os.path.join(ROOT, "docs", "packing-study.svg")
PROFILES = os.path.join(ROOT, "docs", "packing-study-profiles.tsv")
PROFILE_PLOT = os.path.join(ROOT, "docs", "packing-study-profiles.svg")
# The column's sides: walls, as the paper scene's box, or periodic (`--sides periodic`), a bed
# without walls, whose friction would otherwise hold up part of a frictional bed's weight, or
# walls that attract (`--sides attracting`).
SIDES = "walls"
BOX_HEIGHT_UM = 250.0
DURATION_S = 4.0

# The column's particles per material (clinker, limestone, quartz): configs/paper.toml's
# 6,479, 470 and 46 times 1/6.25, the column's share of the paper box's floor.
COUNTS = [1037, 75, 7]
COLUMN = ["neighbours.skin_um=1.0", "watchdog.max_overlap_over_rmin=0.9"]
# The full run's step (README "Reproducing the paper"): Eq 28's for the floor's masses.
ADHESIVE = ["time.stokes_time_floor_s=2.04e-5", "time.dt_s=2.722026596291578e-7", "time.damping_velocity=half_step"]
PLAIN = ["time.stokes_time_floor_s=6.53e-4", "time.dt_s=1.53e-6"]

def set_value(sets, key):
    return float(next(s.split("=", 1)[1] for s in sets if s.startswith(key + "=")))


# The steps of ADHESIVE and PLAIN [s], and the scenes' frame interval [s] (both scenes share it).
DT_S = {True: set_value(ADHESIVE, "time.dt_s"), False: set_value(PLAIN, "time.dt_s")}
with open(os.path.join(ROOT, "configs", "paper.toml"), "rb") as scene_file:
    FRAME_S = tomllib.load(scene_file)["output"]["frame_interval_s"]
# A run ends at its duration, or earlier once its lowest three levels have settled: their
# packing (exact) at three checks a window apart spans SETTLE_TOLERANCE or less. The window is
# stretched with the duration (fill points). The runs go in pieces from check to check, each
# ending at an archived frame, so the trajectory up to the end is the uninterrupted run's, bit
# for bit; `--settle-check` measures on full-length runs what ending early costs.
SETTLE_WINDOW_S = 0.5
SETTLE_TOLERANCE = 0.002
NARROW = ["particles.0.radius.sigma=0.25", "particles.1.radius.sigma=0.25",
          "particles.2.radius.min_um=3.0", "particles.2.radius.max_um=5.0"]
# configs/paper.toml's radii [um]: clinker and limestone log-normal by number (median, sigma)
# within 0.8-7.5 um, quartz uniform; and the narrower ones of NARROW.
RADII = {"paper": [("lognormal", 2.0, 0.5), ("lognormal", 1.5, 0.5), ("uniform", 2.0, 7.5)],
         "narrow": [("lognormal", 2.0, 0.25), ("lognormal", 1.5, 0.25), ("uniform", 3.0, 5.0)]}
LOGNORMAL_BOUNDS_UM = (0.8, 7.5)


def mean_cube_um3(law):
    """E[R^3] [um^3] of a radius law as cemdem samples it (a log-normal redrawn outside its
    bounds, so truncated): m^3 exp(9 s^2 / 2) times the mass of N(3 s^2, s^2) within the
    bounds in ln(R/m), over the law's own mass there; (b^4 - a^4) / (4 (b - a)) uniform."""
    kind, p, q = law
    if kind == "uniform":
        return (q ** 4 - p ** 4) / (4.0 * (q - p))
    phi = lambda x: 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))
    lo, hi = (math.log(b / p) / q for b in LOGNORMAL_BOUNDS_UM)
    return p ** 3 * math.exp(4.5 * q * q) * (phi(hi - 3.0 * q) - phi(lo - 3.0 * q)) / (phi(hi) - phi(lo))


def counts(sizes):
    """Particles per material: a narrower distribution has fewer coarse particles and so less
    volume for the same count (clinker's mean R^3 falls from 22.4 to 10.6 um^3); it gets as
    many more as keep each material's solid volume, so that it fills the box at insertion as
    the paper mix does, its bed is as tall, and the lowest three levels lie in it (with the same counts its beds were 50-70 um tall, below the
    107 um those levels reach, STUDIES.md "The first points")."""
    return [round(n * mean_cube_um3(paper) / mean_cube_um3(law))
            for n, paper, law in zip(COUNTS, RADII["paper"], RADII[sizes])]

SLIDING = [0.0, 0.1, 0.3, 0.5, 1.0]
ROLLING = [0.0, 0.05, 0.1]
SIDE_POINTS = [(0.0, 0.0), (0.5, 0.0), (0.5, 0.1)]
FILLS = [1.0, 0.5, 0.2]
COLUMNS = ["point", "mu_s", "mu_r", "fill", "sizes", "seed",
           "phi_adh", "phi_no", "ratio", "phi_adh_centre", "phi_no_centre", "ratio_centre",
           "z_adh", "zstar_adh", "z_no", "zstar_no", "bed_um_adh", "bed_um_no",
           "sliding_adh", "sliding_no", "walls_adh", "walls_no", "wall_s_adh", "wall_s_no", "end_s_adh", "end_s_no",
           "phi_edge_adh", "phi_edge_no", "ratio_edge", "phi_core_adh", "phi_core_no", "ratio_core"]


def for_sides(path, sides):
    """A walled study's output path as the study with these sides names it (`-periodic`,
    `-attracting`)."""
    if sides == "walls":
        return path
    return os.path.join(os.path.dirname(path), os.path.basename(path).replace("packing-study", f"packing-study-{sides}", 1))


@contextlib.contextmanager
def tables_lock():
    """Drivers split by `--points`/`--seeds` on one machine end at their own times and each
    reads, extends and writes the shared tables: they take turns, so that none writes its rows
    over another's."""
    os.makedirs(WORK, exist_ok=True)
    with open(os.path.join(WORK, ".tables.lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def use_sides(sides):
    """Points the study at the periodic column or at walls that attract: their own recordings
    and tables (`-periodic`, `-attracting`), and the sides so in every run."""
    global SIDES, WORK, TABLE, SUMMARY, PLOT, PROFILES, PROFILE_PLOT
    SIDES = sides
    if sides != "walls":
        WORK += f"-{sides}"
        TABLE, SUMMARY, PLOT, PROFILES, PROFILE_PLOT = (for_sides(p, sides) for p in (TABLE, SUMMARY, PLOT, PROFILES, PROFILE_PLOT))
        COLUMN.append({"periodic": "box.periodic_sides=true", "attracting": 'walls.material="clinker"'}[sides])
    if sides == "attracting":
        # Eq 28's step for the adhesive options with these walls: the well of a 4.3 um clinker
        # particle at a clinker wall, 0.35 % below the walled column's step
        # (`cemdem run configs/paper.toml` with ADHESIVE and the walls refuses the latter and
        # names this limit).
        ADHESIVE[:] = [a for a in ADHESIVE if not a.startswith("time.dt_s=")] + ["time.dt_s=2.712412928393679e-7"]
        DT_S[True] = set_value(ADHESIVE, "time.dt_s")


def point_name(mus, mur, fill=1.0, sizes="paper"):
    name = f"mus{mus:g}-mur{mur:g}"
    if fill != 1.0:
        name += f"-fill{fill:g}"
    if sizes != "paper":
        name += f"-{sizes}"
    return name


def points():
    """Every point: name -> (mu_s, mu_r, fill, sizes)."""
    out = {}
    for mur in ROLLING:
        for mus in SLIDING:
            out[point_name(mus, mur)] = (mus, mur, 1.0, "paper")
    for mus, mur in SIDE_POINTS:
        for fill in FILLS[1:]:
            out[point_name(mus, mur, fill)] = (mus, mur, fill, "paper")
        out[point_name(mus, mur, 1.0, "narrow")] = (mus, mur, 1.0, "narrow")
    return out


def duration_s(point):
    """A point's longest run [s]: the paper's 4 s stretched with the box (1 / fill), and twice
    that for the narrower mix, whose finer beds settle later (its run without adhesion was
    still gaining 0.04 between 3 and 4 s). The settling rule ends most runs before it."""
    _, _, fill, sizes = point
    return DURATION_S / fill * (2.0 if sizes == "narrow" else 1.0)


def point_sets(point):
    """What a point sets beyond the column's options."""
    mus, mur, fill, sizes = point
    out = [f"box.size_um=[40.0, 40.0, {BOX_HEIGHT_UM / fill:g}]", f"time.duration_s={duration_s(point):g}"]
    if mus > 0.0:
        out.append(f"contact.sliding_friction={mus:g}")
    if mur > 0.0:
        out.append(f"contact.rolling_friction={mur:g}")
    if sizes != "paper":
        out += NARROW + [f"particles.{m}.count={n}" for m, n in enumerate(counts(sizes))]
    return out


def sets(point, adhesive):
    point_set = point_sets(point)
    # The paper mix's counts; a point with other sizes sets its own (point_sets).
    number = [f"particles.{m}.count={n}" for m, n in enumerate(COUNTS)] if point[3] == "paper" else []
    return point_set[:2] + number + COLUMN + (ADHESIVE if adhesive else PLAIN) + point_set[2:]


def kind_of(adhesive):
    return "adhesive" if adhesive else "plain"


def run_base(name, adhesive, seed):
    """Where one run's recordings go, less the piece number and `.mcap`."""
    return os.path.join(WORK, name, f"{kind_of(adhesive)}-{seed}")


def pieces(base):
    """The recordings of one run, in order: base.mcap, base.1.mcap, ..."""
    out, k = [], 0
    while True:
        path = f"{base}.mcap" if k == 0 else f"{base}.{k}.mcap"
        if not os.path.exists(path):
            return out
        out.append(path)
        k += 1


def ended(cemdem, path):
    info = subprocess.run([cemdem, "info", path], capture_output=True, text=True)
    for line in info.stdout.splitlines():
        if line.startswith("ended"):
            # "finished: reached step N", "aborted: interrupted (SIGINT, SIGTERM or SIGHUP)", ...
            return line.split()[1].rstrip(":")
    return None


def last_frame(cemdem, path):
    """The step and simulated time [s] of a recording's last frame."""
    report = measure(cemdem, path, "exact")
    return report["step"], report["sim_time_s"]


def report_at(cemdem, done, t):
    """`cemdem replay --json` (exact, 0-250 um) of the frame at time `t` [s] of a run's pieces,
    or None if no piece holds one."""
    for path in reversed(done):
        out = subprocess.run([cemdem, "replay", path, "--time", repr(t + 0.5 * FRAME_S), "--zmin", "0",
                              "--zmax", f"{BOX_HEIGHT_UM:g}", "--json"], capture_output=True, text=True)
        if out.returncode == 0:
            report = json.loads(out.stdout)
            if abs(report["sim_time_s"] - t) < 0.5 * FRAME_S:
                return report
    return None


def packing_at(cemdem, done, t):
    """The lowest three levels' packing (exact) at time `t` [s], or None ([`report_at`])."""
    report = report_at(cemdem, done, t)
    return None if report is None else lowest3(report)


def settled_at(cemdem, done, window, t):
    """Whether the run has settled at the check `t` [s] (a multiple of `window`)."""
    values = [packing_at(cemdem, done, t - k * window) for k in range(3)]
    return None not in values and max(values) - min(values) <= SETTLE_TOLERANCE


def complete(cemdem, point, adhesive, done, frame=None):
    """Whether a run's pieces reach its duration or its settling check; `frame` is the last
    piece's [`last_frame`] where the caller has read it."""
    if not done or ended(cemdem, done[-1]) != "finished":
        return False
    step, t = frame or last_frame(cemdem, done[-1])
    window = SETTLE_WINDOW_S / point[2]
    on_check = abs(t / window - round(t / window)) * window < 0.5 * FRAME_S and round(t / window) >= 2
    return step >= round(duration_s(point) / DT_S[adhesive]) or (on_check and settled_at(cemdem, done, window, t))


def next_check_steps(point, adhesive, step, t):
    """`--steps` from `step` at time `t` [s] to the next settling check, on an archived frame,
    or to the run's end (a recording's own duration may be shorter than the point's now)."""
    window, dt = SETTLE_WINDOW_S / point[2], DT_S[adhesive]
    target = (math.floor((t + 0.5 * FRAME_S) / window) + 1) * window
    if target >= duration_s(point) - 0.5 * FRAME_S:
        return round(duration_s(point) / dt) - step
    every = round(FRAME_S / dt)
    return round(target / (every * dt)) * every - step


def run(cemdem, name, point, adhesive, seed, log):
    """Runs (or continues) one run; returns its last piece once complete."""
    base = run_base(name, adhesive, seed)
    os.makedirs(os.path.dirname(base), exist_ok=True)
    done = pieces(base)
    while True:
        if complete(cemdem, point, adhesive, done):
            return done[-1]
        if STOPPING:
            return None
        # A piece that holds no frame (killed before its first) cannot be resumed from.
        while done and ended(cemdem, done[-1]) is None:
            os.remove(done.pop())
        out = f"{base}.mcap" if not done else f"{base}.{len(done)}.mcap"
        scene = "configs/paper.toml" if adhesive else "configs/paper-no-adhesion.toml"
        cmd = ["nice", "-n", "19", cemdem, "run", "--threads", "1", "--quiet", "--out", out]
        if done:
            cmd += ["--resume", done[-1]]
            steps = next_check_steps(point, adhesive, *last_frame(cemdem, done[-1]))
        else:
            cmd += [scene, "--set", f"seed={seed}"] + [a for s in sets(point, adhesive) for a in ("--set", s)]
            steps = next_check_steps(point, adhesive, 0, 0.0)
        cmd += ["--steps", str(steps)]
        log(" ".join(cmd))
        t0 = time.time()
        with open(out + ".txt", "w") as text:
            child = subprocess.Popen(cmd, cwd=ROOT, stdout=text, stderr=subprocess.STDOUT)
            CHILDREN.add(child)
            try:
                # The wall time so far, rewritten every minute, so that a piece killed with its
                # machine keeps it to within that minute.
                while True:
                    try:
                        code = child.wait(timeout=60)
                        break
                    except subprocess.TimeoutExpired:
                        write_seconds(out, t0)
            finally:
                # Stopped or not, the piece's wall time counts (a stopped piece is resumed).
                write_seconds(out, t0)
                CHILDREN.discard(child)
        if STOPPING:
            return None
        done.append(out)
        if ended(cemdem, out) != "finished":
            sys.exit(f"{out}: cemdem exited with {code} before the run's end; see {out}.txt")


CHILDREN = set()
STOPPING = []


def stop(signum, _frame):
    """SIGTERM or SIGINT: each running cemdem is interrupted, and finishes its recording."""
    STOPPING.append(signum)
    for child in list(CHILDREN):
        child.send_signal(signal.SIGINT)


def measure(cemdem, path, kind):
    out = subprocess.run([cemdem, "replay", path, "--zmin", "0", "--zmax", f"{BOX_HEIGHT_UM:g}", "--json",
                          "--measure", kind], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


SLAB_UM = 10.0
SLABS = round(BOX_HEIGHT_UM / SLAB_UM)


def slabs(cemdem, path):
    """The exact packing of each 10 um slab of 0-250 um: a few particle diameters each, the
    profile a bed's height and the profiles plot read."""
    out = subprocess.run([cemdem, "replay", path, "--zmin", "0", "--zmax", f"{BOX_HEIGHT_UM:g}", "--levels",
                          str(SLABS), "--json"], check=True, capture_output=True, text=True).stdout
    return [slab["packing_density"] for slab in json.loads(out)["levels"]]


def bed_height_um(profile, bulk):
    """The top [um] of the bed in a run's slabs ([`slabs`]): reading up from the floor, the top
    of the last slab whose packing is at half the lowest three levels' packing or more before
    the first two slabs in a row below that. One loose slab does not end the bed, since a loose
    adhesive bed can hold a gap between flocs 10 um tall (seed 2 of the fifth fill with
    periodic sides: one at 40-50 um under a bed reaching 160 um); the slabs at the floor, which
    the spheres touch at points, may start below half."""
    dense = [phi >= 0.5 * bulk for phi in profile]
    top, entered = 0.0, False
    for k, here in enumerate(dense):
        if entered and not here and (k + 1 == len(dense) or not dense[k + 1]):
            break
        if here:
            entered, top = True, (k + 1) * SLAB_UM
    return top


def lowest3(report):
    return sum(level["packing_density"] for level in report["levels"][:3]) / 3


# The regions of the cross-section by distance to the nearest side wall [um] (bench/wall-gap.py):
# by the walls, where an adhesive bed parts from walls that do not attract it, and the core.
EDGE_UM, CORE_UM = 5.0, 10.0


def wall_gap():
    """bench/wall-gap.py as a module, loaded once, or None without numpy."""
    global WALL_GAP
    if WALL_GAP is False:
        spec = importlib.util.spec_from_file_location("wall_gap", os.path.join(ROOT, "bench", "wall-gap.py"))
        WALL_GAP = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(WALL_GAP)
        if WALL_GAP.np is None:
            print("numpy missing: the columns by distance to the walls stay empty", file=sys.stderr)
            WALL_GAP = None
    return WALL_GAP


WALL_GAP = False


def wall_regions(cemdem, path, area_m2):
    """The lowest three levels' solid fraction within EDGE_UM of the side walls and beyond
    CORE_UM from them, counted on bench/wall-gap.py's lattice, or None without numpy."""
    module = wall_gap()
    if module is None:
        return None
    return module.region_fractions(cemdem, path, area_m2 ** 0.5, 0.0, 3.0 / 7.0 * BOX_HEIGHT_UM,
                                   [(0.0, EDGE_UM), (CORE_UM, float("inf"))], periodic=SIDES == "periodic")


def row(cemdem, name, point, seed, adhesive_path, plain_path):
    mus, mur, fill, sizes = point
    values = {"point": name, "mu_s": mus, "mu_r": mur, "fill": fill, "sizes": sizes, "seed": seed}
    for tag, path in (("adh", adhesive_path), ("no", plain_path)):
        exact, centre = measure(cemdem, path, "exact"), measure(cemdem, path, "centre")
        s = exact["structure"]
        values[f"phi_{tag}"], values[f"phi_{tag}_centre"] = lowest3(exact), lowest3(centre)
        values[f"z_{tag}"], values[f"zstar_{tag}"] = s["mean_coordination"], s["mean_coordination_without_rattlers"]
        values[f"profile_{tag}"] = slabs(cemdem, path)
        values[f"sliding_{tag}"] = s["friction"]["sliding_fraction"] if s.get("friction") else 0.0
        # The weight the side walls hold up by friction, a share (none without wall friction).
        support = exact.get("wall_support")
        values[f"walls_{tag}"] = support["side_walls_n"] / support["weight_n"] if support else 0.0
        values[f"wall_s_{tag}"] = wall_seconds(path)
        values[f"end_s_{tag}"] = exact["sim_time_s"]
        regions = wall_regions(cemdem, path, exact["area_m2"])
        if regions:
            values[f"phi_edge_{tag}"], values[f"phi_core_{tag}"] = regions
    values["ratio"] = values["phi_adh"] / values["phi_no"]
    values["ratio_centre"] = values["phi_adh_centre"] / values["phi_no_centre"]
    if "phi_core_adh" in values:
        values["ratio_edge"] = values["phi_edge_adh"] / values["phi_edge_no"]
        values["ratio_core"] = values["phi_core_adh"] / values["phi_core_no"]
    return values


def write_seconds(piece, t0):
    """Writes the wall time [s] since `t0` beside `piece`, for [`piece_seconds`]."""
    with open(piece + ".seconds", "w") as f:
        f.write(f"{time.time() - t0:.0f}\n")


def piece_seconds(piece):
    """The wall time [s] a piece took (to within a minute if it was killed), or None where it was
    not written (a piece killed before the driver timed pieces every minute)."""
    try:
        return int(open(piece + ".seconds").read())
    except (OSError, ValueError):
        return None


def wall_seconds(last_piece):
    base = last_piece[:-len(".mcap")]
    if base.rsplit(".", 1)[-1].isdigit():
        base = base.rsplit(".", 1)[0]
    times = [piece_seconds(p) for p in pieces(base)]
    return float("nan") if None in times else sum(times)


def fmt(v):
    if isinstance(v, float):
        return f"{v:.4g}" if abs(v) < 100 else f"{v:.0f}"
    return str(v)


def read_table(path=None):
    """A study's table (this column's unless `path`): (point, seed) -> its row."""
    rows = {}
    path = path or TABLE
    if os.path.exists(path):
        with open(path) as f:
            header = f.readline().rstrip("\n").split("\t")
            for line in f:
                cells = dict(zip(header, line.rstrip("\n").split("\t")))
                rows[(cells["point"], int(cells["seed"]))] = cells
    return rows


def write_table(rows):
    with open(TABLE, "w") as f:
        f.write("\t".join(COLUMNS) + "\n")
        for key in sorted(rows, key=lambda k: (list(points()).index(k[0]) if k[0] in points() else 999, k[1])):
            # Rows written before a column existed have it empty.
            cells = [rows[key].get(c, "") for c in COLUMNS]
            f.write("\t".join(c if isinstance(c, str) else fmt(c) for c in cells) + "\n")


def rows_by_point(rows):
    """A table's rows ((point, seed) -> row) grouped: point -> its rows."""
    out = {}
    for (name, _), r in rows.items():
        out.setdefault(name, []).append(r)
    return out


# The standard error of a point's ratio that the study aims at (issue 23).
GOAL_SE = 0.02


def mean_squares(values):
    """The mean and the sum of squared deviations from it."""
    m = sum(values) / len(values)
    return m, sum((v - m) ** 2 for v in values)


def mean_se(values):
    n = len(values)
    m, squares = mean_squares(values)
    se = math.sqrt(squares / (n - 1) / n) if n > 1 else float("nan")
    return m, se


# The slabs below every plain bed's top in the study (90-130 um): the ratio over them compares the
# two beds' insides alone, where the lowest three levels (to 107 um) also take in the top of a
# bed shorter than they are.
INSIDE_UM = 80.0


def inside_ratio(profiles, name, seed):
    """The ratio of the adhesive run's mean slab packing over 0-INSIDE_UM to the plain run's, or
    None without both profiles."""
    runs = [profiles.get((name, seed, kind)) for kind in ("adhesive", "plain")]
    if not all(runs):
        return None
    n = round(INSIDE_UM / SLAB_UM)
    return sum(runs[0][:n]) / sum(runs[1][:n])


def frictional(row):
    """Whether a row's point has sliding friction (mu_s > 0), the class the spread lines pool by."""
    return float(row["mu_s"]) > 0


def class_spreads(by_point):
    """Per class (frictional or not, `frictional`): its points, the ratio's seed-to-seed spread
    pooled over those with two or more seeds, and its degrees of freedom (spread NaN at none).
    Two seeds estimate a point's own spread poorly; points of a class share how a seed's
    insertion moves the beds. The classes are the frictional points (mu_s > 0: the tangential
    force reaches the centres) and the others (rolling resistance alone changes the spins
    only)."""
    classes = {}
    for name, rs in by_point.items():
        classes.setdefault(frictional(rs[0]), []).append(name)
    out = {}
    for with_friction, names in classes.items():
        squares = sum(mean_squares([float(r["ratio"]) for r in by_point[n]])[1] for n in names)
        dof = sum(len(by_point[n]) - 1 for n in names)
        out[with_friction] = (names, math.sqrt(squares / dof) if dof else float("nan"), dof)
    return out


def pooled_spread(by_point):
    """Lines on the ratio's seed-to-seed spread pooled over the points of each class
    (`class_spreads`), and the points whose standard error at that spread is above GOAL_SE."""
    lines = []
    for with_friction, (names, spread, dof) in sorted(class_spreads(by_point).items(), reverse=True):
        label = "frictional points (mu_s > 0)" if with_friction else "points without sliding friction"
        if dof == 0:
            lines.append(f"- {label}: no point with two seeds yet.")
            continue
        over = [n for n in names if spread / math.sqrt(len(by_point[n])) > GOAL_SE]
        if over:
            verdict = f"{math.ceil((spread / GOAL_SE) ** 2)} seeds give {GOAL_SE:g}, above it: {', '.join(over)}."
        else:
            verdict = f"every point's standard error is {GOAL_SE:g} or less."
        lines.append(f"- {label}: pooled spread {spread:.3f} ({dof} degree{'s' if dof > 1 else ''} of freedom);"
                     f" at that spread {verdict}")
    return ["", "The ratio's seed-to-seed spread (standard deviation) pooled over the points with two or more",
            "seeds, by class, and the standard error it gives each point over its seeds:", ""] + lines + seed_offsets(by_point)


def additive_fit(cells):
    """Least squares of value = point + offset over cells {(point, offset): value}: the residual sum
    of squares, its degrees of freedom, and the offsets' fitted values. Backfitting converges to the
    least-squares fit; the degrees of freedom are the cells less the rank, points plus offsets less
    one in each connected part of the design."""
    point = {p: 0.0 for p, _ in cells}
    offset = {o: 0.0 for _, o in cells}
    for _ in range(10000):
        moved = 0.0
        for keys, own, other in ((point, 0, offset), (offset, 1, point)):
            for k in keys:
                values = [v - other[c[1 - own]] for c, v in cells.items() if c[own] == k]
                new = sum(values) / len(values)
                moved, keys[k] = max(moved, abs(new - keys[k])), new
        if moved < 1e-13:
            break
    parent = {}

    def root(node):
        while parent.setdefault(node, node) != node:
            node = parent[node]
        return node

    for p, o in cells:
        parent[root(("point", p))] = root(("offset", o))
    parts = len({root(("point", p)) for p, _ in cells})
    squares = sum((v - point[p] - offset[o]) ** 2 for (p, o), v in cells.items())
    return squares, len(cells) - len(point) - len(offset) + parts, offset


def seed_offsets(by_point):
    """Lines on the frictional points' spread once each seed's offset is taken out. A seed inserts
    the same particles at the same places at every point with the same fill and sizes, so its
    insertion can move every such point's ratio alike; the spread left after one offset per seed
    and scene (ratio = point + offset) is what a difference between two points over the same seeds
    carries, where the pooled spread above is what a point's own level carries."""
    cells = {}
    for name, rs in by_point.items():
        for r in rs:
            if frictional(r):
                cells[(name, (r["seed"], r["fill"], r["sizes"]))] = float(r["ratio"])
    squares, dof, offset = additive_fit(cells) if cells else (0.0, 0, {})
    if dof < 1:
        return []
    spread = math.sqrt(squares / dof)
    # An offset fitted at one point alone is that point's scatter, not a seed's shift.
    shared_by = collections.Counter(o for _, o in cells)
    scenes = {}
    for (seed, fill, sizes), v in offset.items():
        if shared_by[(seed, fill, sizes)] > 1:
            scenes.setdefault((fill, sizes), {})[int(seed)] = v
    shared = {scene: by_seed for scene, by_seed in scenes.items() if len(by_seed) > 1}
    offsets = ""
    if shared:
        vs = [list(by_seed.values()) for by_seed in shared.values()]
        sd = math.sqrt(sum(mean_squares(v)[1] for v in vs) / sum(len(v) - 1 for v in vs))
        def from_first(by_seed):
            first, *others = sorted(by_seed)
            return ", ".join(f"seed {s} {by_seed[s] - by_seed[first]:+.3f}" for s in others)
        relative = "; ".join(f"fill {fill}, {sizes} sizes: {from_first(by_seed)}"
                             for (fill, sizes), by_seed in sorted(shared.items()))
        offsets = (f", the standard deviation within a scene of the offsets fitted at two or more points {sd:.3f}"
                   f" (from the scene's first seed: {relative})")
    return ["", "With one offset per seed and scene (fill and sizes) taken out of the frictional points, ratio",
            "= point + offset fitted by least squares: the spread that a difference between two points over",
            "the same n seeds carries, as a standard error of spread x sqrt(2 / n), and how far the offsets,",
            "which move every point of a scene alike, stand apart:", "",
            f"- frictional points (mu_s > 0): spread {spread:.3f} ({dof} degree{'s' if dof > 1 else ''} of freedom)"
            f"{offsets}."]


def summarise(rows):
    profiles = read_profiles()
    by_point = rows_by_point(rows)
    title = "The packing study" + {"walls": "", "periodic": ", periodic sides", "attracting": ", walls that attract"}[SIDES]
    call = "python3 bench/packing-study.py" + ("" if SIDES == "walls" else f" --sides {SIDES}")
    lines = [f"# {title} (generated by `{call}`; do not edit)", "",
             "The ratio of the packing with adhesion to the packing without, over the lowest three of",
             "seven levels of 0-250 um, mean over seeds +- its standard error (exact union; centre-binned",
             f"whole spheres; exact over 0-{INSIDE_UM:g} um alone, inside every bed without adhesion; on a lattice by the",
             f"distance to the nearest side wall, within {EDGE_UM:g} um of the walls and beyond {CORE_UM:g} um, the core,",
             "`bench/wall-gap.py`, where periodic sides have none: the distance to where walls would be); then the",
             "means of the packings, of the coordination with rattlers (Z) and without (Z*), the bed height,",
             "the fraction of sliding contacts, the share of the weight that the side walls hold",
             "up by friction (`cemdem replay`'s wall support), the wall time per run (this host) and the",
             "simulated time at the runs' ends (the duration, or the settling rule's check).", "",
             f"| point | mu_s | mu_r | fill | sizes | seeds | ratio | ratio (centre) | ratio (0-{INSIDE_UM:g} um) | ratio (by the walls) | ratio (core) | phi adh | phi no | Z adh | Z* adh | Z no | Z* no"
             " | bed adh [um] | bed no [um] | sliding adh | sliding no | walls hold adh | walls hold no | wall adh [s] | wall no [s]"
             " | end adh [s] | end no [s] |",
             "| --- | ---: | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    order = list(points())
    summary = {}
    for name in sorted(by_point, key=lambda n: order.index(n) if n in order else 999):
        rs = by_point[name]
        col = lambda c: [float(r[c]) for r in rs]
        ratio, ratio_c = mean_se(col("ratio")), mean_se(col("ratio_centre"))
        inside = [v for v in (inside_ratio(profiles, name, int(r["seed"])) for r in rs) if v is not None]
        ratio_in = mean_se(inside) if inside else (float("nan"), float("nan"))
        # Rows written before the columns by the walls existed have them empty.
        present = ([float(r[c]) for r in rs if r.get(c)] for c in ("ratio_edge", "ratio_core"))
        by_region = [mean_se(v) if v else (float("nan"), float("nan")) for v in present]
        summary[name] = ratio
        pm = lambda ms: f"{ms[0]:.3f} +- {ms[1]:.3f}" if not math.isnan(ms[1]) else f"{ms[0]:.3f}"
        avg = lambda c, f="{:.3f}": f.format(sum(col(c)) / len(rs))

        def timed(c):
            # A piece killed with its machine has no wall time: the mean of the runs that have one.
            known = [v for v in col(c) if not math.isnan(v)]
            mean = f"{sum(known) / len(known):.0f}" if known else "unknown"
            return mean if len(known) == len(rs) else f"{mean} ({len(known)} of {len(rs)} timed)"

        r0 = rs[0]
        lines.append(f"| {name} | {r0['mu_s']} | {r0['mu_r']} | {r0['fill']} | {r0['sizes']} | {len(rs)} | {pm(ratio)}"
                     f" | {pm(ratio_c)} | {pm(ratio_in)} | {pm(by_region[0])} | {pm(by_region[1])} | {avg('phi_adh')} | {avg('phi_no')} | {avg('z_adh', '{:.2f}')} | {avg('zstar_adh', '{:.2f}')}"
                     f" | {avg('z_no', '{:.2f}')} | {avg('zstar_no', '{:.2f}')} | {avg('bed_um_adh', '{:.0f}')} | {avg('bed_um_no', '{:.0f}')}"
                     f" | {avg('sliding_adh')} | {avg('sliding_no')} | {avg('walls_adh', '{:.2f}')} | {avg('walls_no', '{:.2f}')}"
                     f" | {timed('wall_s_adh')} | {timed('wall_s_no')} | {avg('end_s_adh', '{:.1f}')} | {avg('end_s_no', '{:.1f}')} |")
    short = [n for n, (_, se) in summary.items() if not se <= GOAL_SE]
    if short:
        lines += ["", f"By each point's own seeds, standard error above the goal of {GOAL_SE:g} (or one seed only): " + ", ".join(short) + "."]
    lines += pooled_spread(by_point)
    with open(SUMMARY, "w") as f:
        f.write("\n".join(lines) + "\n")
    return summary


def seeds_table(chosen, seeds):
    """STUDIES.md's per-seed tables, from the committed tables alone: per point each seed's ratio,
    their mean +- its standard error, its last seed's packings, wall support, end and wall time;
    with walls, the periodic column's ratio over all its seeds and walls - periodic, with its
    standard error sqrt(se1^2 + se2^2) and how many of them the difference is. A mean of one
    seed takes its standard error from its class's pooled spread (`class_spreads`)."""

    def ratio(rs, spreads):
        m, se = mean_se([float(r["ratio"]) for r in rs])
        if len(rs) > 1:
            return m, se, f"{m:.3f} +- {se:.3f}"
        se = spreads[frictional(rs[0])][1]
        return m, se, f"{m:.3f} +- {se:.3f} (one seed, at the pooled spread)"

    walled = SIDES != "periodic"
    by_point = rows_by_point(read_table())
    spreads = class_spreads(by_point)
    if walled:
        periodic = rows_by_point(read_table(for_sides(WALLED_TABLE, "periodic")))
        periodic_spreads = class_spreads(periodic)
    # (title, right-aligned) per column
    columns = ([("point", False)] + [(f"seed {s}", True) for s in seeds]
               + [("mean +- se", True), ("last seed", True), ("phi adh / no", False)]
               + [("walls hold adh / no", False)] * walled + [("end adh / no [s]", False), ("wall adh / no [s]", False)]
               + [("periodic, all seeds", True), (f"{'walled' if SIDES == 'walls' else SIDES} - periodic", True)] * walled)
    print("| " + " | ".join(title for title, _ in columns) + " |")
    print("| " + " | ".join("---:" if right else "---" for _, right in columns) + " |")
    pair = lambda r, c, f: " / ".join(f(float(r[f"{c}_{tag}"])) for tag in ("adh", "no"))
    seconds = lambda v: "unknown" if math.isnan(v) else f"{v:,.0f}"
    for name in chosen:
        own = {int(r["seed"]): r for r in by_point.get(name, []) if int(r["seed"]) in seeds}
        if not own:
            continue
        m, se, text = ratio(list(own.values()), spreads)
        last = max(own)
        r = own[last]
        cells = [name] + [f"{float(own[s]['ratio']):.3f}" if s in own else "" for s in seeds]
        cells += [text, str(last), pair(r, "phi", "{:.3f}".format)]
        if walled:
            cells.append(pair(r, "walls", lambda v: f"{100 * v:.0f} %"))
        cells += [pair(r, "end_s", "{:g}".format), pair(r, "wall_s", seconds)]
        if walled and name not in periodic:
            cells += ["not run", ""]
        elif walled:
            pm, pse, ptext = ratio(periodic[name], periodic_spreads)
            both = math.hypot(se, pse)
            cells += [ptext, f"{m - pm:+.3f} +- {both:.3f} ({(m - pm) / both:.1f})"]
        print("| " + " | ".join(cells) + " |")


# The columns that `paired` compares seed by seed: the ratio, both beds, and where in the
# cross-section the ratio moves.
PAIRED_COLUMNS = ["ratio", "phi_adh", "phi_no", "ratio_edge", "ratio_core"]


def paired(chosen, seeds):
    """STUDIES.md's paired comparisons, from the committed table alone: the first chosen point
    minus each other one over the seeds both have, per column of PAIRED_COLUMNS, each seed's
    difference and their mean +- its standard error. A seed moves every point of a scene alike,
    so the paired difference is sharper than the difference of the two means."""
    by_point = rows_by_point(read_table())
    rows = {name: {int(r["seed"]): r for r in by_point.get(name, []) if int(r["seed"]) in seeds} for name in chosen}
    first = chosen[0]
    print("| " + first + " minus | seeds | " + " | ".join(PAIRED_COLUMNS) + " |")
    print("| --- | --- |" + " ---: |" * len(PAIRED_COLUMNS))
    for other in chosen[1:]:
        common = sorted(set(rows[first]) & set(rows[other]))
        if not common:
            print(f"| {other} | none in common | " + " | ".join("" for _ in PAIRED_COLUMNS) + " |")
            continue
        cells = [other, ",".join(map(str, common))]
        for column in PAIRED_COLUMNS:
            if any(rows[name][s][column] == "" for name in (first, other) for s in common):
                cells.append("")
                continue
            d = [float(rows[first][s][column]) - float(rows[other][s][column]) for s in common]
            m, se = mean_se(d)
            each = ", ".join(f"{x:+.3f}" for x in d)
            cells.append(f"{m:+.3f}" + (f" +- {se:.3f} ({each})" if len(d) > 1 else ""))
        print("| " + " | ".join(cells) + " |")


def fill_title(fill):
    """A panel's title: its fill at insertion."""
    return "the paper scene's fill at insertion (about 0.26)" if fill == 1.0 else f"{fill:g} of that fill"


def svg_open(width, height):
    """An SVG of `width` x `height` on white, its lines to be appended."""
    return [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif" font-size="11">',
            f'<rect width="{width}" height="{height}" fill="white"/>']


def marker(x, y, dy, colour, square):
    """A point at (x, y) [px] with its standard-error bar of half-height `dy` [px]: filled with the
    bar, open without one (NaN: one seed); a circle, or a square for the narrower mix."""
    out = []
    one_seed = math.isnan(dy)
    if not one_seed:
        out.append(f'<line x1="{x:.1f}" x2="{x:.1f}" y1="{y - dy:.1f}" y2="{y + dy:.1f}" stroke="{colour}"/>')
        for cap in (y - dy, y + dy):
            out.append(f'<line x1="{x - 3:.1f}" x2="{x + 3:.1f}" y1="{cap:.1f}" y2="{cap:.1f}" stroke="{colour}"/>')
    paint = f'fill="white" stroke="{colour}"' if one_seed else f'fill="{colour}"'
    if square:
        out.append(f'<rect x="{x - 3:.1f}" y="{y - 3:.1f}" width="6" height="6" {paint}/>')
    else:
        out.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="2.5" {paint}/>')
    return out


def plot(summary):
    """The ratio against mu_s, one curve per mu_r, one panel per fill, as a plain SVG; the narrower
    size distribution's points in the first panel as squares."""
    all_points = points()
    width, height, pad = 300, 260, 50
    colours = {0.0: "#1b9e77", 0.05: "#d95f02", 0.1: "#7570b3"}
    svg = svg_open(3 * width, height)
    x_of = lambda mus, x0: x0 + pad + mus / 1.0 * (width - pad - 15)
    y_of = lambda r: 20 + (1.0 - (r - 0.3) / 0.8) * (height - pad - 20)
    for panel, fill in enumerate(FILLS):
        x0 = panel * width
        svg.append(f'<text x="{x0 + width / 2}" y="14" text-anchor="middle">{fill_title(fill)}</text>')
        svg.append(f'<rect x="{x0 + pad}" y="20" width="{width - pad - 15}" height="{height - pad - 20}" fill="none" stroke="black"/>')
        for r in (0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0):
            y = y_of(r)
            svg.append(f'<line x1="{x0 + pad}" x2="{x0 + width - 15}" y1="{y}" y2="{y}" stroke="#ddd"/>')
            svg.append(f'<text x="{x0 + pad - 4}" y="{y + 4}" text-anchor="end">{r:.1f}</text>')
        for mus in SLIDING:
            svg.append(f'<text x="{x_of(mus, x0)}" y="{height - pad + 14}" text-anchor="middle">{mus:g}</text>')
        svg.append(f'<text x="{x0 + pad + (width - pad) / 2}" y="{height - 12}" text-anchor="middle">mu_s</text>')
        if panel == 0:
            svg.append(f'<text x="12" y="{height / 2}" transform="rotate(-90 12 {height / 2})" text-anchor="middle">'
                       'packing with / without adhesion</text>')
        for k, (mur, colour) in enumerate(colours.items()):
            # Each mu_r a few pixels to the side, so that points at the same mu_s stay apart, and
            # the narrower mix's squares a few more.
            dodge = 5 * (k - 1)
            for sizes, shift, dash in (("paper", 0, ""), ("narrow", 12, ' stroke-dasharray="3 2"')):
                pts = []
                for name, (mus, r_mur, f, s) in all_points.items():
                    if r_mur == mur and f == fill and s == sizes and name in summary:
                        m, se = summary[name]
                        pts.append((x_of(mus, x0) + dodge + shift, y_of(m), se))
                pts.sort()
                if len(pts) > 1:
                    svg.append(f'<polyline fill="none" stroke="{colour}"{dash} points="' + " ".join(f"{x:.1f},{y:.1f}" for x, y, _ in pts) + '"/>')
                for x, y, se in pts:
                    svg += marker(x, y, se / 0.8 * (height - pad - 20), colour, square=sizes != "paper")
        if panel == 0:
            for k, (mur, colour) in enumerate(colours.items()):
                svg.append(f'<text x="{x0 + width - 20}" y="{36 + 14 * k}" text-anchor="end" fill="{colour}">mu_r = {mur:g}</text>')
        svg.append(f'<line x1="{x0 + pad}" x2="{x0 + width - 15}" y1="{y_of(0.5)}" y2="{y_of(0.5)}" stroke="black" stroke-dasharray="4 3"/>')
        if panel == 0:
            svg.append(f'<text x="{x0 + pad + 4}" y="{y_of(0.5) + 13}">the paper: about 1/2</text>')
            svg.append(f'<text x="{x0 + pad + 4}" y="{y_of(0.5) + 27}" font-size="10">bars: SE over seeds; open: one seed</text>')
            if any(s != "paper" for name, (_, _, _, s) in all_points.items() if name in summary):
                svg.append(f'<text x="{x0 + pad + 4}" y="{y_of(0.5) + 40}" font-size="10">squares, dashed: the narrower sizes</text>')
    svg.append("</svg>")
    with open(PLOT, "w") as f:
        f.write("\n".join(svg) + "\n")


def read_profiles():
    """The slab profiles ([`slabs`]) of every run in PROFILES: (point, seed, run) -> packings."""
    out = {}
    if os.path.exists(PROFILES):
        with open(PROFILES) as f:
            f.readline()
            for line in f:
                cells = line.rstrip("\n").split("\t")
                out[(cells[0], int(cells[1]), cells[2])] = [float(c) for c in cells[3:]]
    return out


def write_profiles(profiles):
    """PROFILES: a row per run (adhesive or plain) of its last frame's packing per 10 um slab."""
    order = list(points())
    with open(PROFILES, "w") as f:
        f.write("\t".join(["point", "seed", "run"] + [f"phi_{k * SLAB_UM:g}_{(k + 1) * SLAB_UM:g}_um"
                                                      for k in range(SLABS)]) + "\n")
        for key in sorted(profiles, key=lambda k: (order.index(k[0]) if k[0] in order else 999, k[1], k[2])):
            f.write("\t".join([key[0], str(key[1]), key[2]] + [f"{v:.4f}" for v in profiles[key]]) + "\n")


def profile_plot(profiles):
    """Packing against height, mean over seeds, one panel per fill: a curve per friction point
    of the fill, solid with adhesion and dashed without, and the top of the lowest three of
    seven levels, which the ratio reads."""
    width, height, pad, top = 300, 330, 50, 20
    colours = {(0.0, 0.0): "#1b9e77", (0.5, 0.0): "#d95f02", (0.5, 0.1): "#7570b3"}
    plot_h = height - pad - top
    x_of = lambda phi, x0: x0 + pad + phi / 0.7 * (width - pad - 15)
    y_of = lambda z: top + (1.0 - z / BOX_HEIGHT_UM) * plot_h
    svg = svg_open(3 * width, height)
    everything = points()
    for panel, fill in enumerate(FILLS):
        x0 = panel * width
        svg.append(f'<text x="{x0 + width / 2}" y="14" text-anchor="middle">{fill_title(fill)}</text>')
        svg.append(f'<rect x="{x0 + pad}" y="{top}" width="{width - pad - 15}" height="{plot_h}" fill="none" stroke="black"/>')
        for z in range(0, 251, 50):
            svg.append(f'<text x="{x0 + pad - 4}" y="{y_of(z) + 4}" text-anchor="end">{z}</text>')
        for phi in (0.0, 0.2, 0.4, 0.6):
            x = x_of(phi, x0)
            svg.append(f'<line x1="{x}" x2="{x}" y1="{top}" y2="{top + plot_h}" stroke="#ddd"/>')
            svg.append(f'<text x="{x}" y="{top + plot_h + 14}" text-anchor="middle">{phi:.1f}</text>')
        svg.append(f'<text x="{x0 + pad + (width - pad) / 2}" y="{height - 10}" text-anchor="middle">packing (10 um slabs)</text>')
        lowest = y_of(3 * BOX_HEIGHT_UM / 7)
        svg.append(f'<line x1="{x0 + pad}" x2="{x0 + width - 15}" y1="{lowest}" y2="{lowest}" stroke="black" stroke-dasharray="2 2"/>')
        if panel == 0:
            svg.append(f'<text x="12" y="{height / 2}" transform="rotate(-90 12 {height / 2})" text-anchor="middle">height [um]</text>')
            svg.append(f'<text x="{x0 + width - 20}" y="{lowest + 12}" text-anchor="end">top of the lowest 3 of 7 levels</text>')
        legend = 0
        for name, (mus, mur, f, sizes) in everything.items():
            if f != fill or sizes != "paper" or (mus, mur) not in colours:
                continue
            drawn = False
            for kind, dash in (("adhesive", ""), ("plain", ' stroke-dasharray="5 3"')):
                runs = [v for (n, _, r), v in sorted(profiles.items()) if n == name and r == kind]
                if not runs:
                    continue
                mean = [sum(v[k] for v in runs) / len(runs) for k in range(SLABS)]
                pts = " ".join(f"{x_of(phi, x0):.1f},{y_of((k + 0.5) * SLAB_UM):.1f}" for k, phi in enumerate(mean))
                svg.append(f'<polyline fill="none" stroke="{colours[(mus, mur)]}" stroke-width="1.5"{dash} points="{pts}"/>')
                drawn = True
            if drawn:
                seeds = len({s for (n, s, _) in profiles if n == name})
                label = f"mu_s {mus:g}, mu_r {mur:g} ({seeds} seed{'s' if seeds > 1 else ''})"
                svg.append(f'<text x="{x0 + width - 20}" y="{top + 16 + 14 * legend}" text-anchor="end" fill="{colours[(mus, mur)]}">{label}</text>')
                legend += 1
        if panel == 0:
            svg.append(f'<text x="{x0 + width - 20}" y="{top + 16 + 14 * 3}" text-anchor="end">solid: adhesion; dashed: none</text>')
    svg.append("</svg>")
    with open(PROFILE_PLOT, "w") as f:
        f.write("\n".join(svg) + "\n")


def settle_check(cemdem, chosen, seeds):
    """What the settling rule costs: on the runs that went their full length, where the rule
    would have ended them, the lowest three levels' packing there and at the end, and the
    ratio of each pair at the rule's ends against its full-length one."""
    print("| point | seed | run | rule's end [s] | of [s] | phi at it | phi at the end | difference |")
    print("| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: |")
    everything = points()
    for name in chosen:
        point = everything[name]
        window, duration = SETTLE_WINDOW_S / point[2], duration_s(point)
        for seed in seeds:
            pair = {}
            for adhesive in (True, False):
                done = pieces(run_base(name, adhesive, seed))
                if not done or ended(cemdem, done[-1]) != "finished":
                    continue
                step, end_t = last_frame(cemdem, done[-1])
                if step < round(duration / DT_S[adhesive]):
                    continue
                final = lowest3(measure(cemdem, done[-1], "exact"))
                k = 2
                while k * window < duration - 0.5 * FRAME_S and not settled_at(cemdem, done, window, k * window):
                    k += 1
                at = min(k * window, end_t)
                value = packing_at(cemdem, done, at) if at < end_t else final
                pair[adhesive] = (value, final)
                kind = kind_of(adhesive)
                print(f"| {name} | {seed} | {kind} | {at:.2f} | {duration:g} | {value:.4f} | {final:.4f} | {value - final:+.4f} |")
            if len(pair) == 2:
                early, full = pair[True][0] / pair[False][0], pair[True][1] / pair[False][1]
                print(f"| {name} | {seed} | ratio | | | {early:.4f} | {full:.4f} | {early - full:+.4f} |")


def flocs(cemdem, chosen, seeds, bed):
    """The flocs in the suspension when the bed (the largest cluster) first holds `bed`
    particles or more, at the frames of every 1 % of each adhesive run's duration: clusters of 8
    or more particles other than the bed, and the particles in them, estimated from the
    cluster-size histogram (bins 1, 2-3, 4-7, 8-15, ...) as those outside the bed less the
    singles, 2.5 per cluster of 2-3 and 5.5 per cluster of 4-7."""
    print("| point | seed | time [s] | bed | flocs of 8 or more | particles in them | per floc |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    everything = points()
    for name in chosen:
        duration = duration_s(everything[name])
        for seed in seeds:
            done = pieces(run_base(name, True, seed))
            for k in range(1, 101):
                report = report_at(cemdem, done, round(k * duration / 100 / FRAME_S) * FRAME_S)
                if report is None or report["structure"]["largest_cluster"] < bed:
                    continue
                s, total = report["structure"], report["particles"]
                h = s["cluster_size_histogram"] + [0, 0, 0]
                free = total - s["largest_cluster"]
                floc_particles = free - h[0] - 2.5 * h[1] - 5.5 * h[2]
                count = sum(h[3:]) - 1
                print(f"| {name} | {seed} | {report['sim_time_s']:.2f} | {s['largest_cluster']} | {count}"
                      f" | {floc_particles:.0f} | {floc_particles / max(count, 1):.0f} |")
                break


def status(cemdem, chosen, seeds):
    """Where each run of `chosen` and `seeds` stands: complete, under way (its last frame's
    time, the wall time of its finished pieces and, at their pace, the most still to go: to
    the duration, since the settling rule may end it sooner) or not started; and the totals."""
    print("| point | seed | run | state | at [s] | of [s] | wall so far [s] | to go at most [s] |")
    print("| --- | ---: | --- | --- | ---: | ---: | ---: | ---: |")
    everything = points()
    left, started, untimed, waiting = 0.0, 0, 0, 0
    for name in chosen:
        point = everything[name]
        duration = duration_s(point)
        for seed in seeds:
            for adhesive in (True, False):
                kind = kind_of(adhesive)
                done = [p for p in pieces(run_base(name, adhesive, seed)) if ended(cemdem, p) is not None]
                if not done:
                    waiting += 1
                    continue
                frame = last_frame(cemdem, done[-1])
                t = frame[1]
                timed = [p for p in done if piece_seconds(p) is not None]
                wall = sum(piece_seconds(p) for p in timed)
                if complete(cemdem, point, adhesive, done, frame):
                    print(f"| {name} | {seed} | {kind} | complete | {t:.2f} | {duration:g} | {wall} | 0 |")
                    continue
                # The pace of the timed pieces: simulated seconds per wall second.
                timed_to = 0.0 if not timed else t if timed[-1] == done[-1] else last_frame(cemdem, timed[-1])[1]
                pace = timed_to / wall if wall > 0 else float("nan")
                to_go = (duration - t) / pace if pace > 0 else float("nan")
                started += 1
                if math.isnan(to_go):  # only its running piece so far, whose wall time is not known yet
                    untimed += 1
                    to_go_text = "not timed yet"
                else:
                    left += to_go
                    to_go_text = f"{to_go:.0f}"
                print(f"| {name} | {seed} | {kind} | under way | {t:.2f} | {duration:g} | {wall} | {to_go_text} |")
    not_timed = f" ({untimed} of them not timed yet)" if untimed else ""
    print(f"\n{started} runs under way{not_timed}, at most {left / 3600:.1f} hours of one core still to go"
          f" between the timed ones; {waiting} runs of these points and seeds not started.")


def seed_list(text):
    out = []
    for piece in text.split(","):
        a, _, b = piece.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def update_tables(cemdem, everything, chosen, seeds, finished, log):
    """Measures the chosen points' seeds whose two runs are complete (`finished` names the
    recordings this call ran) into the tables, then rewrites the summary and the plots."""
    rows = read_table()
    for name in chosen:
        for seed in seeds:
            paths = []
            for adhesive in (True, False):
                key = (name, adhesive, seed)
                if key not in finished:
                    base = run_base(name, adhesive, seed)
                    done = pieces(base)
                    if complete(cemdem, everything[name], adhesive, done):
                        finished[key] = done[-1]
                paths.append(finished.get(key))
            if all(paths):
                rows[(name, seed)] = row(cemdem, name, everything[name], seed, *paths)
                log(f"{name} seed {seed}: ratio {rows[(name, seed)]['ratio']:.3f}")
    profiles = read_profiles()
    for (name, seed), r in rows.items():
        for kind, tag in (("adhesive", "adh"), ("plain", "no")):
            if f"profile_{tag}" in r:
                profiles[(name, seed, kind)] = r[f"profile_{tag}"]
            if (name, seed, kind) in profiles:
                # Derived here from the profile the study keeps, so that the rule reaches every
                # run, those whose recordings are on another machine too.
                r[f"bed_um_{tag}"] = bed_height_um(profiles[(name, seed, kind)], float(r[f"phi_{tag}"]))
    write_table(rows)
    write_profiles(profiles)
    # Drawn from the table as written, so that a run measured again draws what the table says.
    profile_plot(read_profiles())
    rows = read_table()
    summary = summarise(rows)
    plot(summary)
    print(open(SUMMARY).read())


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--points", default="all", help="comma-separated point names, or all")
    parser.add_argument("--seeds", default="1-6", help="as 1-6 or 1,3")
    parser.add_argument("--sides", choices=["walls", "periodic", "attracting"], default="walls",
                        help="the column's sides: walls as the paper scene's box, periodic, or walls that attract as "
                             "clinker does (each its own recordings and tables)")
    parser.add_argument("--jobs", type=int, default=1, help="runs at a time")
    parser.add_argument("--list", action="store_true", help="print the points and their --set values")
    parser.add_argument("--report", action="store_true", help="only rebuild the tables and the plot: the chosen points' seeds whose recordings are here are "
                             "measured again, the other rows kept as the table has them (a seed that has not run, as "
                             "--seeds 99, redraws from the table alone)")
    parser.add_argument("--flocs", type=int, metavar="BED",
                        help="print the flocs in the suspension when the bed first holds BED particles")
    parser.add_argument("--status", action="store_true",
                        help="print where each run of the points and seeds stands and how long it has at most to go")
    parser.add_argument("--seeds-table", action="store_true",
                        help="print the points' ratios seed by seed from the committed table, against the periodic column's")
    parser.add_argument("--paired", action="store_true",
                        help="print the first point minus each other one, seed by seed over the seeds both have, from the committed table")
    parser.add_argument("--settle-check", action="store_true",
                        help="print what ending at the settling rule would have cost the runs that went their full length")
    args = parser.parse_args()
    use_sides(args.sides)
    cemdem = os.environ.get("CEMDEM", os.path.join(ROOT, "target", "release", "cemdem"))
    everything = points()
    chosen = list(everything) if args.points == "all" else args.points.split(",")
    unknown = [p for p in chosen if p not in everything]
    if unknown:
        sys.exit(f"unknown points {unknown}; known: {', '.join(everything)}")
    if args.list:
        for name in chosen:
            print(name, " ".join(point_sets(everything[name])))
        return
    if args.seeds_table:
        seeds_table(chosen, seed_list(args.seeds))
        return
    if args.paired:
        paired(chosen, seed_list(args.seeds))
        return
    if not os.path.exists(cemdem):
        subprocess.run(["cargo", "build", "--release"], cwd=ROOT, check=True)
    if args.status:
        status(cemdem, chosen, seed_list(args.seeds))
        return
    if args.settle_check:
        settle_check(cemdem, chosen, seed_list(args.seeds))
        return
    if args.flocs:
        flocs(cemdem, chosen, seed_list(args.seeds), args.flocs)
        return
    log = lambda text: print(text, file=sys.stderr, flush=True)
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    seeds = seed_list(args.seeds)
    jobs = [(name, adhesive, seed) for name in chosen for seed in seeds for adhesive in (True, False)]
    finished = {}
    if not args.report:
        with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
            futures = {pool.submit(run, cemdem, n, everything[n], a, s, log): (n, a, s) for n, a, s in jobs}
            for future in concurrent.futures.as_completed(futures):
                if future.result() is not None:
                    finished[futures[future]] = future.result()
        if STOPPING:
            sys.exit("stopped: the runs end at their last frames, and the next call resumes them")
    with tables_lock():
        update_tables(cemdem, everything, chosen, seeds, finished, log)


if __name__ == "__main__":
    main()
