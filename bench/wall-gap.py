#!/usr/bin/env python3
"""The packing of a recorded bed against the distance from the box's side walls: how far the
walls' own layering, and an adhesive bed's parting from walls that do not attract it, reach in.

    python3 bench/wall-gap.py recordings/paper/paper.mcap recordings/paper/paper-no-adhesion.mcap
    python3 bench/wall-gap.py --zmin 20 --zmax 80 --pairs adhesive-1.mcap plain-1.mcap ...
    python3 bench/wall-gap.py --periodic ...     # a periodic box: the distance to where walls would be

For each recording's last frame, or the last at or before `--time` (`cemdem replay --export-start`), the solid fraction of the
union of its spheres in the band zmin-zmax, in shells of the cross-section by the distance to
the nearest side wall (0-2, 2-5, 5-10, 10-20 um and beyond 20 um), and in the whole
cross-section. The union is counted on a cubic lattice of points, `--spacing` apart: for spheres
placed independently of the lattice the expected count of points inside a body is its volume
over the cell's, so the count has no bias, only a scatter far below the beds' own (the whole
cross-section is printed beside `cemdem replay`'s exact value over the same band, which it
should match to about 0.001). With `--pairs` the recordings go in pairs, with adhesion first,
and each shell's ratio is printed too.

The box's side is the square root of the recording's floor area (`cemdem replay --json`), so
square boxes only. Needs numpy.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

try:
    import numpy as np
except ImportError:
    np = None

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHELLS_UM = [0.0, 2.0, 5.0, 10.0, 20.0, float("inf")]


def replay(cemdem, args):
    """`cemdem replay` with `args`, its standard output; its own error message where it fails."""
    done = subprocess.run([cemdem, "replay"] + args, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"cemdem replay {' '.join(args)}: {done.stderr.strip()}")
    return done.stdout


def replay_json(cemdem, path, zmin, zmax, when):
    return json.loads(replay(cemdem, [path, "--json", "--levels", "1", "--zmin", f"{zmin:g}", "--zmax", f"{zmax:g}"] + when))


def frame_spheres(cemdem, path, when):
    """The chosen frame's sphere centres and radii [m], an array of rows x, y, z, r."""
    with tempfile.TemporaryDirectory() as tmp:
        csv = os.path.join(tmp, "frame.csv")
        replay(cemdem, [path, "--export-start", csv] + when)
        return np.genfromtxt(csv, delimiter=",", skip_header=1, usecols=(0, 1, 2, 3))


def solid(spheres, side, zmin, zmax, spacing, periodic):
    """A boolean lattice over side x side x (zmax - zmin) [m], points `spacing` apart at the
    cells' centres, true inside any sphere (and the sphere's images across periodic sides)."""
    n = int(round(side / spacing))
    nz = int(round((zmax - zmin) / spacing))
    h = side / n
    grid = np.zeros((n, n, nz), dtype=bool)
    axis = (np.arange(n) + 0.5) * h
    zaxis = zmin + (np.arange(nz) + 0.5) * ((zmax - zmin) / nz)
    shifts = [-side, 0.0, side] if periodic else [0.0]
    if periodic:
        spheres = spheres.copy()
        spheres[:, :2] %= side
    for x, y, z, r in in_band(spheres, zmin, zmax):
        kz = np.nonzero(np.abs(zaxis - z) < r)[0]
        if kz.size == 0:
            continue
        dz2 = (zaxis[kz] - z) ** 2
        for sx in shifts:
            kx = np.nonzero(np.abs(axis - (x + sx)) < r)[0]
            if kx.size == 0:
                continue
            for sy in shifts:
                ky = np.nonzero(np.abs(axis - (y + sy)) < r)[0]
                if ky.size == 0:
                    continue
                d2 = ((axis[kx] - x - sx) ** 2)[:, None, None] + ((axis[ky] - y - sy) ** 2)[None, :, None] + dz2[None, None, :]
                block = grid[kx[0]:kx[-1] + 1, ky[0]:ky[-1] + 1, kz[0]:kz[-1] + 1]
                block |= d2 < r * r
    return grid, axis


def in_band(spheres, zmin, zmax):
    return spheres[(spheres[:, 2] + spheres[:, 3] > zmin) & (spheres[:, 2] - spheres[:, 3] < zmax)]


def fractions(grid, axis, side, regions_um):
    """The solid fraction in each region (lo, hi) of distance to the nearest side wall [um]."""
    d = np.minimum(axis, side - axis)
    wall = np.minimum(d[:, None], d[None, :]) * 1e6
    column = grid.mean(axis=2)
    out = []
    for lo, hi in regions_um:
        mask = (wall >= lo) & (wall < hi)
        out.append(float(column[mask].mean()) if mask.any() else float("nan"))
    return out


def shells(grid, axis, side):
    """The solid fraction in each shell of SHELLS_UM, and in the whole cross-section."""
    return fractions(grid, axis, side, list(zip(SHELLS_UM, SHELLS_UM[1:]))), float(grid.mean())


def region_fractions(cemdem, path, side, zmin_um, zmax_um, regions_um, periodic=False, spacing_um=0.2):
    """The last frame's solid fraction over zmin-zmax [um] in a box of side `side` [m], in each
    region (lo, hi) of distance to the nearest side wall [um]: for bench/packing-study.py."""
    grid, axis = solid(frame_spheres(cemdem, path, []), side, zmin_um * 1e-6, zmax_um * 1e-6, spacing_um * 1e-6,
                       periodic)
    return fractions(grid, axis, side, regions_um)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("recordings", nargs="+")
    parser.add_argument("--zmin", type=float, default=20.0, help="lower end of the band [um]")
    parser.add_argument("--zmax", type=float, default=80.0, help="upper end of the band [um]")
    parser.add_argument("--spacing", type=float, default=0.2, help="the lattice's spacing [um]")
    parser.add_argument("--periodic", action="store_true", help="periodic sides: spheres' images count")
    parser.add_argument("--time", type=float, help="the last frame at or before this simulated time [s]; default the last")
    parser.add_argument("--pairs", action="store_true", help="recordings in pairs, with adhesion first: print ratios")
    args = parser.parse_args()
    if np is None:
        sys.exit("bench/wall-gap.py needs numpy: pip install numpy")
    if args.pairs and len(args.recordings) % 2:
        sys.exit("--pairs needs an even number of recordings: with adhesion, without, ...")
    if not 0.0 <= args.zmin < args.zmax:
        sys.exit(f"--zmin {args.zmin} and --zmax {args.zmax}: need 0 <= zmin < zmax [um]")
    cemdem = os.environ.get("CEMDEM", os.path.join(ROOT, "target", "release", "cemdem"))
    when = ["--time", f"{args.time!r}"] if args.time is not None else []
    heads = [f"{lo:g}-{hi:g} um" if hi != float("inf") else f"beyond {lo:g} um" for lo, hi in zip(SHELLS_UM, SHELLS_UM[1:])]
    print(f"Solid fraction over z = {args.zmin:g}-{args.zmax:g} um by the distance to the nearest side wall "
          f"(lattice {args.spacing:g} um{', periodic images' if args.periodic else ''})\n")
    print("| recording | " + " | ".join(heads) + " | whole | cemdem replay (exact) |")
    print("| --- |" + " ---: |" * (len(heads) + 2))
    rows = []
    for path in args.recordings:
        report = replay_json(cemdem, path, args.zmin, args.zmax, when)
        side = report["area_m2"] ** 0.5
        grid, axis = solid(frame_spheres(cemdem, path, when), side, args.zmin * 1e-6, args.zmax * 1e-6, args.spacing * 1e-6,
                           args.periodic)
        by_shell, whole = shells(grid, axis, side)
        rows.append(by_shell + [whole])
        exact = report["levels"][0]["packing_density"]
        print(f"| {path} | " + " | ".join(f"{v:.3f}" for v in by_shell) + f" | {whole:.3f} | {exact:.3f} |", flush=True)
    if args.pairs:
        print("\nRatios, with adhesion over without\n")
        print("| pair | " + " | ".join(heads) + " | whole |")
        print("| --- |" + " ---: |" * (len(heads) + 1))
        for k in range(0, len(rows), 2):
            ratio = [a / b if b > 0 else float("nan") for a, b in zip(rows[k], rows[k + 1])]
            print(f"| {args.recordings[k]} | " + " | ".join(f"{v:.3f}" for v in ratio) + " |")


if __name__ == "__main__":
    main()
