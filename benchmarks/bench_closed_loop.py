"""Benchmark: full-fidelity closed loop (both axes, six motors, 10 kHz drives, 200 Hz position loop) with
the explicit law evaluated inside the compiled engine, in simulated seconds per wall second on one core.

Baseline measured in the same run: the same loop driven from Python, one position step at a time (the
controller called from Python every 5 ms around compiled blocks of 50 drive ticks), with the same
explicit law; and the online MPC (daqp) in that Python driver. The ratio compiled / baseline is printed.
Each run's controller unit (vision intake, estimator, supervisor, controllers, limiter) is stepped inside
the loop. Beside the vision-only preview, the preview on the fusion estimator with all sensors (vision,
cable angle, telemetry; docs/sensors.md): the compiled engine and the engine plus the fusion's estimate,
which is computed before the loop.

Run: python benchmarks/bench_closed_loop.py [--path 3] [--repeats 3]
     python benchmarks/bench_closed_loop.py --compare TREE [--pairs 3] [--path 3]

``--compare TREE`` (another checkout's root, with its src/) measures whole runs of ``simulate()`` in this tree
against it: kinematic PI and preview MPC, and the preview MPC at drive fidelity on the vision alone and on all
sensors. Each run is a fresh process (PYTHONPATH the tree's src) that runs the case once to compile or load
its numba cache, then times a second run in CPU seconds; the two trees' processes of a case run back to back,
which goes first alternating; the result per case is the median over the pairs of this tree's CPU time over
the other's (1: as fast; above: slower).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from lgcf.params import FacilityParams  # noqa: E402
from lgcf.paths import load_path  # noqa: E402
from lgcf.sim.api import prepare_run  # noqa: E402
from lgcf.sim.closed_loop import run_closed_loop  # noqa: E402


def timed(fn, repeats):
    """Best (wall, CPU) seconds of ``fn()`` over ``repeats`` calls."""
    best = (float("inf"), float("inf"))
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        best = min(best, (time.perf_counter() - t0, time.process_time() - c0))
    return best


def loop(params, run, compiled=True, n_steps=None):
    n = len(run.t_s) if n_steps is None else n_steps
    return lambda: run_closed_loop(params, run.unit, run.packets, n, run.x0_m, seed=0, compiled=compiled)


WORKER = """
import json, sys, time
from lgcf.sim.api import simulate
path, controller, fidelity, sensors = sys.argv[1], sys.argv[2], sys.argv[3], tuple(sys.argv[4].split(","))
simulate(path, controller, fidelity, sensors=sensors)
t0 = time.process_time()
simulate(path, controller, fidelity, sensors=sensors)
print(json.dumps(time.process_time() - t0))
"""
COMPARE_CASES = (("pi", "kinematic", "vision"), ("empc-preview", "kinematic", "vision"),
                 ("empc-preview", "drive", "vision"), ("empc-preview", "drive", "vision,cable-angle,telemetry"))


def cpu_seconds(tree: Path, path: str, case: tuple) -> float:
    """CPU seconds of one timed run of ``case`` in the checkout ``tree`` (a fresh process)."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src"), "NUMBA_NUM_THREADS": "1"}
    done = subprocess.run([sys.executable, "-c", WORKER, path, *case], env=env, capture_output=True, text=True,
                          check=True)
    return json.loads(done.stdout.splitlines()[-1])


def compare(other: Path, path: str, pairs: int) -> None:
    here = Path(__file__).resolve().parents[1]
    print(f"path {path}: CPU time of this tree ({here}) over {other}'s, median of {pairs} alternating pairs")
    for case in COMPARE_CASES:
        ratios = []
        for i in range(pairs):
            order = (here, other) if i % 2 == 0 else (other, here)
            cpu = {tree: cpu_seconds(tree, path, case) for tree in order}
            ratios.append(cpu[here] / cpu[other])
        label = f"{case[0]}, {case[1]}, sensors {case[2]}"
        print(f"  {label:60s} {statistics.median(ratios):6.3f}  (pairs {', '.join(f'{r:.3f}' for r in ratios)})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--path", default="3")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--compare", metavar="TREE", type=Path, help="another checkout to measure this tree against")
    ap.add_argument("--pairs", type=int, default=3)
    args = ap.parse_args()
    if args.compare:
        compare(args.compare.resolve(), args.path, args.pairs)
        return
    params = FacilityParams()
    desired = load_path(args.path, seed=0, params=params)
    cases = {}
    for name in ("empc", "empc-preview"):
        run = prepare_run(desired, params, name)
        loop(params, run, n_steps=400)()  # compile (or load the numba cache)
        cases[f"{name}, compiled engine"] = timed(loop(params, run), args.repeats)
        cases[f"{name}, Python driver (baseline)"] = timed(loop(params, run, compiled=False), 1)
    full = ("vision", "cable-angle", "telemetry")
    run = prepare_run(desired, params, "empc-preview", 0, full)  # compiles (or loads the numba cache)
    estimator = timed(lambda: prepare_run(desired, params, "empc-preview", 0, full), args.repeats)
    engine = timed(loop(params, run), args.repeats)
    cases["empc-preview on all sensors, compiled engine"] = engine
    cases["empc-preview on all sensors, fusion estimator + engine"] = (engine[0] + estimator[0],
                                                                       engine[1] + estimator[1])
    cases["online MPC (daqp), Python driver"] = timed(loop(params, prepare_run(desired, params, "mpc")), 1)
    sim_s = desired.duration_s
    print(f"path {args.path}: {sim_s:.2f} s simulated, both axes, 6 motors, 10 kHz, average PWM, one thread")
    for label, (wall, cpu) in cases.items():
        print(f"  {label:55s} {wall:7.3f} s wall  {sim_s / wall:7.1f}x real time  ({sim_s / cpu:7.1f}x per CPU s)")
    for name in ("empc", "empc-preview"):
        ratio = cases[f"{name}, Python driver (baseline)"][0] / cases[f"{name}, compiled engine"][0]
        print(f"  ratio compiled / Python driver ({name}): {ratio:.1f}x")


if __name__ == "__main__":
    main()
