"""Design-study throughput: one local worker against two on the same grid (the baseline, measured in the same
run), and a large kinematic grid against its 10-minute target.

    .venv/bin/python benchmarks/bench_design.py [--designs 500] [--pairs 3] [--skip-large]

Prints runs per second for 1 and 2 workers, run in turn ``--pairs`` times, and the median of the pairs' ratios
(target >= 1.8x on 2 cores), then the wall time of a grid of ``--designs`` designs x paths 1-4 x seeds 0-2 at
kinematic fidelity (target <= 600 s on 2 cores).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from lgcf.studies.design import run_design, spec_from_dict


def grid_spec(n_designs: int) -> dict:
    """A kinematic grid of at least ``n_designs`` designs: LQI over vision rate and noise and the crane's gear."""
    side = max(2, round(n_designs ** (1 / 3)))
    gears = max(1, -(-n_designs // side**2))  # rounded up
    return {"fidelity": "kinematic", "paths": ["1", "2", "3", "4"], "seeds": [0, 1, 2], "search": "grid",
            "requirements": {"max_error_m": 0.5},
            "variables": {"controller": ["lqi"],
                          "sensors.vision_period_s": [float(x) for x in np.linspace(0.01, 0.05, side)],
                          "sensors.vision_noise_m": [float(x) for x in np.linspace(0.002, 0.01, side)],
                          "crane.gear_ratio": [float(x) for x in np.linspace(9.0, 11.0, gears)]}}


def timed(spec, workers: int) -> tuple[float, int]:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_design(spec, Path(tmp) / "out", workers=workers, progress=False)
        return time.perf_counter() - t0, result.summary["executed"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=500)
    ap.add_argument("--pairs", type=int, default=3, help="1-worker / 2-worker pairs, run in turn (default 3)")
    ap.add_argument("--skip-large", action="store_true")
    args = ap.parse_args()
    timed(spec_from_dict(grid_spec(8)), 2)  # warm the compiled kernels' caches
    small = spec_from_dict(grid_spec(27))
    ratios = []
    for pair in range(args.pairs):  # in turn, so that a drift of the machine's speed falls on both
        rates = {}
        for workers in (1, 2):
            wall, runs = timed(small, workers)
            rates[workers] = runs / wall
        ratios.append(rates[2] / rates[1])
        print(f"pair {pair + 1}: 1 worker {rates[1]:.2f} runs/s, 2 workers {rates[2]:.2f} runs/s ({runs} runs each): "
              f"{ratios[-1]:.2f}x")
    print(f"2 workers / 1 worker, median of {len(ratios)} pairs: {float(np.median(ratios)):.2f}x (target >= 1.8x)")
    if not args.skip_large:
        large = spec_from_dict(grid_spec(args.designs))
        wall, runs = timed(large, 2)
        print(f"grid of {len(large.designs())} designs x {len(large.pairs())} runs = {runs} runs on 2 workers: "
              f"{wall:.0f} s (target <= 600 s)")


if __name__ == "__main__":
    main()
