"""Issue 25's fuzz campaign, seeded and reproducible: random scenes across the schema run at
every default for a bounded number of steps, and random pair collisions, each an independent
`cemdem run`. Prints what failed, with the scene kept for each, and a summary line.

    python3 bench/fuzz-scenes.py [--scenes N] [--collisions M] [--seed S] [--steps K] [--keep DIR]

Scenes draw 1-3 materials (Table 1's, or with a random surface potential of either sign up
to 0.3 V, permittivity and refractive index, so that the Hamaker constant and the double layer take
other regimes), an ionic strength of 1-1,000 mol/m^3, radii within 0.5-10 um (uniform or
log-normal), 10-150 particles in a box that makes a solid fraction of 0.02, 0.1 or 0.25 at
most, walls or periodic
sides, each force term on or off, and in half of them sliding and rolling friction. A scene
fails when the run aborts (exit 2), panics, or is refused (exit 1): at defaults a scene the
schema accepts must run.

Collisions put two particles (random materials, radii 0.5-10 um) 0.3 um apart with an
approach speed of 1e-3 to 1 m/s (log-uniform) and no gravity or drag, and run until they
have met (and parted, or stuck); a collision fails when it ends with more than 1.01 times the
kinetic energy it began with in the centre-of-mass frame (both particles start outside every
cutoff, so no potential energy is released), or when the run fails. Their watchdog allows
overlaps up to 0.9 R_min: the contact's Eq 26 spring is soft, and near 1 m/s the model itself
presses some pairs deep (a damped spring-dashpot with the adhesion held in contact peaks at
0.51 and 0.76 R_min for two of the campaign's collisions, at 0.85 and 0.72 m/s), which a
scene's watchdog rightly stops at its default 0.75; the campaign tests the energy.

Needs a release build (cargo build --release).
"""
import argparse
import json
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile

TABLE1 = [
    ("clinker", 3267.0, 0.049, 3.80, 1.68),
    ("limestone", 2784.0, 0.015, 3.30, 1.60),
    ("quartz", 2600.0, 0.016, 1.55, 2.00),
]
FLUID = """[fluid]
temperature_k = 293.15
ionic_strength_mol_per_m3 = {ionic}
permittivity = 60.35
refractive_index = 1.34
uv_frequency_hz = 3.0e15
viscosity_pa_s = 1.0e-3
density_kg_per_m3 = 1000.0
"""


def material(rng, k):
    """A material's TOML and its density [kg/m^3]."""
    name, rho, psi, eps, n = rng.choice(TABLE1)
    if rng.random() < 0.5:
        psi = rng.uniform(-0.3, 0.3)
        eps = rng.uniform(1.5, 10.0)
        n = rng.uniform(1.35, 2.3)
    return rho, f'[[material]]\nname = "m{k}"\ndensity_kg_per_m3 = {rho}\nsurface_potential_v = {psi}\npermittivity = {eps}\nrefractive_index = {n}\n'


def friction(rng):
    if rng.random() < 0.5:
        return ""
    return f"[contact]\nsliding_friction = {rng.choice([0.1, 0.3, 0.5, 1.0])}\nrolling_friction = {rng.choice([0.0, 0.05, 0.1])}\n"


def forces(rng, body=True):
    on = lambda p: "true" if rng.random() < p else "false"
    g = on(0.8) if body else "false"
    d = on(0.8) if body else "false"
    return (f"[forces]\ngravity = {g}\ndrag = {d}\nvan_der_waals = {on(0.8)}\ndouble_layer = {on(0.8)}\n"
            f"buoyancy = {on(0.3) if body else 'false'}\n")


def scene(rng, k):
    materials = rng.randint(1, 3)
    parts, volume, largest = [], 0.0, 0.0
    for m in range(materials):
        lo = rng.uniform(0.5, 5.0)
        hi = rng.uniform(1.2 * lo, 10.0)
        largest = max(largest, round(hi, 3))  # as the scene writes it
        count = rng.randint(10, 150 // materials)
        if rng.random() < 0.5:
            radius = f'{{ distribution = "uniform", min_um = {lo:.3f}, max_um = {hi:.3f} }}'
        else:
            radius = (f'{{ distribution = "lognormal", median_um = {math.sqrt(lo * hi):.3f}, sigma = {rng.uniform(0.1, 0.8):.3f}, '
                      f'min_um = {lo:.3f}, max_um = {hi:.3f} }}')
        parts.append(f'[[particles]]\nmaterial = "m{m}"\ncount = {count}\nradius = {radius}\n')
        # The mean of r^3 over the uniform range: the log-normal's is smaller, so a fill is at most the one drawn.
        volume += count * 4 / 3 * math.pi * (hi**4 - lo**4) / (4 * (hi - lo))
    fill = rng.choice([0.02, 0.1, 0.25])
    # Random insertion jams where the largest sphere is not small against the box: at least
    # four of its diameters across (seed 5's scene 407 was refused, 1.8 across).
    side = max(30.0, 8.0 * largest, (volume / fill / 2.0) ** (1 / 3))
    text = (f'name = "fuzz-{k}"\nseed = {rng.randint(1, 10**6)}\n'
            + FLUID.format(ionic=10 ** rng.uniform(0, 3))
            + "".join(material(rng, m)[1] for m in range(materials))
            + f"[box]\nsize_um = [{side:.1f}, {side:.1f}, {2 * side:.1f}]\nperiodic_sides = {'true' if rng.random() < 0.3 else 'false'}\n"
            + "".join(parts) + forces(rng) + friction(rng) + "[time]\nduration_s = 1.0\n")
    return text


def collision(rng, k):
    r1, r2 = rng.uniform(0.5, 10.0), rng.uniform(0.5, 10.0)
    v = 10 ** rng.uniform(-3, 0)
    gap = 0.3e-6
    side = 4 * (r1 + r2) + 10.0
    x1 = (side / 2 - (r1 + r2) / 2) * 1e-6 - gap / 2
    x2 = x1 + (r1 + r2) * 1e-6 + gap
    y = z = side / 2 * 1e-6
    csv = ("x_m,y_m,z_m,radius_m,material,vx_m_per_s,vy_m_per_s,vz_m_per_s\n"
           f"{x1:e},{y:e},{z:e},{r1 * 1e-6:e},1,{v / 2:e},0,0\n{x2:e},{y:e},{z:e},{r2 * 1e-6:e},2,{-v / 2:e},0,0\n")
    # Four times the time to close the gap, and 20 us for the contact (collision times are
    # 0.1-10 us) and the parting.
    until = 4 * gap / v + 2e-5
    (rho1, m1), (rho2, m2) = material(rng, 0), material(rng, 1)
    text = (f'name = "collision-{k}"\nseed = 1\n' + FLUID.format(ionic=10 ** rng.uniform(0, 3))
            + m1 + m2
            + f"[box]\nsize_um = [{side:.1f}, {side:.1f}, {side:.1f}]\n[start]\ncsv = \"start.csv\"\n"
            + forces(rng, body=False) + friction(rng)
            + f"[time]\nduration_s = {until:e}\n[output]\nframe_interval_s = {until:e}\n[watchdog]\nmax_speed_m_per_s = 100.0\nmax_overlap_over_rmin = 0.9\n")
    mass = lambda rho, r: rho * 4 / 3 * math.pi * (r * 1e-6) ** 3
    return text, csv, (mass(rho1, r1), mass(rho2, r2), v)


def run(cemdem, path, extra):
    out = os.path.join(os.path.dirname(path), "run.mcap")
    if os.path.exists(out):
        os.remove(out)
    try:
        p = subprocess.run([cemdem, "run", path, "--out", out, "--quiet", "--json", "--threads", "1"] + extra,
                           capture_output=True, text=True, timeout=600)
    except subprocess.TimeoutExpired:
        return "timeout", None, ""
    if "panicked" in p.stderr or p.returncode == 101:
        return "panic", None, p.stderr
    if p.returncode == 2:
        return "abort", json.loads(p.stdout) if p.stdout.strip() else None, p.stderr
    if p.returncode != 0:
        return "refused", None, p.stderr
    return "ok", json.loads(p.stdout), p.stderr


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenes", type=int, default=1000)
    ap.add_argument("--collisions", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--keep", default=None, help="folder for the scenes that failed")
    ap.add_argument("--cemdem", default="./target/release/cemdem")
    a = ap.parse_args()
    rng = random.Random(a.seed)
    keep = a.keep or tempfile.mkdtemp(prefix="cemdem-fuzz-")
    os.makedirs(keep, exist_ok=True)
    counts = {}
    work = tempfile.mkdtemp(prefix="cemdem-fuzz-run-")
    for k in range(a.scenes):
        path = os.path.join(work, "scene.toml")
        text = scene(rng, k)
        open(path, "w").write(text)
        outcome, summary, err = run(a.cemdem, path, ["--steps", str(a.steps)])
        counts["scene " + outcome] = counts.get("scene " + outcome, 0) + 1
        if outcome == "abort" and summary:
            err = str(summary.get("end"))
        if outcome != "ok":
            kept = os.path.join(keep, f"scene-{k}.toml")
            open(kept, "w").write(text)
            print(f"scene {k}: {outcome}: {err.strip().splitlines()[-1] if err.strip() else ''} ({kept})", flush=True)
    gains = []
    for k in range(a.collisions):
        d = os.path.join(work, f"c{k % 2}")
        os.makedirs(d, exist_ok=True)
        text, csv, (m1, m2, v) = collision(rng, k)
        path = os.path.join(d, "scene.toml")
        open(path, "w").write(text)
        open(os.path.join(d, "start.csv"), "w").write(csv)
        outcome, summary, err = run(a.cemdem, path, [])
        if outcome == "abort" and summary:
            err = str(summary.get("end"))
        if outcome == "ok":
            # In the centre-of-mass frame, whose motion no collision changes: each particle
            # starts at v / 2 towards the other.
            ke0 = 0.5 * (m1 + m2) * (v / 2) ** 2
            ke_com = 0.5 * (m1 + m2) * ((m1 - m2) / (m1 + m2) * v / 2) ** 2
            gain = (summary["kinetic_energy_j"] - ke_com) / (ke0 - ke_com)
            gains.append(gain)
            if gain > 1.01:
                outcome = "energy gain"
                err = f"kinetic energy {gain:.3f} times the initial at {v:.3e} m/s"
        counts["collision " + outcome] = counts.get("collision " + outcome, 0) + 1
        if outcome != "ok":
            base = os.path.join(keep, f"collision-{k}")
            open(base + ".toml", "w").write(text.replace('csv = "start.csv"', f'csv = "collision-{k}.csv"'))
            open(base + ".csv", "w").write(csv)
            print(f"collision {k}: {outcome}: {err.strip().splitlines()[-1] if err.strip() else ''} ({base}.toml)", flush=True)
    shutil.rmtree(work, ignore_errors=True)
    print(json.dumps({"seed": a.seed, "steps": a.steps, "counts": counts,
                      "largest_energy_ratio": max(gains) if gains else None, "kept": keep}))


if __name__ == "__main__":
    sys.exit(main())
