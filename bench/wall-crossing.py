"""Issue 25's pair repulsive at contact crossing the double layer's wall
(`configs/hard/repulsive-at-contact.toml`): two clinker-like spheres of 2 um at psi = 0.2 V
(F_adh(0) < 0), no gravity or drag, meeting from 0.3 um apart
at a range of speeds, each entering at four phases of a step (the first sphere moved 0, 0.03,
0.06 and 0.09 nm further away). For each speed and time step, the range of the kinetic energy
after the collision over the energy before. The steps: explicit ones at one radian and half
a radian of the wall's oscillation per step (sqrt(m_eff / k), read from `cemdem forces`:
1.3545e-8 s for k = 298 N/m and m_eff = 5.47e-14 kg), the automatic one, and a tenth of the
automatic one, the converged reference.

    python3 bench/wall-crossing.py [--cemdem target/release/cemdem]

Needs a release build (cargo build --release). Prints a Markdown table.
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import tempfile

SCENE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "configs", "hard", "repulsive-at-contact.toml")

RADIUS = 2e-6


def wall_period(cemdem):
    """sqrt(m_eff / k) of the pair's steepest wall [s], from `cemdem forces`."""
    out = subprocess.run([cemdem, "forces", SCENE, "--pair", "1,1", "--radii", "2,2"],
                         check=True, capture_output=True, text=True).stdout
    lines = out.splitlines()
    m_eff = float(next(l for l in lines if l.startswith("m_eff")).split()[1])
    wall = next(l for l in lines if l.startswith("steepest wall")).split()
    k = float(wall[wall.index("k") + 2])
    return math.sqrt(m_eff / k)


def run(cemdem, folder, speed, offset, dt):
    with open(os.path.join(folder, "repulsive-at-contact.csv"), "w") as f:
        f.write("x_m,y_m,z_m,radius_m,material,vx_m_per_s,vy_m_per_s,vz_m_per_s\n")
        f.write(f"{1.685e-5 + offset:.10e},2e-5,2e-5,{RADIUS},1,{speed},0,0\n")
        f.write(f"2.115e-5,2e-5,2e-5,{RADIUS},1,{-speed},0,0\n")
    out = os.path.join(folder, "run.mcap")
    if os.path.exists(out):
        os.remove(out)
    args = [cemdem, "run", os.path.join(folder, "scene.toml"), "--out", out, "--quiet", "--json"]
    if dt is not None:
        args += ["--set", f"time.dt_s={dt}", "--set", "time.allow_unstable_dt=true"]
    summary = json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)
    before = 2 * 0.5 * 3267.0 * 4 / 3 * math.pi * RADIUS**3 * speed**2
    return summary["kinetic_energy_j"] / before, summary["steps"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cemdem", default="target/release/cemdem")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        shutil.copy(SCENE, os.path.join(folder, "scene.toml"))
        speeds = [1e-2, 2e-2, 2.25e-2, 2.5e-2, 2.75e-2, 3e-2, 4e-2, 5e-2, 0.1, 0.2, 0.5]
        names = ["one radian", "half a radian", "automatic", "a tenth of the automatic"]
        print("| speed of each [m/s] | automatic step [s] | " + " | ".join(names) + " |")
        print("| ---: " * (len(names) + 2) + "|")
        offsets = (0.0, 3e-11, 6e-11, 9e-11)
        period = wall_period(args.cemdem)
        for v in speeds:
            # The automatic step depends on the start's speed (model::CROSSING_DEBYE_LENGTHS).
            automatic = [run(args.cemdem, folder, v, o, None) for o in offsets]
            auto_dt = 3.2e-5 / automatic[0][1]
            cells = []
            for dt in (period, 0.5 * period, None, 0.1 * auto_dt):
                ratios = [r for r, _ in automatic] if dt is None else [run(args.cemdem, folder, v, o, dt)[0] for o in offsets]
                cells.append(f"{min(ratios):.4f}-{max(ratios):.4f}")
            print(f"| {v:g} | {auto_dt:.3e} | " + " | ".join(cells) + " |", flush=True)

if __name__ == "__main__":
    main()
