"""The one runner of the studies' jobs (sweep, design, reproduction, fault study): in this process, in a local
process pool or on an existing Dask cluster; each finished job's record written as a versioned run file, so an
interrupted study resumes; progress with the total and an ETA on stderr.

A :class:`Job` is a key, a module-level function and its arguments; the function returns a JSON-able record
(``{"status": "ok" | "error", ...}``). The calling process writes ``OUT/runs/KEY.json`` atomically as each job
finishes (its ``identity``, what the job is, its ``job`` digest, the digest of what it computes, and the
record's own content ``digest`` written with it), so the workers need no shared file system, and hands every
study the record read back from that text: a study's results are the same whether its jobs ran serially, in
parallel, on Dask or were resumed. Wherever they run, jobs compute on one thread each
(:func:`lgcf.studies.workers.one_thread_per_run`).

A resumed study trusts no run file unchecked (:func:`lgcf.studies.records.verified_record`): a record is
reused only if its file is a regular file within the input limit, equal to the size and SHA-256 the study's
manifest lists for it (if it lists it), whole JSON of this format with its content digest, the record of this
very job (``job`` digest and identity) and of the record schema (:func:`lgcf.studies.records.check_record`).
Any other is run again; the study says how many (:attr:`Runner.rerun`, one line on stderr). A run file that
is not a regular file is refused, as every output.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import logging
import os
import re
import sys
import time
import warnings
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import lgcf

from ..errors import LgcfError, Terminated
from ..fileio import (
    MANIFEST,
    atomic_write_text,
    check_writable_target,
    json_ready,
    json_text,
)
from ..limits import check_budget, max_work
from ..paths import PathWarning, load_path
from ..sim.api import DEFAULT_SENSORS, run_cost, simulate
from ..sim.rover_sensors import stream_samples, streams_text
from .records import RUN_FORMAT_VERSION, digest, listed_files, read_versioned, record_text, verified_record
from .workers import check_workers, one_thread_in_this_worker, one_thread_per_run, quiet_worker, stop_workers

RUN_FILE = re.compile(r"^([A-Za-z0-9_.-]+)\.json$")


@dataclass(frozen=True)
class Job:
    """One run of a study: ``function(*arguments)`` (a module-level function, so a worker process or a Dask
    worker can call it) returns its JSON-able record; ``key`` names its run file, ``identity`` (JSON-able) says
    what the job is: it is written into the run file and must match when the file is read back."""

    key: str
    function: Callable[..., dict]
    arguments: tuple
    identity: dict = field(default_factory=dict)

    def digest(self) -> str:
        """The digest of what this job computes: lgcf's version, the function's name, its arguments (their
        values, dataclasses field by field: :func:`named`) and the identity; a record answers this job only if
        it has it."""
        what = {"lgcf_version": lgcf.__version__, "identity": self.identity, "function": named(self.function),
                "arguments": self.arguments}
        return hashlib.sha256(json.dumps(what, sort_keys=True, default=named).encode()).hexdigest()


def named(obj):
    """``obj`` as JSON-able values for a digest (the ``default`` of ``json.dumps``): a dataclass as its class
    name and fields, an array as its items, a numpy number as its value, an enum as its value, a path as its
    text, a function as its qualified name; anything else has no stable name and is refused."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"class": type(obj).__qualname__, **{f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}}
    if isinstance(obj, np.ndarray | np.generic):
        return obj.tolist()
    if isinstance(obj, enum.Enum):
        return obj.value
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if callable(obj) and hasattr(obj, "__qualname__"):
        return f"{obj.__module__}.{obj.__qualname__}"
    raise TypeError(f"a job's argument of type {type(obj).__name__} has no stable name for its digest")


def simulation_record(path, controller: str, fidelity: str, params, seed: int, faults=(),
                      sensors=DEFAULT_SENSORS) -> dict:
    """One simulation's record: ``{"status": "ok", "metrics": ...}`` or ``{"status": "error", "error": "..."}``
    (a study of many runs records every failing run and goes on)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PathWarning)  # shown once when the study was loaded
            result = simulate(path, controller, fidelity, params, seed, faults, sensors)
        return {"status": "ok", "metrics": json_ready(result.metrics)}
    except Exception as exc:  # noqa: BLE001 - recorded as a failed run
        text = f"{type(exc).__name__}: {exc}".strip().splitlines()[0]
        return {"status": "error", "error": text}


class StudyBudget:
    """A study's runs costed as its jobs are built, before any runs: each run as :func:`lgcf.sim.api.simulate`
    costs it (:func:`lgcf.sim.api.run_cost`: its position steps, drive ticks and every stream of its rover
    sensors, with its own parameters), the work summed over the runs. ``what`` names the study ("sweep: 100
    runs", ``n_runs`` of them); :meth:`add` refuses (:func:`lgcf.limits.check_budget`, one line) the first run
    whose memory is beyond the budget, or the study as soon as the runs counted so far are beyond it."""

    def __init__(self, what: str, n_runs: int):
        self.what, self.n_runs = what, n_runs
        self.work, self.counted = 0.0, 0
        self._durations: dict[str, float] = {}

    def add(self, path: str, params, fidelity: str, sensors: tuple = DEFAULT_SENSORS) -> None:
        """Count one run of ``path`` (a path name or CSV file) with ``params``, ``fidelity`` and ``sensors``."""
        if path not in self._durations:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", PathWarning)  # shown once when the study was loaded
                self._durations[path] = load_path(path, params=params).duration_s
        duration = self._durations[path]
        work, memory = run_cost(duration, params, fidelity, sensors)
        check_budget(f"{self.what}: a run of path {path}, {fidelity} fidelity, {duration:g} s, sensors "
                     f"{streams_text(stream_samples(sensors, duration, params), params)}", memory_bytes=memory)
        self.work += work
        self.counted += 1
        if self.work > max_work():
            part = "" if self.counted == self.n_runs else f", the first {self.counted} of them"
            check_budget(f"{self.what}{part}", work=self.work)


def run_file(out: Path, key: str) -> Path:
    return out / "runs" / f"{key}.json"


def save_run(out: Path | None, job: Job, result: dict) -> dict:
    """Write ``job``'s record (versioned, with its identity, the job's digest and the record's content
    digest) to :func:`run_file` atomically (nowhere when ``out`` is None); returns the record as read back
    from its text."""
    if not isinstance(result, dict) or result.get("status") not in ("ok", "error"):
        raise LgcfError(f"run {job.key}: its function returned no record with status ok or error")
    clash = sorted(set(result) & {"format_version", "job", "digest", *job.identity})
    if clash:
        raise LgcfError(f"run {job.key}: its record repeats keys of its identity ({', '.join(clash)})")
    record = json.loads(record_text({"format_version": RUN_FORMAT_VERSION, "job": job.digest(), **job.identity,
                                     **result}))
    text = record_text({**record, "digest": digest(record)})
    if out is not None:
        atomic_write_text(run_file(out, job.key), text)
    return json.loads(text)


def check_execution(workers, scheduler) -> int | None:
    """``workers`` checked (:func:`lgcf.studies.workers.check_workers`: None, or a count in the declared range)
    and normalised; ``scheduler`` an address, and then no ``workers``."""
    workers = check_workers(workers)
    if scheduler is not None:
        if not isinstance(scheduler, str) or not scheduler.strip():
            raise LgcfError(f"--scheduler = {scheduler!r}: must be a scheduler address such as tcp://host:8786")
        if workers is not None:
            raise LgcfError("--workers: not used with --scheduler (the Dask cluster's workers run the study)")
    return workers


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
            raise LgcfError(f"{out}: already holds a {study}; pass --resume to complete it, "
                            "or choose another output folder")
        return
    if not meta_file.exists():
        return
    meta = read_versioned(meta_file, f"{study} file", study, version)
    old = meta.get(source, {})
    for key, value in fingerprint.items():
        if old.get(key) != value:
            raise LgcfError(f"{meta_file}: a {study} of a different {source} ({key} differs); "
                            "choose another output folder")


def write_study_meta(out: Path, meta_name: str, source: str, fingerprint: dict, version: int) -> None:
    """The study's record of what it runs, read back by :func:`check_study_folder`."""
    atomic_write_text(out / meta_name, json_text({"format_version": version, "lgcf_version": lgcf.__version__,
                                                  source: fingerprint}, indent=1, sort_keys=True) + "\n")


def _serial(jobs: list[Job], done) -> None:
    for job in jobs:
        done(job, job.function(*job.arguments))


def _in_pool(pool: ProcessPoolExecutor):
    """A runner of jobs in ``pool``: ``execute(jobs, done)`` calls ``done(job, record)`` as each job finishes."""

    def execute(jobs: list[Job], done) -> None:
        try:
            futures = {pool.submit(job.function, *job.arguments): job for job in jobs}
            for future in as_completed(futures):
                done(futures[future], future.result())
        except BrokenProcessPool:
            raise LgcfError("a worker process died; the finished runs are saved, rerun with --resume") from None

    return execute


@contextmanager
def executor(workers: int | None, scheduler: str | None):
    """The runner of jobs, ``execute(jobs, done)``, for the context: in this process (one worker), in one
    local process pool of ``workers`` (default one per core) kept for every call, or on the Dask cluster at
    ``scheduler`` (connected on entry, so an unreachable scheduler fails before anything is written; the
    dashboard's address is said once, :func:`dashboard_note`). Jobs
    compute on one thread each (in this process for the context only)."""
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
        raise LgcfError("--scheduler: needs the 'distributed' package (pip install distributed)") from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise LgcfError(f"--scheduler = {scheduler!r}: cannot connect ({exc})") from None

    def execute(jobs: list[Job], done) -> None:
        futures = [client.submit(job.function, *job.arguments, pure=False) for job in jobs]
        by_future = dict(zip(futures, jobs, strict=True))
        for future in dask_completed(futures):
            done(by_future[future], future.result())

    with client:
        client.run(one_thread_in_this_worker)
        logging.getLogger("lgcf").info(dashboard_note(client))
        yield execute


def dashboard_note(client) -> str:
    """The line that says where the Dask cluster's dashboard is (its address, or that it has none)."""
    if "dashboard" not in client.scheduler_info().get("services", {}):
        return f"Dask scheduler {client.scheduler.address}: no dashboard (the scheduler runs none)"
    return f"Dask dashboard: {client.dashboard_link}"


def clock(seconds: float) -> str:
    """``seconds`` as m:ss (h:mm:ss from an hour on)."""
    s = max(0, round(seconds))
    h, rest = divmod(s, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


class Progress:
    """The progress of a study on ``stream`` (stderr): ``label: done/total runs (R reused), m:ss elapsed, ETA
    m:ss``, the ETA from the rate of the runs this call executed, one line updated in place, only on a terminal
    (a log or a pipe gets none, so a failing study's stderr is its error line alone); :meth:`close` ends the
    line after a complete study and erases it before an error line. ``at_most``: the total is an upper bound
    (a search may stop earlier)."""

    def __init__(self, label: str, total: int, enabled: bool = True, at_most: bool = False, stream=None,
                 clock_s: Callable[[], float] = time.monotonic):
        self.label, self.total, self.enabled, self.at_most = label, total, enabled, at_most
        self.stream = stream if stream is not None else sys.stderr
        self.clock_s = clock_s
        self.start_s = clock_s()
        self.done = self.reused = self.executed = 0
        self.shown_s: float | None = None
        self.open = False

    def line(self) -> str:
        elapsed = self.clock_s() - self.start_s
        left = max(0, self.total - self.done)
        eta = clock(elapsed / self.executed * left) if self.executed else "-"
        of = f"of at most {self.total}" if self.at_most else f"of {self.total}"
        return (f"{self.label}: {self.done} {of} runs ({self.reused} reused), {clock(elapsed)} elapsed, "
                f"ETA {eta}")

    def add(self, executed: int = 0, reused: int = 0) -> None:
        self.executed += executed
        self.reused += reused
        self.done += executed + reused
        self.show()

    def show(self, final: bool = False) -> None:
        if not self.enabled or not getattr(self.stream, "isatty", lambda: False)():
            return
        now = self.clock_s()
        if not final and self.shown_s is not None and now - self.shown_s < 0.1:
            return
        self.shown_s = now
        self.stream.write(f"\r{self.line()}\x1b[K" + ("\n" if final else ""))
        self.open = not final
        self.stream.flush()

    def close(self, completed: bool = True) -> None:
        """The last line (when ``completed``), or the open one erased."""
        if completed:
            self.show(final=True)
        elif self.open:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
        self.open = False


class Runner:
    """The jobs of one study, used in a ``with``: ``run(jobs)`` executes the jobs whose record it has not got
    (with ``resume``, a job whose run file in ``out`` passes :func:`verified_record` is read back instead, and
    counted in ``reused``; one that fails is run again, counted in ``rerun`` and, when the context ends
    without an error, in one line on stderr), writes each run file as it finishes and returns {key: record}
    of ``jobs``. Entering connects the executor (:func:`executor`) before anything is written; ``progress`` is
    shown for the context. ``out`` None: no run files (the records are only returned)."""

    def __init__(self, out: Path | None, study: str, source: str, progress: Progress, workers: int | None = None,
                 scheduler: str | None = None, resume: bool = False):
        self.out, self.study, self.source, self.progress = out, study, source, progress
        self.workers, self.scheduler, self.resume = workers, scheduler, resume
        self.records: dict = {}
        self.executed = self.reused = 0
        self.refused: dict[str, str] = {}  # key -> why its run file was not reused
        self._listed: dict | None = None
        self._stack = ExitStack()

    @property
    def rerun(self) -> int:
        """The run files of an earlier call that failed their check (:func:`verified_record`), run again."""
        return len(self.refused)

    def __enter__(self) -> Runner:
        self._execute = self._stack.enter_context(executor(self.workers, self.scheduler))
        return self

    def __exit__(self, kind, exc, tb) -> None:
        try:
            self.progress.close(completed=kind is None)
            if kind is None and self.refused:
                first = next(iter(self.refused.values()))
                logging.getLogger("lgcf").warning(f"{self.study}: {self.rerun} of the {self.source}'s run files "
                                                  f"failed their check and were run again (first: {first})")
        finally:
            self._stack.__exit__(kind, exc, tb)

    def reuse(self, jobs) -> list:
        """With ``resume``, read back the run files of ``jobs`` that ``out`` holds and that pass
        :func:`verified_record` (counted in ``reused``; the others in :attr:`refused`; nothing is written);
        returns the jobs still to run. A run file that is not a regular file is refused (it is never
        replaced)."""
        todo = []
        for job in jobs:
            if job.key in self.records:
                continue
            file = None if self.out is None else run_file(self.out, job.key)
            if self.resume and file is not None and job.key not in self.refused and os.path.lexists(file):
                check_writable_target(file)
                if self._listed is None:
                    self._listed = listed_files(self.out)
                try:
                    self.records[job.key] = verified_record(file, job, self._listed.get(f"runs/{file.name}"))
                except LgcfError as exc:
                    self.refused[job.key] = str(exc)
                    todo.append(job)
                    continue
                self.reused += 1
                self.progress.add(reused=1)
            else:
                todo.append(job)
        return list({job.key: job for job in todo}.values())

    def run(self, jobs) -> dict:
        """The records of ``jobs``: reused (:meth:`reuse`) or executed, each run file written as it finishes."""

        def done(job: Job, result: dict) -> None:
            self.records[job.key] = save_run(self.out, job, result)
            self.executed += 1
            self.progress.add(executed=1)

        todo = self.reuse(jobs)
        if todo:
            self._execute(todo, done)
        return {job.key: self.records[job.key] for job in jobs}
