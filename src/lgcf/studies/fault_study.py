"""The fault study: each fault of :mod:`lgcf.safety.faults` injected into one run, and its outcome.

Outcome of a run (:func:`verdict`, :data:`RIDE_THROUGH`): ``rode through`` (no supervisor trip, and max dP
at most the paper's 0.2 m or, if larger, the same run's without the fault plus :data:`RIDE_THROUGH_MARGIN_M`),
``tracking degraded`` (no trip, but beyond that bound) or ``controlled stop`` (trip time, its detection time
after the fault's start, time to standstill); max dP while tracking (up to the trip); whether any axis left
its travel (+/- 40 m, +/- 10 m), which must never happen.
"""

from __future__ import annotations

import numpy as np

import lgcf

from ..events import EventKind, read_events
from ..params import AXES, FacilityParams
from ..safety.faults import Fault
from ..sim.api import simulate
from .runner import Job, Progress, Runner, digest

RIDE_THROUGH_M = 0.2  # the paper's bound on max dP (Sec. 5): a fault ridden through keeps tracking within it
RIDE_THROUGH_MARGIN_M = 0.05  # ... or within this of the unfaulted run's max dP, where that is above the bound
RIDE_THROUGH = (f"rode through: no trip, and max dP while tracking at most {RIDE_THROUGH_M:g} m (the paper's "
                f"bound) or, if larger, the same run's without the fault plus {RIDE_THROUGH_MARGIN_M:g} m; tracking "
                "degraded: no trip, but beyond that bound; controlled stop: the supervisor tripped")

# The studied faults: times chosen inside path 3's turn (the rover at 3 m/s on both axes from 4 s on).
STUDY = (
    Fault("vision_dropout", start_s=6.0, duration_s=0.2),
    Fault("vision_dropout", start_s=6.0, duration_s=2.0),
    Fault("vision_dropout", start_s=6.0, duration_s=8.0),  # the rover lost: the watchdog's detection time
    Fault("vision_outlier", start_s=6.0, magnitude_m=0.5, axis="crane"),
    Fault("vision_freeze", start_s=6.0, duration_s=1.0),
    Fault("encoder_burst", start_s=6.0, duration_s=1.0, factor=50.0),
    Fault("encoder_loss", start_s=6.0, axis="crane", motor=0),
    Fault("motor_failure", start_s=6.0, axis="crane", motor=0),
    Fault("motor_failure", start_s=6.0, axis="trolley", motor=0),
    Fault("bus_sag", start_s=6.0, duration_s=3.0, fraction=0.1),
    Fault("rover_overrun", start_s=6.0, duration_s=2.0, accel_mps2=2.0, axis="crane"),
)
# The faults of the sensors beyond the vision (docs/sensors.md), for runs with those sensors.
SENSOR_STUDY = (
    Fault("angle_dropout", start_s=6.0, duration_s=2.0),
    Fault("angle_dropout", start_s=6.0, duration_s=8.0),  # a stream lost: the watchdog's detection time
    Fault("angle_stuck", start_s=6.0, duration_s=10.0),
    Fault("angle_bias", start_s=6.0, angle_rad=0.01, axis="crane"),
    Fault("angle_bias", start_s=6.0, angle_rad=0.001, axis="trolley"),
    Fault("telemetry_loss", start_s=6.0, duration_s=2.0),
    Fault("telemetry_loss", start_s=6.0, duration_s=8.0),
    Fault("telemetry_latency", start_s=6.0, duration_s=2.0, latency_s=0.2),
    Fault("telemetry_bias", start_s=6.0, accel_mps2=0.5, axis="crane"),
    Fault("telemetry_bias", start_s=6.0, accel_mps2=0.1, axis="trolley"),
)


def outcome(result, params: FacilityParams) -> dict:
    """What one run shows of its fault, from its signals and events (its outcome: :func:`judged`)."""
    events = read_events(result.metrics["events"])
    trip = next((e for e in events if e.kind is EventKind.TRIP), None)
    still = next((e for e in events if e.kind is EventKind.STANDSTILL), None)
    crossed = any(np.max(np.abs(result.signals[f"{a}_position_m"])) > params.axis(a).travel_m for a in AXES)
    tracking = result.signals["t_s"] < (trip.t_s if trip else np.inf)
    row = {"max_error_m": float(np.max(result.signals["error_m"][tracking])),
           "field_crossed": bool(crossed), "constraint_violations": result.metrics["constraint_violations"],
           "vision_frames_rejected": result.metrics["vision_frames_rejected"],
           "sensors_excluded": [f"{e.reason} at {e.t_s:.3f} s" for e in events
                                if e.kind is EventKind.SENSOR_EXCLUDED]}
    if trip:
        row.update(trip_t_s=trip.t_s, trip_reason=trip.reason,
                   stop_duration_s=(still.t_s - trip.t_s) if still else None)
    return row


def fault_record(path, controller: str, params: FacilityParams, seed: int, fault: Fault | None, sensors) -> dict:
    """The record of one run of the study (``fault`` None: the run without a fault): its table row, with a
    trip's detection time after the fault's start (``detected_after_s``)."""
    result = simulate(path, controller, "drive", params, seed, faults=() if fault is None else (fault,),
                      sensors=sensors)
    row = {"fault": "none" if fault is None else fault.label(), **outcome(result, params)}
    if fault is not None and "trip_t_s" in row:
        row["detected_after_s"] = row["trip_t_s"] - fault.start_s
    return {"status": "ok", "row": row}


def verdict(row: dict, baseline_m: float) -> str:
    """The outcome of a run of the study (:data:`RIDE_THROUGH`), ``baseline_m`` the max dP of the same run
    without the fault."""
    if "trip_t_s" in row:
        return "controlled stop"
    bound = max(RIDE_THROUGH_M, baseline_m + RIDE_THROUGH_MARGIN_M)
    return "rode through" if row["max_error_m"] <= bound else "tracking degraded"


def judged(rows: list[dict]) -> list[dict]:
    """The study's rows (the unfaulted one among them, ``fault`` "none") with each outcome judged against the
    unfaulted run (:func:`verdict`)."""
    baseline = next(r["max_error_m"] for r in rows if r["fault"] == "none")
    return [{"fault": r["fault"], "outcome": verdict(r, baseline), **r} for r in rows]


def fault_jobs(controller: str = "lqi", path: int = 3, seed: int = 0, params: FacilityParams | None = None,
               faults=STUDY, sensors=("vision",)) -> list[Job]:
    """The runs of :func:`fault_table` as jobs of :mod:`lgcf.studies.runner` (their records: :func:`fault_record`)."""
    params = params or FacilityParams()
    jobs = []
    for fault in (None, *faults):
        if fault is not None and (fault.spec.target.sensor or "vision") not in sensors:
            continue
        identity = {"study": "fault", "lgcf_version": lgcf.__version__, "path": path, "controller": controller,
                    "seed": seed, "sensors": list(sensors), "fault": "none" if fault is None else fault.label(),
                    "params": digest(params.to_dict())}
        jobs.append(Job(f"fault-{digest(identity)[:16]}", fault_record,
                        (path, controller, params, seed, fault, tuple(sensors)), identity))
    return jobs


def fault_table(controller: str = "lqi", path: int = 3, seed: int = 0, params: FacilityParams | None = None,
                faults=STUDY, sensors=("vision",)) -> list[dict]:
    """Run ``path`` at drive fidelity with ``sensors`` once per fault (and once without) and tabulate the
    outcomes; a fault of a sensor not among ``sensors`` is left out."""
    jobs = fault_jobs(controller, path, seed, params, faults, sensors)
    with Runner(None, "fault study", "study", Progress("fault study", len(jobs), enabled=False), workers=1) as runner:
        records = runner.run(jobs)
    return judged([records[job.key]["row"] for job in jobs])


def markdown_table(rows: list[dict], excluded: bool = False) -> str:
    """The fault table as Markdown, its outcomes' criterion below it; with ``excluded`` a column of the sensors
    the estimator excluded."""
    lines = ["| fault | outcome | max dP (m) | trip at (s) | detected after (s) | stop took (s) | frames rejected "
             "| field crossed |" + (" sensors excluded |" if excluded else ""),
             "| --- | --- | --- | --- | --- | --- | --- | --- |" + (" --- |" if excluded else "")]
    for r in rows:
        trip = f"{r['trip_t_s']:.3f}" if "trip_t_s" in r else "-"
        detected = f"{r['detected_after_s']:.3f}" if "detected_after_s" in r else "-"
        stop = f"{r['stop_duration_s']:.3f}" if r.get("stop_duration_s") is not None else "-"
        lines.append(f"| {r['fault']} | {r['outcome']} | {r['max_error_m']:.3f} | {trip} | {detected} | {stop} | "
                     f"{r['vision_frames_rejected']} | {'YES' if r['field_crossed'] else 'no'} |"
                     + (f" {'; '.join(r['sensors_excluded']) or '-'} |" if excluded else ""))
    return "\n".join(lines) + f"\n\nOutcomes: {RIDE_THROUGH}.\n"
