"""Running a sweep's jobs: local processes or an existing Dask cluster, with resume.

Runs go to a local process pool (one worker per core by default) or to an existing Dask cluster
(``scheduler="tcp://host:8786"``). ``OUT/sweep.json`` is written first; each finished run is written
atomically to ``OUT/runs/NNNNN.json`` by the calling process; ``resume=True`` runs only the missing ones, so
an interrupted sweep is resumable. The summary (:mod:`.summary`) is computed from the run records alone, so it
is the same serial, parallel, through Dask or resumed; it is written as one output set
(:func:`lgcf.fileio.output_set`) whose manifest also lists ``sweep.json`` and every run file.
"""

from __future__ import annotations

import json
import os
import re
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

import lgcf

from ...errors import LgcfError, Terminated
from ...fileio import MANIFEST, atomic_write_text, check_writable_target, json_ready, output_set
from ...params import FacilityParams, ParameterError
from ...paths import PathWarning
from ...sim.api import DEFAULT_SENSORS, simulate
from ..workers import check_workers, one_thread_in_this_worker, one_thread_per_run, quiet_worker, stop_workers
from .scenario import SweepScenario, load_scenario
from .summary import OUTPUT_FILES, record_text, summarize, write_outputs

RUN_FORMAT_VERSION = 1
SWEEP_FORMAT_VERSION = 1
RUN_FILE = re.compile(r"^(\d{5,})\.json$")


@dataclass(frozen=True)
class RunJob:
    """Everything one worker needs for run ``index``."""

    index: int
    seed: int
    values: dict
    params: FacilityParams
    path: str
    controller: str
    fidelity: str
    faults: tuple = ()
    sensors: tuple = DEFAULT_SENSORS


@dataclass(frozen=True)
class SweepSummary:
    """What :func:`run_sweep` produced. ``summary`` is the content of ``summary.json`` (independent of how
    and where the runs were executed); ``records`` the run records by index; ``files`` absolute paths;
    ``executed`` the runs simulated by this call (the others were resumed); ``wall_s`` its wall time."""

    summary: dict
    records: tuple
    files: dict
    executed: int
    wall_s: float


def run_one(job: RunJob) -> dict:
    """Simulate one run; ``{"status": "ok", "metrics": ...}`` or ``{"status": "error", "error": "..."}``."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PathWarning)  # shown once when the scenario was loaded
            result = simulate(job.path, job.controller, job.fidelity, job.params, job.seed, job.faults, job.sensors)
        return {"status": "ok", "metrics": json_ready(result.metrics)}
    except Exception as exc:  # noqa: BLE001 - a robustness study records every failing run and goes on
        text = f"{type(exc).__name__}: {exc}".strip().splitlines()[0]
        return {"status": "error", "error": text}


def run_file(out: Path, index: int) -> Path:
    return out / "runs" / f"{index:05d}.json"


def save_run(out: Path, job: RunJob, outcome: dict) -> dict:
    """Write run ``job``'s record (its outcome, index, seed and values, versioned) to :func:`run_file`
    atomically; returns the record."""
    record = json_ready({"format_version": RUN_FORMAT_VERSION, "index": job.index, "seed": job.seed,
                         "values": job.values, **outcome})
    atomic_write_text(run_file(out, job.index), record_text(record))
    return record


def _read_versioned(file: Path, what: str, label: str, version: int, hint: str = "") -> dict:
    """A JSON object written by lgcf with ``format_version`` == ``version``; else one LgcfError line."""
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise LgcfError(f"{file}: not an lgcf {what} ({exc}){hint}") from None
    if not isinstance(data, dict) or data.get("format_version") != version:
        found = data.get("format_version") if isinstance(data, dict) else None
        raise LgcfError(f"{file}: {label} format_version = {found!r}, this lgcf reads {version}")
    return data


def load_run(out: Path, job: RunJob, study: str = "sweep", source: str = "scenario") -> dict:
    """The run file of ``job`` written earlier; it must be whole and hold the draw ``job`` has."""
    file = run_file(out, job.index)
    record = _read_versioned(file, f"{study} run file", "run", RUN_FORMAT_VERSION, "; delete it to run it again")
    if record.get("status") not in ("ok", "error"):
        raise LgcfError(f"{file}: status = {record.get('status')!r}: must be ok or error")
    expected = json_ready({"index": job.index, "seed": job.seed, "values": job.values})
    for key in ("index", "seed", "values"):
        if record.get(key) != expected[key]:
            raise LgcfError(f"{file}: {key} = {record.get(key)!r} is not this {source}'s draw "
                            f"({expected[key]!r}); the folder holds a different {study}")
    return record


def check_output_folder(out: Path, names) -> None:
    """Refuse, before any work, an output folder that is a file or holds an entry of ``names`` (or the
    manifest) that is not a regular file."""
    if out.exists() and not out.is_dir():
        raise LgcfError(f"{out}: output folder is a file")
    for name in (*names, MANIFEST):
        check_writable_target(out / name)


def check_study_folder(out: Path, meta_name: str, study: str, source: str, fingerprint: dict, resume: bool,
                       version: int) -> None:
    """Refuse to overwrite an earlier ``study`` in ``out`` without ``resume``, or to resume one of a different
    ``source``: its ``meta_name`` file (:func:`write_study_meta`) holds the fingerprint."""
    meta_file = out / meta_name
    has_runs = (out / "runs").is_dir() and any(RUN_FILE.match(p.name) for p in (out / "runs").iterdir())
    if not resume:
        if meta_file.exists() or has_runs:
            raise LgcfError(f"{out}: already holds a {study}; pass --resume (resume=True) to complete it, "
                            "or choose another output folder")
        return
    if not meta_file.exists():
        return
    meta = _read_versioned(meta_file, f"{study} file", study, version)
    old = meta.get(source, {})
    for key, value in fingerprint.items():
        if old.get(key) != value:
            raise LgcfError(f"{meta_file}: a {study} of a different {source} ({key} differs); "
                            "choose another output folder")


def write_study_meta(out: Path, meta_name: str, source: str, fingerprint: dict, version: int) -> None:
    """The study's record of what it runs, read back by :func:`check_study_folder`."""
    atomic_write_text(out / meta_name, record_text({"format_version": version, "lgcf_version": lgcf.__version__,
                                                    source: fingerprint}))


def _jobs(scenario: SweepScenario) -> list[RunJob]:
    """Every run's job, built (and so validated) before anything is written."""
    jobs = []
    for i in range(scenario.runs):
        seed, values = scenario.draw(i)
        try:
            params = scenario.run_params(values)
        except ParameterError as exc:
            raise LgcfError(f"run {i} (seed {seed}): drawn parameters are invalid: {exc}") from None
        jobs.append(RunJob(i, seed, values, params, scenario.path, scenario.controller, scenario.fidelity,
                           scenario.faults))
    return jobs


def _serial(jobs: list[RunJob], done) -> None:
    for job in jobs:
        done(job, run_one(job))


def _in_pool(pool: ProcessPoolExecutor):
    """A runner of jobs in ``pool``: ``execute(jobs, done)`` calls ``done(job, outcome)`` as each run finishes."""

    def execute(jobs: list[RunJob], done) -> None:
        try:
            futures = {pool.submit(run_one, job): job for job in jobs}
            for future in as_completed(futures):
                done(futures[future], future.result())
        except BrokenProcessPool:
            raise LgcfError("a worker process died; the finished runs are saved, rerun with --resume") from None

    return execute


@contextmanager
def executor(workers: int | None, scheduler: str | None):
    """The runner of jobs, ``execute(jobs, done)``, for the context: in this process (one worker), in one
    local process pool kept for every call, or on the Dask cluster at ``scheduler`` (connected on entry, so
    an unreachable scheduler fails before anything is written). Wherever they run, runs compute on one
    thread each (:func:`lgcf.studies.workers.one_thread_per_run`; in this process for the context only)."""
    if scheduler is None:
        n = workers or os.cpu_count() or 1
        if n <= 1:
            with one_thread_per_run():
                yield _serial
            return
        pool = ProcessPoolExecutor(max_workers=n, initializer=quiet_worker)
        try:
            yield _in_pool(pool)
        except (KeyboardInterrupt, Terminated):
            stop_workers(pool)
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        return
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:
        raise LgcfError("scheduler: needs the 'distributed' package (pip install distributed)") from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise LgcfError(f"scheduler = {scheduler!r}: cannot connect ({exc})") from None

    def execute(jobs: list[RunJob], done) -> None:
        futures = client.map(run_one, jobs, pure=False)
        by_future = dict(zip(futures, jobs, strict=True))
        for future in dask_completed(futures):
            done(by_future[future], future.result())

    with client:
        client.run(one_thread_in_this_worker)
        yield execute


def check_execution(workers, scheduler) -> int | None:
    """The worker count checked (:func:`lgcf.studies.workers.check_workers`) and the scheduler's address."""
    workers = check_workers(workers)
    if scheduler is not None:
        if not isinstance(scheduler, str) or not scheduler.strip():
            raise LgcfError(f"scheduler = {scheduler!r}: must be a scheduler address such as tcp://host:8786")
        if workers is not None:
            raise LgcfError("workers: not used with a Dask scheduler (the cluster's workers run the sweep)")
    return workers


def run_sweep(
    scenario: SweepScenario | str | os.PathLike,
    out_dir: str | os.PathLike,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
) -> SweepSummary:
    """Run ``scenario`` (a :class:`SweepScenario` or a scenario TOML file) into ``out_dir``.

    ``workers``: local processes (default one per core); ``scheduler``: address of an existing Dask
    scheduler instead; ``resume``: keep the run files already in ``out_dir`` and run only the missing ones.
    A run that raises is recorded as failed; the sweep goes on. Returns the :class:`SweepSummary`.
    """
    start = time.perf_counter()
    if not isinstance(scenario, SweepScenario):
        scenario = load_scenario(scenario)
    workers = check_execution(workers, scheduler)
    out = Path(out_dir)
    check_output_folder(out, ("sweep.json", *OUTPUT_FILES.values()))
    fingerprint = scenario.fingerprint()
    check_study_folder(out, "sweep.json", "sweep", "scenario", fingerprint, resume, SWEEP_FORMAT_VERSION)
    jobs = _jobs(scenario)
    records = {}
    if resume and (out / "runs").is_dir():
        for job in jobs:
            if run_file(out, job.index).exists():
                records[job.index] = load_run(out, job)
    todo = [job for job in jobs if job.index not in records]

    def done(job: RunJob, outcome: dict) -> None:
        records[job.index] = save_run(out, job, outcome)
        bar.update(1)

    with executor(workers, scheduler) as execute:
        write_study_meta(out, "sweep.json", "scenario", fingerprint, SWEEP_FORMAT_VERSION)
        with tqdm(total=len(jobs), initial=len(records), disable=not progress, unit="run",
                  desc=f"sweep ({scenario.controller}, {scenario.fidelity})") as bar:
            execute(todo, done)
    ordered = tuple(records[i] for i in range(scenario.runs))
    summary = summarize(ordered, scenario)
    keep = ("sweep.json", *(run_file(out, i).relative_to(out).as_posix() for i in range(scenario.runs)))
    with output_set(out, "lgcf sweep", keep) as staged:
        write_outputs(staged.staging, ordered, summary, scenario)
    files = {k: str((out / v).resolve()) for k, v in summary["files"].items()}
    return SweepSummary(summary, ordered, files, len(todo), time.perf_counter() - start)
