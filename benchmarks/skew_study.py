"""Measurements of docs/skew.md: the planar bridge's skew under the three synchronisation schemes, the
position controllers' dP against the rigid single-body axis, and the disturbance observer against the PI
speed loop alone.

    .venv/bin/python benchmarks/skew_study.py skew [--seeds 10] [--workers 2]
    .venv/bin/python benchmarks/skew_study.py dp [--seeds 10] [--controllers pi,lqi,empc,empc-preview]
    .venv/bin/python benchmarks/skew_study.py observer

All runs at drive fidelity (average PWM). The skew runs raise the supervisor's skew stop to 1 m so that the
uncontrolled schemes' skew is measured to the end of the path (their warning, and the stop they would
trip at the default 0.05 m, are counted from the same runs). ``span`` is a path written here: the rover
crosses the field diagonally while the trolley sweeps the whole span twice (y from -9.5 m to +9.5 m and
back), the crane 60 m along X.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from lgcf.params.schema import SYNC_SCHEMES, FacilityParams, with_values
from lgcf.sim.api import simulate

PATHS = ("1", "2", "3", "4", "figure8", "slalom", "estop", "accel-step", "span")
SPAN_CSV = Path(tempfile.gettempdir()) / "lgcf_span_crossing.csv"


def write_span_path(file: Path = SPAN_CSV) -> Path:
    """The rover crossing the field while the trolley sweeps the span (t, x, y in s, m): at most 3.9 m/s."""
    t = np.arange(0.0, 48.0 + 1e-9, 0.01)
    x = -38.0 + 60.0 * (t / 48.0 - np.sin(2 * math.pi * t / 48.0) / (2 * math.pi))
    y = -9.5 * np.cos(2 * math.pi * t / 24.0)
    np.savetxt(file, np.column_stack([t, x, y]), delimiter=",", header="t,x,y", comments="", fmt="%.6f")
    return file


def path_arg(name: str) -> str:
    return str(write_span_path()) if name == "span" else name


def run_one(job):
    """One drive-fidelity run; returns its figures."""
    path, controller, sync, seed, extra = job
    values = {"supervisor.skew_stop_m": 1.0, **extra}
    if sync != "rigid":
        values.update({"bridge.model": "planar", "bridge.sync": sync})
    params = with_values(FacilityParams(), values)
    r = simulate(path_arg(path), controller, "drive", params, seed)
    m = r.metrics
    out = {"path": path, "controller": controller, "sync": sync, "seed": seed, "dP_m": m["max_error_m"],
           "rms_dP_m": m["rms_error_m"], "trips": sum(e["event"] == "trip" for e in m["events"])}
    if "bridge" in m:
        b = m["bridge"]
        skew = np.abs(r.signals["skew_measured_m"])
        out.update(skew_m=b["max_skew_m"], contacts=b["flange_contacts"],
                   would_stop=bool(np.any(skew > FacilityParams().supervisor.skew_stop_m)),
                   slip_s=sum(w["slip_time_s"] for w in b["wheels"]))
    return out


def run_all(jobs, workers):
    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(run_one, jobs, chunksize=1))


def skew_table(seeds: int, workers: int) -> None:
    jobs = [(p, "pi", s, seed, {}) for p in PATHS for s in SYNC_SCHEMES for seed in range(seeds)]
    rows = run_all(jobs, workers)
    print(f"| path | {' | '.join(f'{s}: max skew (mm), contacts, stops' for s in SYNC_SCHEMES)} |")
    print("| --- |" + " --- |" * len(SYNC_SCHEMES))
    for p in PATHS:
        cells = []
        for s in SYNC_SCHEMES:
            sel = [r for r in rows if r["path"] == p and r["sync"] == s]
            cells.append(f"{1e3 * max(r['skew_m'] for r in sel):.2f}, {sum(r['contacts'] for r in sel)}, "
                         f"{sum(r['would_stop'] for r in sel)}/{len(sel)}")
        print(f"| {p} | {' | '.join(cells)} |")


def dp_table(seeds: int, workers: int, controllers, paths=("1", "2", "3", "4")) -> None:
    jobs = [(p, c, s, seed, {}) for c in controllers for p in paths for s in ("rigid", "cross-coupled")
            for seed in range(seeds)]
    rows = run_all(jobs, workers)
    print("| controller | path | rigid: mean max dP (m) | planar, cross-coupled | change |")
    print("| --- | --- | --- | --- | --- |")
    for c in controllers:
        for p in paths:
            means = [np.mean([r["dP_m"] for r in rows if r["controller"] == c and r["path"] == p and r["sync"] == s])
                     for s in ("rigid", "cross-coupled")]
            print(f"| {c} | {p} | {means[0]:.4f} | {means[1]:.4f} | {100 * (means[1] / means[0] - 1):+.2f} % |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("table", choices=("skew", "dp"))
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--controllers", default="pi,lqi,empc,empc-preview")
    args = ap.parse_args(argv)
    if args.table == "skew":
        skew_table(args.seeds, args.workers)
    else:
        dp_table(args.seeds, args.workers, args.controllers.split(","))
    return 0


if __name__ == "__main__":
    sys.exit(main())
