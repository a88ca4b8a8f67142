"""One-command reproduction of the paper's Section 5: paths 1-4 x {PI, LQI, explicit MPC}, with lgcf's
preview MPC on the rover estimator (beyond the paper) beside them.

:func:`reproduce` runs every (path, controller) pair through :mod:`lgcf.studies.runner` (local processes or
a Dask cluster, each run's record in ``runs/``, so an interrupted reproduction resumes), writes the paper's
figures (Fig. 4-7 paths, Fig. 9-12 comparisons), the results table ``results.json`` and a report
(``report.md``, ``report.html``) that sets each number beside the paper's claim. With the same runner it
measures the paper's claims again under the conditions of :mod:`lgcf.studies.assumptions` (one assumption of
the default reading changed at a time) and, at drive fidelity, runs the fault study.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.optimize

import lgcf

from ..analysis.figures import plot_runs
from ..errors import LgcfError
from ..events import EventKind, read_events
from ..fileio import check_writable_target, json_ready, output_set
from ..limits import worker_count
from ..mpqp.plot import plot_slice
from ..params import FacilityParams, with_values
from ..paths import builtin_path, plot_path
from ..position.formulation import axis_formulation
from ..position.registry import controllers_with, make_controller
from ..sim.api import DEFAULT_SENSORS, check_run_args, simulate
from .assumptions import CONDITIONS, assumption_table, condition_job, summary
from .fault_study import fault_jobs, judged
from .report import PAPER_CONTROLLERS, claims, results_table, write_report
from .runner import Job, Progress, Runner, check_execution, digest, run_file

PATHS = (1, 2, 3, 4)
DEFAULT_CONTROLLERS = controllers_with(study="reproduce")
# the paper's explicit MPC: Fig. 8, the explicit law's summary, the held-reference lag
PAPER_LAW = controllers_with(study="paper-law")[0]
# beyond the paper: the preview MPC on the fusion estimator with these sensors (docs/sensors.md), one run per path
SENSOR_CONFIGS = (("vision", "cable-angle"), ("vision", "cable-angle", "telemetry"), ("vision", "telemetry"))
SENSOR_CONTROLLER = controllers_with(study="beyond-the-paper")[0]
RESULTS_FORMAT_VERSION = 3  # 2: the assumptions table; 3: its conditions vision-estimate, told-future, summary
# the signals a run keeps in its run file: a run of the main table those of the figures, the report's dP(t) and
# its notes; a run of a sensor configuration those of its estimation floor (rover_offset_m)
KEPT_SIGNALS = ("t_s", "rover_x_m", "rover_y_m", "vision_x_m", "vision_y_m", "reference_x_m", "reference_y_m",
                "error_m", *(f"{a}_{s}" for a in ("crane", "trolley") for s in ("position_m", "error_m", "speed_mps")))
SENSOR_SIGNALS = ("rover_x_m", "rover_y_m", "reference_x_m", "reference_y_m")


@dataclass(frozen=True)
class Reproduction:
    """What :func:`reproduce` produced: the table rows, the paper-claim checks, the files written, the
    assumptions table (:func:`lgcf.studies.assumptions.assumption_table`), the runs executed by this call,
    those reused from the run files of an earlier one (``resume``) and those of its run files that failed their
    check and were run again."""

    rows: list
    claims: list
    files: dict = field(default_factory=dict)
    assumptions: dict = field(default_factory=dict)
    executed: int = 0
    reused: int = 0
    rerun: int = 0


@dataclass(frozen=True)
class Run:
    """A run as its record holds it: the metrics and the signals it kept (arrays)."""

    metrics: dict
    signals: dict

    @classmethod
    def of(cls, record: dict) -> Run:
        return cls(record["metrics"], {k: np.asarray(v, dtype=float) for k, v in record["signals"].items()})


SKEW_SCHEMES = ("independent", "cross-coupled")  # the paper's assumption and lgcf's default


def run_record(path, controller: str, fidelity: str, params: FacilityParams, seed: int, source: str, sensors,
               signals: tuple = ()) -> dict:
    """The record of one run of the reproduction: its metrics and its ``signals`` (names)."""
    result = simulate(path, controller, fidelity, params, seed, sensors=sensors, reference_source=source)
    return {"status": "ok", "metrics": json_ready(result.metrics),
            "signals": {k: json_ready(result.signals[k]) for k in signals}}


def run_job(run: tuple, signals: tuple) -> Job:
    """The job of ``run`` (path, controller, fidelity, params, seed, reference source, sensors) keeping
    ``signals``; its run file is named by a digest of what it runs (lgcf version and parameters included)."""
    path, controller, fidelity, params, seed, source, sensors = run
    identity = {"study": "reproduce", "lgcf_version": lgcf.__version__, "path": path, "controller": controller,
                "fidelity": fidelity, "seed": seed, "reference_source": source, "sensors": list(sensors),
                "kept_signals": list(signals), "params": digest(params.to_dict())}
    return Job(f"path{path}-{controller}-{digest(identity)[:16]}", run_record, (*run, signals), identity)


def study_jobs(fidelity: str, seed: int, params: FacilityParams, controllers) -> tuple[dict, dict, dict, dict]:
    """The runs of a reproduction: ({(path, controller): job} of the main table, {condition: {(path,
    paper controller): job}} of the assumptions table (empty without a paper controller), {(path, sensors):
    job} of the sensor configurations (empty without the preview MPC), {(path, controller, scheme): job} of the
    planar bridge's skew (at drive fidelity with the paper's rigid crane))."""
    main = {(p, c): (p, c, fidelity, params, seed, "vision", DEFAULT_SENSORS) for p in PATHS for c in controllers}
    paper = [c for c in PAPER_CONTROLLERS if c in controllers]
    conditions = {key: {(p, c): (*condition_job(key, p, c, fidelity, params, seed), DEFAULT_SENSORS)
                        for p in PATHS for c in paper} for key, _ in CONDITIONS} if paper else {}
    sensors = {(p, ",".join(s)): (p, SENSOR_CONTROLLER, fidelity, params, seed, "vision", s)
               for s in SENSOR_CONFIGS for p in PATHS} if SENSOR_CONTROLLER in controllers else {}
    skew = {(p, c, s): (p, c, fidelity, bridge_params(params, s), seed, "vision", DEFAULT_SENSORS)
            for s in SKEW_SCHEMES for p in PATHS for c in controllers} \
        if fidelity == "drive" and not params.bridge.planar else {}
    return main, conditions, sensors, skew


def bridge_params(params: FacilityParams, sync: str) -> FacilityParams:
    """``params`` with the planar bridge under ``sync``, its skew stop at 1 m (each run ends, the skew measured)."""
    return with_values(params, {"bridge.model": "planar", "bridge.sync": sync, "supervisor.skew_stop_m": 1.0})


def skew_row(path, controller, sync: str, result) -> dict:
    b = result.metrics["bridge"]
    return {"path": path, "controller": controller, "sync": sync, "max_skew_m": b["max_skew_m"],
            "flange_contacts": b["flange_contacts"], "max_error_m": result.metrics["max_error_m"]}


def reproduce(
    out_dir: str | os.PathLike = "reproduction",
    fidelity: str = "kinematic",
    seed: int = 0,
    params: FacilityParams | None = None,
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS,
    workers: int | None = None,
    progress: bool = True,
    scheduler: str | None = None,
    resume: bool = False,
) -> Reproduction:
    """Run paths 1-4 with each controller, write figures, ``results.json`` and the report into ``out_dir``.

    ``workers``: local processes (default one per core, at most one per run); ``scheduler``: the address of
    an existing Dask scheduler instead; ``resume``: reuse the run files ``out_dir/runs`` holds of the same runs
    (an interrupted reproduction keeps those of its finished runs) and run only the others.

    The rows keep the paper's rigid crane (``bridge.model`` of ``params``, default rigid); at drive fidelity
    the same runs are repeated with the planar bridge under each of SKEW_SCHEMES and their skew is reported
    alongside (results.json ``bridge_skew``, a table of the report)."""
    params = params or FacilityParams()
    seed = check_run_args(fidelity, seed)
    workers = check_execution(workers, scheduler)
    for c in controllers:
        make_controller(c, params, "crane")  # refuses an unknown name before anything is written
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise LgcfError(f"out_dir {out}: exists and is not a folder")
    for name in output_names(controllers):
        check_writable_target(out / name, "out_dir")
    main, conditions, sensor_jobs, skew_jobs = study_jobs(fidelity, seed, params, controllers)
    kept: dict = {}
    for table, signals in ((main, KEPT_SIGNALS), (sensor_jobs, SENSOR_SIGNALS)):
        for run in table.values():
            kept[run] = tuple(dict.fromkeys([*kept.get(run, ()), *signals]))
    runs = dict.fromkeys([*main.values(), *(j for c in conditions.values() for j in c.values()),
                          *sensor_jobs.values(), *skew_jobs.values()])
    jobs = [run_job(run, kept.get(run, ())) for run in runs]
    faults = fault_jobs(controllers[-1], 3, seed, params) if fidelity == "drive" else []  # drive faults only
    every = [*jobs, *faults]
    runner = Runner(out, "reproduction", "reproduction", Progress(f"reproduce ({fidelity})", len(every), progress),
                    None if scheduler else worker_count(workers, len(every)), scheduler, resume)
    runner.reuse(every)  # the run files kept are checked before anything is written
    with runner:
        records = runner.run(every)
    results = {run: Run.of(records[job.key]) for run, job in zip(runs, jobs, strict=True)}
    runs_of = {key: results[run] for key, run in main.items()}
    sensor_runs = {key: results[run] for key, run in sensor_jobs.items()}
    skew = [skew_row(p, c, sync, results[run]) for (p, c, sync), run in skew_jobs.items()]
    assumptions = {}
    if conditions:
        rows_of = {key: {(r["path"], r["controller"]): r for r in results_table(
            {pc: results[run] for pc, run in runs_in.items()})} for key, runs_in in conditions.items()}
        assumptions = assumption_table(rows_of, PATHS, controllers)
    fault_rows = judged([records[job.key]["row"] for job in faults]) if faults else []
    keep = tuple(run_file(out, job.key).relative_to(out).as_posix() for job in every)
    with output_set(out, "lgcf reproduce", keep) as staged:
        files, rows, checks = _write(staged.staging, runs_of, sensor_runs, fidelity, seed, params, controllers,
                                     assumptions, skew, fault_rows)
    return Reproduction(rows, checks, {k: str(staged.final(v)) for k, v in files.items()}, assumptions,
                        runner.executed, runner.reused, runner.rerun)


def output_names(controllers: tuple[str, ...]) -> tuple[str, ...]:
    """The files :func:`reproduce` writes for ``controllers``."""
    figures = [f"fig{4 + i}_path{p}.png" for i, p in enumerate(PATHS)]
    figures += [f"fig{9 + i}_path{p}_comparison.png" for i, p in enumerate(PATHS)]
    if PAPER_LAW in controllers:
        figures += ["fig8_trolley_regions.png", "fig8_trolley_regions_zoom.png"]
    return (*figures, "results.json", "report.md", "report.html")


def _write(out: Path, runs: dict, sensor_runs: dict, fidelity: str, seed: int, params: FacilityParams, controllers,
           assumptions: dict, skew=(), faults=()) -> tuple:
    """Figures, results.json and the report in ``out``: ({key: path}, table rows, claim checks)."""
    files = {}
    for i, p in enumerate(PATHS):
        desired = builtin_path(p, seed=seed, params=params)
        files[f"fig{4 + i}"] = str(plot_path(desired, out / f"fig{4 + i}_path{p}.png", params))
        fig = out / f"fig{9 + i}_path{p}_comparison.png"
        plot_runs({c: runs[(p, c)].signals for c in controllers}, fig, title=f"path {p}: " + ", ".join(controllers))
        files[f"fig{9 + i}"] = str(fig)
    laws = {}
    if PAPER_LAW in controllers:
        laws = explicit_law_summary(params)
        files["fig8"] = str(plot_regions(params, out / "fig8_trolley_regions.png"))
        files["fig8_zoom"] = str(plot_regions(params, out / "fig8_trolley_regions_zoom.png", window_m=0.05))
    rows = results_table({k: v for k, v in runs.items() if k[1] in controllers})
    checks = claims(rows, controllers)
    notes = explanations(runs, params, controllers)
    meta = {"format_version": RESULTS_FORMAT_VERSION, "lgcf_version": lgcf.__version__, "fidelity": fidelity,
            "seed": seed, "controllers": list(controllers), "explicit_laws": laws,
            "fault_study": {"controller": controllers[-1], "path": 3, "rows": list(faults)}, "assumptions": assumptions,
            "summary": summary(assumptions, fidelity),
            "params": params.to_dict(), "beyond_the_paper": sensor_rows(sensor_runs), "bridge_skew": list(skew)}
    series = {p: {c: _thinned(runs[(p, c)].signals) for c in controllers} for p in PATHS}
    files.update(write_report(out, rows, checks, meta, files, notes, series))
    return files, rows, checks


def _thinned(signals: dict, points: int = 2000) -> tuple:
    """(t_s, dP_m) of a run at about ``points`` samples, each the largest |dP| of its stretch (peaks kept)."""
    t, e = signals["t_s"], signals["error_m"]
    step = max(1, len(t) // points)
    n = len(t) // step * step
    idx = np.arange(0, n, step) + np.argmax(np.abs(e[:n]).reshape(-1, step), axis=1)
    return [round(float(x), 4) for x in t[idx]], [round(float(x), 5) for x in e[idx]]


def sensor_rows(runs: dict) -> list[dict]:
    """Per sensor configuration and path: max and RMS dP, the estimator's own max error and the sensors
    excluded, of the preview MPC on the fusion estimator (``runs`` by (path, "sensor,sensor"))."""
    rows = []
    for config in SENSOR_CONFIGS:
        for p in PATHS:
            r = runs.get((p, ",".join(config)))
            if r is not None:
                rows.append({"sensors": ",".join(config), "path": p, "max_error_m": r.metrics["max_error_m"],
                             "rms_error_m": r.metrics["rms_error_m"], "estimation_floor_m": rover_offset_m(r.signals),
                             "sensors_excluded": sum(e.kind is EventKind.SENSOR_EXCLUDED
                                                     for e in read_events(r.metrics["events"]))})
    return rows


PAPER_REGIONS = {"crane": 993, "trolley": 685}


def explicit_law_summary(params: FacilityParams) -> dict:
    """Region count, tree depth and build time of each axis's explicit law, beside the paper's counts."""
    out = {}
    for axis in ("crane", "trolley"):
        law = make_controller(PAPER_LAW, params, axis).law
        out[axis] = {"n_regions": law.n_regions, "paper_n_regions": PAPER_REGIONS[axis],
                     "tree_depth": law.tree_depth, "build_s": law.meta.get("build_s")}
    return out


def plot_regions(params: FacilityParams, out_png: Path, window_m: float | None = None) -> Path:
    """Fig. 8: the trolley's critical regions on the slice X_ref = 0 of theta = [X_u, v(k-1), X_ref], over
    the whole box or |X_u| <= ``window_m`` (where the unsaturated regions are)."""
    law = make_controller(PAPER_LAW, params, "trolley").law
    p = axis_formulation(params, "trolley").problem
    lo, hi = p.theta_min[:2].copy(), p.theta_max[:2].copy()
    if window_m is not None:
        lo[0], hi[0] = -window_m, window_m
    plot_slice(law, out_png, {2: 0.0}, lo, hi, labels=("X_u (m)", "v(k-1) (m/s)"),
               title="Fig. 8: trolley critical regions at X_ref = 0 m"
               + ("" if window_m is None else f", zoom |X_u| <= {window_m:g} m"))
    return out_png


def rover_offset_m(signals: dict, seen: str = "reference") -> float:
    """max_t |rover(t) - what the position loop sees of it at t| (m, combined over X, Y); ``seen`` is "vision"
    (the delayed, held frame: the error of a controller that followed it perfectly, a floor for every
    controller the paper compares) or "reference" (of a preview run: the rover estimator's own error, the
    estimation floor)."""
    return float(np.max(np.hypot(signals["rover_x_m"] - signals[f"{seen}_x_m"],
                                 signals["rover_y_m"] - signals[f"{seen}_y_m"])))


def held_reference_lag_s(controller, speed_mps: float = 1.0) -> float:
    """Steady-state lag per unit speed (s) of a controller without integral action at constant axis speed:
    the error e at which its first move at theta = [0, speed, e] is zero (root found by Brent's method).
    The paper's MPC holds the reference constant over the horizon, so it plans to stop at it and settles
    behind a moving rover by this lag times the speed."""
    e = scipy.optimize.brentq(lambda e: controller.first_move(0.0, speed_mps, e), 0.0, 1.0, xtol=1e-9)
    return float(e / speed_mps)


def explanations(runs: dict, params: FacilityParams, controllers) -> list[str]:
    """Measured reasons behind the claims that fail: the reference-lag floor, the MPC's held-reference lag and
    the preview's estimation floor."""
    notes = []
    for p in PATHS:
        floor = rover_offset_m(runs[(p, controllers[0])].signals, "vision")
        notes.append(f"path {p}: the delayed, held vision reference itself lags the rover by up to {floor:.3f} m "
                     "(a perfect follower of the reference would have this max dP).")
    if PAPER_LAW in controllers:
        for axis in ("crane", "trolley"):
            lag = held_reference_lag_s(make_controller(PAPER_LAW, params, axis),
                                       0.5 * params.axis(axis).speed_limit_mps)
            notes.append(f"explicit MPC ({axis}): with the reference held over the horizon (Sec. 3) the MPC settles "
                         f"{lag * 1000:.1f} ms behind a rover at constant speed ({lag * 4:.3f} m at 4 m/s), on top of "
                         "the vision lag; LQI's error integral removes this lag, hence LQI < EMPC here.")
    for c in (c for c in controllers_with(study="beyond-the-paper") if c in controllers):
        for p in PATHS:
            run = runs[(p, c)]
            floor, peak = rover_offset_m(run.signals), run.metrics["max_error_m"]
            notes.append(f"{c}, path {p}: the rover estimator's own error reaches {floor:.3f} m, the axis "
                         f"{peak:.3f} m ({peak / floor:.1f}x): a step of the rover's acceleration shows in the 20 Hz "
                         "vision 0.3-0.4 s late, and the axis must then also undo the speed it followed, at its "
                         "acceleration margin over the rover (docs/preview.md, 'Why the targets are out of reach').")
    return notes
