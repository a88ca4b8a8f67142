"""Measurements of docs/skew.md: the planar bridge's skew under the three synchronisation schemes, the
position controllers' dP against the rigid single-body axis, and the disturbance observer against the PI
speed loop alone.

    .venv/bin/python benchmarks/skew_study.py skew [--seeds 10] [--workers 2]
    .venv/bin/python benchmarks/skew_study.py dp [--seeds 10] [--controllers pi,lqi,empc,empc-preview]
    .venv/bin/python benchmarks/skew_study.py observer [--seeds 10]
    .venv/bin/python benchmarks/skew_study.py faults [--seeds 5]

All runs at drive fidelity (average PWM). The skew runs raise the supervisor's skew stop to 1 m so that the
uncontrolled schemes' skew is measured to the end of the path (their warning, and the stop they would
trip at the default 0.05 m, are counted from the same runs). ``span`` is a path written here: the rover
crosses the field diagonally while the trolley sweeps the whole span twice (y from -9.5 m to +9.5 m and
back), the crane 60 m along X.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from lgcf.events import EventKind, read_events
from lgcf.params.schema import SYNC_SCHEMES, FacilityParams, with_plant_values, with_values
from lgcf.safety.faults import parse_fault
from lgcf.sim.api import simulate

PATHS = ("1", "2", "3", "4", "figure8", "slalom", "estop", "accel-step", "span")
SPAN_CSV = Path(tempfile.gettempdir()) / "lgcf_span_crossing.csv"
# docs/skew.md's tables were measured with an 8000 N cable pull, set here so that they reproduce; the facility's
# default derives it from the rover (5/6 m g = 5722 N of the 700 kg rover)
MEASURED_WITH = {"bridge.cable_force_n": 8000.0}


def write_span_path(file: Path = SPAN_CSV) -> Path:
    """The rover crossing the field while the trolley sweeps the span (t, x, y in s, m): at most 3.9 m/s."""
    t = np.arange(0.0, 48.0 + 1e-9, 0.01)
    x = -38.0 + 60.0 * (t / 48.0 - np.sin(2 * math.pi * t / 48.0) / (2 * math.pi))
    y = -9.5 * np.cos(2 * math.pi * t / 24.0)
    tmp = file.with_name(f"{file.name}.{os.getpid()}.tmp")  # each worker writes its own, then renames:
    np.savetxt(tmp, np.column_stack([t, x, y]), delimiter=",", header="t,x,y", comments="", fmt="%.6f")
    os.replace(tmp, file)  # a reader never sees a half-written file
    return file


def path_arg(name: str) -> str:
    return str(write_span_path()) if name == "span" else name


def run_one(job):
    """One drive-fidelity run; returns its figures (RMS speed error: command minus axis speed, both axes).
    ``extra`` may hold ``faults`` (a tuple of fault texts) and parameter values."""
    path, controller, sync, seed, extra = job
    extra = dict(extra)
    faults = tuple(parse_fault(text) for text in extra.pop("faults", ()))
    values = {"supervisor.skew_stop_m": 1.0, **MEASURED_WITH, **extra}
    if sync != "rigid":
        values.update({"bridge.model": "planar", "bridge.sync": sync})
    plant = {k.removeprefix("plant."): v for k, v in values.items() if k.startswith("plant.")}
    params = with_values(FacilityParams(), {k: v for k, v in values.items() if not k.startswith("plant.")})
    params = with_plant_values(params, plant) if plant else params
    r = simulate(path_arg(path), controller, "drive", params, seed, faults)
    m = r.metrics
    trips = [e for e in read_events(m["events"]) if e.kind is EventKind.TRIP]
    out = {"path": path, "controller": controller, "sync": sync, "seed": seed, "dP_m": m["max_error_m"],
           "rms_dP_m": m["rms_error_m"], "trips": len(trips),
           "trip": f"{trips[0].t_s:.2f} s: {trips[0].reason}" if trips else "",
           "rms_speed_error_mps": float(np.sqrt(np.mean([(r.signals[f"{a}_speed_cmd_mps"]
                                                          - r.signals[f"{a}_speed_mps"]) ** 2
                                                         for a in ("crane", "trolley")])))}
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


DP_CASES = {"rigid": ("rigid", {}), "planar": ("cross-coupled", {}),
            "planar, no cable": ("cross-coupled", {"bridge.cable_force_n": 0.0})}


def dp_table(seeds: int, workers: int, controllers, paths=("1", "2", "3", "4")) -> None:
    """Mean over seeds of each run's max dP: the rigid axis, the planar bridge (cross-coupled), and the planar
    bridge without the cable's pull on the wheels (which the rigid model leaves out)."""
    jobs = [(p, c, sync, seed, extra) for c in controllers for p in paths for sync, extra in DP_CASES.values()
            for seed in range(seeds)]
    rows = run_all(jobs, workers)
    print(f"| controller | path | {' | '.join(DP_CASES)} (mean max dP, m; change against rigid) |")
    print("| --- | --- |" + " --- |" * len(DP_CASES))
    for c in controllers:
        for p in paths:
            means = [np.mean([r["dP_m"] for r, j in zip(rows, jobs, strict=True)
                              if j[0] == p and j[1] == c and j[2] == sync and j[4] == extra])
                     for sync, extra in DP_CASES.values()]
            cells = [f"{means[0]:.4f}"] + [f"{m:.4f} ({100 * (m / means[0] - 1):+.1f} %)" for m in means[1:]]
            print(f"| {c} | {p} | {' | '.join(cells)} |")


LOAD_STEP_NM = 30.0  # per motor shaft: 24 % of the crane motor's rated 123 N m
LOAD_SPEED_MPS = 2.0


def load_step_speed_error(observer: int, model: str = "rigid", seed: int = 3) -> tuple[float, float]:
    """Crane axis held at LOAD_SPEED_MPS (drive only, noise on); at t = 0.5 s every motor shaft gets a load
    torque step of LOAD_STEP_NM. Returns (peak, integral) of |v_ref - v| over the 1 s after it (m/s, m)."""
    from lgcf import layout as ly
    from lgcf.sim import drive_arrays as da
    from lgcf.sim import drive_kernel as dk

    p = with_values(FacilityParams(), {**MEASURED_WITH, "drive.disturbance_observer": observer, "bridge.model": model})
    d = da.build_drive(p, axes=("crane",), speed0_mps=LOAD_SPEED_MPS)
    rng = np.random.default_rng(seed)

    def ticks(n):
        logs = tuple(np.zeros((n, a.shape[0], a.shape[1]))
                     for a in (d.motor_state, d.motor_diag, d.axis_state, d.axis_diag))
        dk.drive_chunk(*d.kernel_args(), np.full((n, d.axis_state.shape[0]), LOAD_SPEED_MPS), rng, logs, 1)
        return logs[2][:, :, ly.AS_SPEED].mean(axis=1)

    ticks(5000)
    d.axis_input[:, ly.AI_LOAD_TORQUE] += LOAD_STEP_NM * d.axis_params[:, ly.AP_COUNT]
    err = np.abs(LOAD_SPEED_MPS - ticks(10000))
    return float(err.max()), float(err.sum() * p.sensors.drive_period_s)


MISMATCH = {"plant.crane.mass_kg": 14400.0, "plant.trolley.mass_kg": 2400.0, "plant.crane.rolling_friction": 0.08,
            "plant.trolley.rolling_friction": 0.08}
PATCH = {"bridge.patch_rail": "left", "bridge.patch_from_m": -30.0, "bridge.patch_to_m": 0.0,
         "bridge.patch_friction_scale": 3.0, "bridge.patch_adhesion_scale": 1.0}


def observer_table(seeds: int, workers: int) -> None:
    for model in ("rigid", "planar"):
        (p0, i0), (p1, i1) = (load_step_speed_error(o, model) for o in (0, 1))
        print(f"load step {LOAD_STEP_NM:g} N m per shaft at {LOAD_SPEED_MPS:g} m/s, crane ({model}): peak speed "
              f"error PI {1e3 * p0:.3f} mm/s, PI + observer {1e3 * p1:.3f} mm/s ({p0 / p1:.2f}x); integral "
              f"{1e3 * i0:.3f} mm, {1e3 * i1:.3f} mm ({i0 / i1:.2f}x)")
    cases = {"nominal": ("rigid", {}), "mismatch": ("rigid", MISMATCH), "planar": ("cross-coupled", {}),
             "planar + patch": ("cross-coupled", PATCH)}
    jobs = [(p, "pi", sync, seed, {**extra, "drive.disturbance_observer": o}) for sync, extra in cases.values()
            for o in (0, 1) for p in ("1", "2", "3", "4") for seed in range(seeds)]
    rows = run_all(jobs, workers)
    print("| case | path | mean max dP (m): PI / PI + observer | mean RMS speed error (mm/s): PI / PI + observer |")
    print("| --- | --- | --- | --- |")
    for name, (sync, extra) in cases.items():
        for p in ("1", "2", "3", "4"):
            sel = [[r for r, j in zip(rows, jobs, strict=True) if j[0] == p and j[2] == sync
                    and j[4] == {**extra, "drive.disturbance_observer": o}] for o in (0, 1)]
            dp = [np.mean([r["dP_m"] for r in x]) for x in sel]
            ve = [1e3 * np.mean([r["rms_speed_error_mps"] for r in x]) for x in sel]
            print(f"| {name} | {p} | {dp[0]:.4f} / {dp[1]:.4f} | {ve[0]:.2f} / {ve[1]:.2f} |")


BRIDGE_FAULTS = ("motor_failure:start_s=6,axis=crane,motor=0",
                 "adhesion_drop:start_s=6,duration_s=3,rail=left,fraction=0.9",
                 "wheel_diameter:start_s=6,axis=crane,motor=0,offset_m=0.003",
                 "scale_loss:start_s=6,rail=left")


def fault_table(seeds: int, workers: int, path: str = "span") -> None:
    """Each bridge fault at 6 s on ``path`` under each scheme, the supervisor's default skew limits."""
    stop = FacilityParams().supervisor.skew_stop_m
    jobs = [(path, "pi", sync, seed, {"faults": (f,), "supervisor.skew_stop_m": stop}) for f in BRIDGE_FAULTS
            for sync in SYNC_SCHEMES for seed in range(seeds)]
    rows = run_all(jobs, workers)
    print("| fault | scheme | max skew (mm) | flange contacts | stops | mean max dP (m) | first stop |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for f in BRIDGE_FAULTS:
        for sync in SYNC_SCHEMES:
            sel = [r for r, j in zip(rows, jobs, strict=True) if j[4]["faults"] == (f,) and j[2] == sync]
            trips = [r["trip"] for r in sel if r["trip"]]
            print(f"| {f} | {sync} | {1e3 * max(r['skew_m'] for r in sel):.2f} | "
                  f"{sum(r['contacts'] for r in sel)} | {len(trips)}/{len(sel)} | "
                  f"{np.mean([r['dP_m'] for r in sel]):.3f} | {trips[0] if trips else '-'} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("table", choices=("skew", "dp", "observer", "faults"))
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--controllers", default="pi,lqi,empc,empc-preview")
    args = ap.parse_args(argv)
    if args.table == "skew":
        skew_table(args.seeds, args.workers)
    elif args.table == "observer":
        observer_table(args.seeds, args.workers)
    elif args.table == "faults":
        fault_table(args.seeds, args.workers)
    else:
        dp_table(args.seeds, args.workers, args.controllers.split(","))
    return 0


if __name__ == "__main__":
    sys.exit(main())
