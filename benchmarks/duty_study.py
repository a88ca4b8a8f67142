"""Measurements of docs/duty.md: the DC bus's braking power per drive tick and over the moving windows
(drive.bus_windows_s), the motors' heating, and their sensitivity to the rolling resistance.

    .venv/bin/python benchmarks/duty_study.py [--paths 1,2,3,4] [--controllers lqi,empc-preview]
                                              [--friction 0.05] [--workers 2]

Each (rolling resistance, path, controller) is one run at drive fidelity, seed 0, both axes' rolling_friction
set to the value (the paper's 0.05 is the default); one Markdown row per run and axis.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor

from lgcf.params import FacilityParams, with_values
from lgcf.sim.api import simulate

HEADER = ("| rolling resistance | path | controller | axis | regen energy (kJ) | regen peak per tick (kW) | "
          "over 1 ms (kW) | over 10 ms (kW) | bus current per tick / 1 ms / 10 ms (A) | I^2t load, worst motor |")


def run(job: tuple) -> list[str]:
    """The rows of one run: (rolling resistance, path, controller)."""
    mu, path, controller = job
    params = with_values(FacilityParams(), {"crane.rolling_friction": mu, "trolley.rolling_friction": mu})
    m = simulate(path, controller, "drive", params, 0).metrics
    rows = []
    for axis in ("crane", "trolley"):
        a = m[axis]
        w, i = a["regen_peak_power_window_w"], a["peak_bus_current_window_a"]
        rows.append(f"| {mu:g} | {path} | {controller} | {axis} | {a['regen_energy_j'] / 1e3:.1f} | "
                    f"{a['regen_peak_power_w'] / 1e3:.1f} | {w[0] / 1e3:.1f} | {w[1] / 1e3:.1f} | "
                    f"{a['peak_bus_current_a']:.1f} / {i[0]:.1f} / {i[1]:.1f} | {max(a['motor_thermal_load']):.2f} |")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", default="1,2,3,4")
    ap.add_argument("--controllers", default="lqi,empc-preview")
    ap.add_argument("--friction", default="0.05", help="rolling resistances, comma-separated")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    jobs = [(float(mu), p, c) for mu in args.friction.split(",") for p in args.paths.split(",")
            for c in args.controllers.split(",")]
    print(HEADER)
    print("|" + " --- |" * HEADER.count(" | ") + " --- |")
    with ProcessPoolExecutor(args.workers) as pool:
        for rows in pool.map(run, jobs):
            print("\n".join(rows), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
