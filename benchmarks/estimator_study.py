"""Measurements of docs/estimation.md: the vision-only rover estimator's error against the true rover.

    .venv/bin/python benchmarks/estimator_study.py [--paths 1,2,3,4] [--seeds 30] [--sigmas 0.01,0.0033,0.0]

For each vision noise sigma (m), path and seed: the estimate at every control instant (what ``simulate()``
hands the controllers, the same seed driving the path's noise and the vision) against the true rover,
position error sqrt(ex^2 + ey^2) and speed error sqrt(evx^2 + evy^2); max and RMS over every instant of the
seeds 0..N-1, per path and over all paths. One Markdown row per (sigma, path), then one per sigma over the
paths.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from lgcf.estimation.rover import estimate_vision
from lgcf.params import FacilityParams, with_values
from lgcf.paths import load_path
from lgcf.sim.api import rover_truth
from lgcf.sim.rover_sensors import faulted_vision, unfrozen


def errors(path: str, sigma_m: float, seeds: range) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and speed (m/s) errors of the estimate at every control instant of every seed."""
    params = with_values(FacilityParams(), {"sensors.vision_noise_m": sigma_m})
    position, speed = [], []
    for seed in seeds:
        desired = load_path(path, seed=seed, params=params)
        t, rover = rover_truth(desired, params)  # the preview MPC's estimate: the vision estimator on the frames
        estimate = estimate_vision(t, unfrozen(faulted_vision(desired, params, seed)), tuple(rover[0]), params).state
        x, y, vx, vy = desired.at(t)
        position.append(np.hypot(estimate[:, 0, 0] - x, estimate[:, 1, 0] - y))
        speed.append(np.hypot(estimate[:, 0, 1] - vx, estimate[:, 1, 1] - vy))
    return np.concatenate(position), np.concatenate(speed)


def cells(position_m: np.ndarray, speed_mps: np.ndarray) -> tuple[str, str]:
    """The table's cells: "p max / RMS" in mm and "v max / RMS" in mm/s."""
    def max_rms(e, decimals):
        return f"{1e3 * e.max():.{decimals}f} / {1e3 * np.sqrt(np.mean(e ** 2)):.{decimals}f}"
    return max_rms(position_m, 1), max_rms(speed_mps, 0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", default="1,2,3,4")
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--sigmas", default="0.01,0.0033,0.0", help="vision noise sigmas (m), comma-separated")
    args = ap.parse_args(argv)
    paths, seeds = args.paths.split(","), range(args.seeds)
    print("| sigma (m) | path | p max / RMS (mm) | v max / RMS (mm/s) |")
    print("|---|---|---|---|")
    for sigma in (float(s) for s in args.sigmas.split(",")):
        runs = [errors(p, sigma, seeds) for p in paths]
        for p, (position, speed) in zip(paths, runs, strict=True):
            print(f"| {sigma:g} | {p} | " + " | ".join(cells(position, speed)) + " |")
        pooled = (np.concatenate([r[0] for r in runs]), np.concatenate([r[1] for r in runs]))
        print(f"| {sigma:g} | {','.join(paths)} | " + " | ".join(cells(*pooled)) + " |")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
