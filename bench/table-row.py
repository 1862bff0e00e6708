"""One row of the scaling tables in BENCHMARKS.md from a `cemdem bench --json` summary:
particles, steps, particle-steps/s (list builds included), ns per particle-step of the pair
forces and the integration (the steady part of the step), us per step by stage, pairs and engine bytes per particle,
and with --rss the peak resident memory per particle.

    python3 bench/table-row.py bench.json [--rss]
"""
import json
import sys

d = json.load(open(sys.argv[1]))
u = d["us_per_step"]
cells = [
    f"{d['particles']:,}",
    f"{d['steps']:,}",
    f"{d['particle_steps_per_s']:.3e}",
    f"{(u['forces'] + u['integration']) * 1e3 / d['particles']:.1f}",
    f"{u['neighbours']:.0f}, {u['forces']:.0f}, {u['integration']:.0f}",
    f"{d['pairs_per_particle']:.2f}",
    f"{d['engine_bytes_per_particle']:.0f}",
]
if "--rss" in sys.argv[2:]:
    cells.append(f"{d['peak_rss_bytes_per_particle']:.0f}")
print("| " + " | ".join(cells) + " |")
