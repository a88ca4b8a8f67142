"""Drive-kernel speed: simulated seconds per wall second (real-time factor, RTF) on one core.

Cases (10 kHz, sensor noise on, ramp to the design speed, field weakening on):
  one motor (the crane motor with a quarter of the crane mass), the crane axis (4 motors), both axes
  (6 motors) with today's rigid axes, and both axes with the planar bridge (``both-planar``: two end
  trucks, six wheels with their own shafts, cross-coupled), each with average and switching PWM.
Baselines measured in the same run:
  * always: the plain-Python twin of the same kernel (NUMBA_DISABLE_JIT=1, in a subprocess) on a short run;
  * where it installs: motulator 0.18's PMSM current-vector control with the crane motor
    (benchmarks/motulator_baseline.py), run by the interpreter given with --motulator-python or the
    environment variable LGCF_MOTULATOR_PYTHON (a separate Python >= 3.12 venv, never an lgcf dependency).

    python benchmarks/bench_drive.py [--seconds 10] [--json] [--motulator-python PATH]
    python benchmarks/bench_drive.py --compare TREE [--pairs 7] [--seconds 10] [--json]

``--compare TREE`` (another checkout's root, with its src/ and benchmarks/) measures this tree against it: one
worker process per tree (PYTHONPATH the tree's src, its own benchmarks/bench_drive.py) runs each case in turn,
the two trees' runs of a case back to back and which goes first alternating; the result per case is the median
over the pairs of this tree's RTF(cpu) over the other's (1: as fast; below: slower).

Targets: both axes (rigid and planar), average PWM >= 100x real time; switching PWM >= 5x. On a shared machine the
CPU-time figure (simulated seconds per CPU second of this process) is what an idle core would give; the
ratios compare with baselines run in the same conditions.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from lgcf.layout import AS_SPEED
from lgcf.params.schema import FacilityParams, with_values
from lgcf.sim.drive_run import ramp_profile, run_drive

HERE = Path(__file__).resolve().parent
TWIN_CODE = """
import json, sys
sys.path.insert(0, sys.argv[1])
from bench_drive import measure
print(json.dumps(measure(sys.argv[2], sys.argv[3], float(sys.argv[4]))))
"""
WORKER_CODE = """
import json, sys
sys.path.insert(0, sys.argv[1])
from bench_drive import measure
for line in sys.stdin:
    case, pwm, seconds = line.split()
    print(json.dumps(measure(case, pwm, float(seconds))), flush=True)
"""
CASES = ("motor", "crane", "both", "both-planar")
PWMS = ("average", "switching")


def case_params(case: str) -> tuple[FacilityParams, tuple]:
    """Parameters and simulated axes of a case: 'motor', 'crane', 'both' or 'both-planar'."""
    p = FacilityParams()
    if case == "both-planar":
        return with_values(p, {"bridge.model": "planar"}), ("crane", "trolley")
    if case == "motor":
        return with_values(p, {"crane.n_motors": 1, "crane.mass_kg": p.crane.mass_kg / 4}), ("crane",)
    return p, ("crane",) if case == "crane" else ("crane", "trolley")


def measure(case: str, pwm: str, seconds: float) -> dict:
    """Run one case for ``seconds`` of simulated time; wall time includes drawing the sensor noise."""
    p, axes = case_params(case)
    ts = p.sensors.drive_period_s
    t = np.arange(round(seconds / ts)) * ts
    cmd = np.column_stack([ramp_profile(t, p.axis(a).design_speed_mps, p.axis(a).accel_limit_mps2) for a in axes])
    run_drive(p, cmd[:10], axes=axes, pwm=pwm, log_every=10)  # compile or load the cache
    cpu0 = time.process_time()
    r = run_drive(p, cmd, axes=axes, pwm=pwm, seed=1, log_every=1000)
    cpu = time.process_time() - cpu0
    return {"case": case, "pwm": pwm, "simulated_s": r.simulated_s, "wall_s": r.wall_s, "cpu_s": cpu,
            "rtf": r.simulated_s / r.wall_s, "rtf_cpu": r.simulated_s / cpu,
            "final_speed_mps": [float(v) for v in r.arrays.axis_state[:, AS_SPEED]]}


def plain_python_twin(case: str, pwm: str, seconds: float) -> dict:
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", TWIN_CODE, str(HERE), case, pwm, str(seconds)], env=env,
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def tree_worker(tree: Path) -> subprocess.Popen:
    """A process that runs :func:`measure` with the lgcf of source tree ``tree`` for each line ``case pwm
    seconds`` it reads, one JSON line each."""
    return subprocess.Popen([sys.executable, "-c", WORKER_CODE, str(tree / "benchmarks")], text=True,
                            env={**os.environ, "PYTHONPATH": str(tree / "src")}, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE)


def compare(other: Path, pairs: int, seconds: float) -> list[dict]:
    """Per case the median over ``pairs`` of this tree's RTF(cpu) over ``other``'s: the two trees' runs of a
    case back to back, which one first alternating."""
    this = HERE.parent
    cases = [(case, pwm) for case in CASES for pwm in PWMS]
    ratios = [[] for _ in cases]
    workers = {this: tree_worker(this), other: tree_worker(other)}
    try:
        for i in range(pairs):
            for j, (case, pwm) in enumerate(cases):
                rtf = {}
                for tree in ((this, other) if (i + j) % 2 == 0 else (other, this)):
                    workers[tree].stdin.write(f"{case} {pwm} {seconds}\n")
                    workers[tree].stdin.flush()
                    rtf[tree] = json.loads(workers[tree].stdout.readline())["rtf_cpu"]
                ratios[j].append(rtf[this] / rtf[other])
    finally:
        for w in workers.values():
            w.stdin.close()
            w.wait()
    return [{"case": case, "pwm": pwm, "ratio_median": float(np.median(r)), "ratios": r}
            for (case, pwm), r in zip(cases, ratios, strict=True)]


def motulator(python: str | None, pwm: str, seconds: float) -> dict | None:
    if not python or not Path(python).exists():
        return None
    proc = subprocess.run([python, str(HERE / "motulator_baseline.py"), pwm, str(seconds)], capture_output=True,
                          text=True)
    if proc.returncode != 0:
        return None
    res = json.loads(proc.stdout)
    res["rtf"] = res["simulated_s"] / res["wall_s"]
    return res


def _cpu_idle_ticks() -> dict[int, int]:
    idle = {}
    with open("/proc/stat") as fh:
        for line in fh:
            name, *vals = line.split()
            if name.startswith("cpu") and name != "cpu":
                idle[int(name[3:])] = int(vals[3])
    return idle


def pin_one_core() -> str:
    """Pin this process to the allowed CPU that was idlest over the last 0.5 s (Linux), else leave it."""
    if not (hasattr(os, "sched_setaffinity") and Path("/proc/stat").exists()):
        return "not pinned"
    allowed = os.sched_getaffinity(0)
    before = _cpu_idle_ticks()
    time.sleep(0.5)
    after = _cpu_idle_ticks()
    cpu = max(allowed, key=lambda c: after.get(c, 0) - before.get(c, 0))
    os.sched_setaffinity(0, {cpu})
    return f"pinned to CPU {cpu}, load average {os.getloadavg()[0]:.2f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per lgcf case")
    ap.add_argument("--twin-seconds", type=float, default=0.02, help="simulated seconds for the Python twin")
    ap.add_argument("--motulator-seconds", type=float, default=1.0, help="simulated seconds for motulator")
    ap.add_argument("--motulator-python", default=os.environ.get("LGCF_MOTULATOR_PYTHON"))
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--compare", type=Path, metavar="TREE", help="another source tree to measure this one against")
    ap.add_argument("--pairs", type=int, default=7, help="alternating pairs of runs with --compare")
    args = ap.parse_args(argv)
    pinned = pin_one_core()
    if args.compare:
        rows = compare(args.compare.resolve(), args.pairs, args.seconds)
        if args.json:
            json.dump({"cpu": pinned, "compare": str(args.compare), "pairs": args.pairs, "rows": rows}, sys.stdout,
                      indent=2)
            print()
            return 0
        print(f"this tree over {args.compare}: RTF(cpu) ratio, median of {args.pairs} alternating pairs, {pinned}")
        for r in rows:
            print(f"{r['case']:11s} {r['pwm']:10s} {r['ratio_median']:7.3f}  "
                  f"(pairs {min(r['ratios']):.3f} .. {max(r['ratios']):.3f})")
        print(f"all cases: median {np.median([x for r in rows for x in r['ratios']]):.3f}")
        return 0
    rows = [measure(case, pwm, args.seconds) for case in CASES for pwm in PWMS]
    twin = {pwm: plain_python_twin("both", pwm, args.twin_seconds) for pwm in ("average", "switching")}
    mot = {pwm: motulator(args.motulator_python, pwm, args.motulator_seconds * (1 if pwm == "average" else 0.2))
           for pwm in ("average", "switching")}
    for r in rows:
        r["ratio_vs_python_twin"] = r["rtf"] / twin[r["pwm"]]["rtf"] if r["case"] == "both" else None
        m = mot[r["pwm"]]
        r["ratio_vs_motulator"] = r["rtf"] / m["rtf"] if (m and r["case"] == "motor") else None
    report = {"cpu": pinned, "lgcf": rows, "python_twin": twin, "motulator": mot}
    if args.json:
        json.dump(report, sys.stdout, indent=2)
        print()
        return 0
    print(f"drive kernel, 10 kHz, {args.seconds:g} s simulated per case, {pinned}")
    print("RTF: simulated s per wall s; RTF(cpu): per CPU second of this process (= wall on an idle core)")
    print(f"{'case':11s} {'pwm':10s} {'RTF':>9s} {'RTF(cpu)':>9s} {'x twin':>9s} {'x motulator':>12s}")
    for r in rows:
        tw = f"{r['ratio_vs_python_twin']:9.0f}" if r["ratio_vs_python_twin"] else f"{'':9s}"
        mo = f"{r['ratio_vs_motulator']:12.0f}" if r["ratio_vs_motulator"] else f"{'':12s}"
        print(f"{r['case']:11s} {r['pwm']:10s} {r['rtf']:9.1f} {r['rtf_cpu']:9.1f} {tw} {mo}")
    for pwm, t in twin.items():
        print(f"baseline plain-Python twin (both axes, {pwm}): RTF {t['rtf']:.4f} ({t['simulated_s']:g} s simulated)")
    for pwm, m in mot.items():
        if m is None:
            print(f"baseline motulator ({pwm}): motulator not installed, ratio skipped")
        else:
            print(f"baseline motulator 0.18 (one motor, {pwm}): RTF {m['rtf']:.4f} ({m['simulated_s']:g} s simulated)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
