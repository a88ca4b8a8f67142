"""Regenerate the golden runs from the current code: ``python tests/golden/regenerate.py``.

Writes ``runs/<name>.json`` for each case of :data:`CASES` (its description, metrics, events and each signal at
:data:`POINTS` evenly spaced samples) and ``laws.json`` (region counts and tree depths of the default explicit
laws). Only public names are used (``simulate``, ``Fault``, the result's ``signals`` and ``metrics``, the
controller registry and each explicit controller's ``law``), so the files survive internal refactors;
``tests/test_golden.py`` reruns them.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RUNS = HERE / "runs"
LAWS = HERE / "laws.json"
POINTS = 200
COMMAND = "python tests/golden/regenerate.py"

# name -> the run's description: simulate()'s arguments, faults as Fault fields, sensors (default: the
# vision); default parameters
CASES = {
    "path1-lqi-kinematic": {"path": 1, "controller": "lqi", "fidelity": "kinematic", "seed": 1, "faults": []},
    "path3-empc-kinematic": {"path": 3, "controller": "empc", "fidelity": "kinematic", "seed": 2, "faults": []},
    "slalom-empc-preview-kinematic": {"path": "slalom", "controller": "empc-preview", "fidelity": "kinematic",
                                      "seed": 3, "faults": []},
    "path2-lqi-drive": {"path": 2, "controller": "lqi", "fidelity": "drive", "seed": 1, "faults": []},
    "path3-empc-preview-drive": {"path": 3, "controller": "empc-preview", "fidelity": "drive", "seed": 1,
                                 "faults": []},
    "estop-empc-drive": {"path": "estop", "controller": "empc", "fidelity": "drive", "seed": 4, "faults": []},
    "path4-empc-preview-drive-vision-dropout": {
        "path": 4, "controller": "empc-preview", "fidelity": "drive", "seed": 2,
        "faults": [{"kind": "vision_dropout", "start_s": 8.0, "duration_s": 2.5}]},  # coasting ends: trip, stop
    "accel-step-lqi-drive-motor-failure": {
        "path": "accel-step", "controller": "lqi", "fidelity": "drive", "seed": 5,
        "faults": [{"kind": "motor_failure", "start_s": 6.0, "axis": "crane", "motor": 1}]},
    "path3-empc-preview-drive-all-sensors-telemetry-bias": {  # the fusion estimator excludes the telemetry
        "path": 3, "controller": "empc-preview", "fidelity": "drive", "seed": 1,
        "faults": [{"kind": "telemetry_bias", "start_s": 6.0, "accel_mps2": 0.5, "axis": "crane"}],
        "sensors": ["vision", "cable-angle", "telemetry"]},
    "path2-pi-kinematic": {"path": 2, "controller": "pi", "fidelity": "kinematic", "seed": 1, "faults": []},
    "path1-pi-drive": {"path": 1, "controller": "pi", "fidelity": "drive", "seed": 2, "faults": []},
    "path4-mpc-kinematic": {"path": 4, "controller": "mpc", "fidelity": "kinematic", "seed": 3, "faults": []},
    "figure8-mpc-preview-drive": {"path": "figure8", "controller": "mpc-preview", "fidelity": "drive", "seed": 1,
                                  "faults": []},
    **{f"path1-empc-preview-drive-planar-{sync}": {
        "path": 1, "controller": "empc-preview", "fidelity": "drive", "seed": 6, "faults": [],
        "params": {"bridge.model": "planar", "bridge.sync": sync}}
       for sync in ("independent", "master-slave", "cross-coupled")},
    **{f"path2-empc-preview-drive-{'-'.join(sensors[1:])}": {
        "path": 2, "controller": "empc-preview", "fidelity": "drive", "seed": 7, "faults": [],
        "sensors": list(sensors)}
       for sensors in (("vision", "cable-angle"), ("vision", "telemetry"), ("vision", "cable-angle", "telemetry"))},
}
# name -> a drive-only run (``lgcf drive``'s arguments); its record holds the command's JSON summary (less its
# timing) and its signals file, so that switching PWM has a golden run too
DRIVE_CASES = {
    "crane-step-switching-drive-only": ["--axis", "crane", "--speed-profile", "step", "--pwm", "switching",
                                        "--duration", "0.3", "--seed", "3"],
    "trolley-ramp-switching-drive-only": ["--axis", "trolley", "--speed-profile", "ramp", "--pwm", "switching",
                                          "--duration", "0.3", "--load-torque", "20", "--seed", "4"],
}
TIMING_KEYS = ("wall_s", "realtime_factor", "files")


def jsonable(value):
    """``value`` as plain JSON data: numpy scalars and arrays to Python numbers and lists, NaN to None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return None if math.isnan(value) else float(value)
    return value


def sample_indices(n: int, points: int = POINTS) -> list[int]:
    """``points`` evenly spaced indices from 0 to n - 1 (all of them when n <= points)."""
    return sorted({int(i) for i in np.linspace(0, n - 1, min(points, n)).round()})


def run_case(run: dict, indices: list[int] | None = None) -> dict:
    """Simulate the described run; its golden record (the signals at ``indices``, default evenly spaced)."""
    from lgcf.params import FacilityParams, with_values
    from lgcf.safety.faults import Fault
    from lgcf.sim.api import simulate

    faults = tuple(Fault(**f) for f in run["faults"])
    params = with_values(FacilityParams(), run.get("params", {}))
    result = simulate(path=run["path"], controller=run["controller"], fidelity=run["fidelity"], seed=run["seed"],
                      params=params, faults=faults, sensors=tuple(run.get("sensors", ("vision",))))
    n = len(result.signals["t_s"])
    indices = sample_indices(n) if indices is None else indices
    idx = np.asarray([i for i in indices if i < n], dtype=int)
    return {"run": run, "n_samples": n, "indices": indices, "metrics": jsonable(result.metrics),
            "signals": {k: jsonable(np.asarray(v)[idx]) for k, v in sorted(result.signals.items())}}


def run_drive_case(args: list[str], indices: list[int] | None = None) -> dict:
    """Run ``lgcf drive ARGS --json --out TMP``; its golden record (summary less timing, signals at ``indices``)."""
    import contextlib
    import io
    import tempfile

    from lgcf.cli import main

    with tempfile.TemporaryDirectory() as tmp:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            status = main(["drive", *args, "--json", "--out", str(Path(tmp) / "run")])
        if status != 0:
            raise RuntimeError(f"lgcf drive {' '.join(args)}: exit {status}")
        summary = {k: v for k, v in json.loads(out.getvalue()).items() if k not in TIMING_KEYS}
        with np.load(Path(tmp) / "run" / "drive_signals.npz") as npz:
            signals = {k: npz[k] for k in npz.files}
    n = len(signals["t_s"])
    indices = sample_indices(n) if indices is None else indices
    idx = np.asarray([i for i in indices if i < n], dtype=int)
    return {"drive": args, "n_samples": n, "indices": indices, "summary": jsonable(summary),
            "signals": {k: jsonable(v[idx]) for k, v in sorted(signals.items())}}


def rerun(record: dict) -> dict:
    """A fresh record of the run ``record`` describes (a simulate() run or a drive-only run)."""
    if "drive" in record:
        return run_drive_case(record["drive"], record["indices"])
    return run_case(record["run"], record["indices"])


def law_sizes() -> dict:
    """``{kind: {axis: {"n_regions", "tree_depth"}}}`` of the default explicit laws (every registered
    controller with ``explicit_law``: empc and empc-preview)."""
    from lgcf.params import FacilityParams
    from lgcf.position.registry import controllers_with, make_controller

    params = FacilityParams()
    sizes = {}
    for kind in controllers_with(explicit_law=True):
        sizes[kind] = {}
        for axis in ("crane", "trolley"):
            law = make_controller(kind, params, axis).law
            sizes[kind][axis] = {"n_regions": int(law.n_regions), "tree_depth": int(law.tree_depth)}
    return sizes


def dumps(record: dict) -> str:
    """JSON with one signal per line (readable diffs)."""
    head = {k: v for k, v in record.items() if k != "signals"}
    text = json.dumps(head, indent=1, sort_keys=True, allow_nan=False)
    if "signals" not in record:
        return text + "\n"
    lines = [f"  {json.dumps(k)}: {json.dumps(v, allow_nan=False)}" for k, v in record["signals"].items()]
    return text[:-2] + ',\n "signals": {\n' + ",\n".join(lines) + "\n }\n}\n"


def main() -> int:
    RUNS.mkdir(exist_ok=True)
    for old in RUNS.glob("*.json"):
        if old.stem not in CASES and old.stem not in DRIVE_CASES:
            old.unlink()
    records = {**{n: lambda run=run: run_case(run) for n, run in CASES.items()},
               **{n: lambda args=args: run_drive_case(args) for n, args in DRIVE_CASES.items()}}
    for name, make in records.items():
        (RUNS / f"{name}.json").write_text(dumps(make()))
        print(f"wrote {RUNS.relative_to(HERE.parents[1]) / name}.json")
    LAWS.write_text(dumps({"laws": law_sizes()}))
    print(f"wrote {LAWS.relative_to(HERE.parents[1])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
