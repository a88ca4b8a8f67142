"""Helpers shared by CLI commands: loading a config, checking output locations, printing JSON.

Building the parser imports only what names its choices (:mod:`lgcf.choices`, the parameters' classes, the
controllers' names): a command imports its work (numpy, numba, the engine) when it runs, so ``lgcf --help``
and ``lgcf CMD --help`` answer at once and compile nothing (``benchmarks/bench_startup.py``).
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
from pathlib import Path

from ..errors import LgcfError
from ..fields import WORKERS, FieldError, check, declared
from ..limits import worker_count
from ..params import FacilityParams, load_params


def add_config_option(parser) -> None:
    parser.add_argument("--config", metavar="FILE.toml", help="parameter file (keys override the paper's defaults)")


def params_from_args(args) -> FacilityParams:
    """The parameters named by ``--config``, else the paper's defaults."""
    return load_params(args.config) if getattr(args, "config", None) else FacilityParams()


def _check_parents(path: Path, option: str) -> None:
    """The nearest existing ancestor of ``path`` must be a folder this process may write in (the rest can
    be created)."""
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise LgcfError(f"{option} {path}: {parent} exists and is not a folder")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise LgcfError(f"{option} {path}: cannot write in the folder {parent}")
            return


def output_dir(path: str | os.PathLike, option: str = "--out", files: tuple[str, ...] = ()) -> Path:
    """``path`` as an output folder, checked before any work: an existing file (or a file where a parent
    folder should be), or an existing entry of ``files`` (the names the command will write into it) that is
    not a regular file, is refused with a one-line LgcfError naming ``option``. Nothing is created here: the
    command's files appear together when its work is done (:func:`lgcf.fileio.output_set`), so a command
    that fails leaves no empty folder behind."""
    from ..fileio import MANIFEST, check_writable_target

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise LgcfError(f"{option} {path}: exists and is not a folder")
    if path.is_dir() and not os.access(path, os.W_OK | os.X_OK):
        raise LgcfError(f"{option} {path}: cannot write in the folder")
    _check_parents(path, option)
    for name in (*files, MANIFEST):
        check_writable_target(path / name, option)
    return path


def add_force_option(parser) -> None:
    parser.add_argument("--force", action="store_true",
                        help="replace the files of an earlier run with the same name in the output folder")


def refuse_earlier_run(folder: Path, names, force: bool) -> None:
    """Unless ``force``, refuse (one-line LgcfError) a run whose file ``names`` an earlier run left in
    ``folder``: a run never replaces another's files silently."""
    if force:
        return
    for name in names:
        if (folder / name).exists():
            raise LgcfError(f"--out {folder}: {name} exists (an earlier run's); pass --force to replace it, or "
                            "choose another --out")


def output_file(path: str | os.PathLike, option: str = "--out") -> Path:
    """``path`` as an output file, checked before any work: an existing folder, device node, FIFO or socket
    (or a symlink to one), or a file where a parent folder should be, is refused with a one-line LgcfError
    naming ``option``. Missing parent folders are created when the file is written
    (:func:`lgcf.fileio.atomic_write`)."""
    from ..fileio import check_writable_target

    path = Path(path)
    if path.is_dir():
        raise LgcfError(f"{option} {path}: is a folder, must name a file")
    _check_parents(path, option)
    check_writable_target(path, option)
    return path


def capped_workers(requested: int | None, jobs: int) -> int | None:
    """``--workers`` (checked by :func:`declared_option`; None: one per core) capped by the jobs and the cores
    (:func:`lgcf.limits.worker_count`), with a note on stderr when the cap applies."""
    if requested is None:
        return None
    workers = worker_count(requested, jobs)
    if workers < requested:
        print(f"lgcf: --workers {requested} capped to {workers} ({jobs} runs, {os.cpu_count() or 1} cores)",
              file=sys.stderr)
    return workers


WAIT_S = 0.05  # the main thread's wait for a worker thread between looks at its signals


def interruptible(work):
    """``work(stop)`` run in a worker thread while the main thread waits, returning its result or raising its
    exception: SIGINT and SIGTERM are honoured within :data:`WAIT_S` even inside one long library call that
    runs no Python code (qhull in an mpQP solve), because the main thread is the one that raises; the command
    then ends and its process with the thread. ``stop`` (a :class:`threading.Event`) is set when the wait is
    interrupted, for ``work`` to leave at its next check. The same computation as a direct call; off the main
    thread a direct call."""
    stop = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        return work(stop)
    outcome: dict = {}

    def target() -> None:
        try:
            outcome["value"] = work(stop)
        except BaseException as exc:  # noqa: BLE001 - handed to the waiting thread
            outcome["error"] = exc

    worker = threading.Thread(target=target, name="lgcf-work", daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(WAIT_S)
    except BaseException:
        stop.set()
        raise
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


def region_progress(label: str, every: int = 200, stop=None):
    """A progress callback for :func:`lgcf.mpqp.solver.solve_mpqp`: a stderr line every ``every`` regions,
    only on a terminal (scripts and logs see no progress lines); with ``stop`` (an event set by
    :func:`interruptible`) it also ends the solve once ``stop`` is set. None when it has nothing to do."""
    tty = sys.stderr.isatty()
    if not tty and stop is None:
        return None

    def show(done: int, found: int) -> None:
        if stop is not None and stop.is_set():
            raise KeyboardInterrupt  # the waiting thread was interrupted: this solve's result is not wanted
        if tty and done and done % every == 0:
            print(f"{label}: {done} regions explored, {found} found", file=sys.stderr)

    return show


def print_json(obj) -> None:
    """``obj`` as JSON on stdout (NaN and inf as null)."""
    from ..fileio import json_text

    sys.stdout.write(json_text(obj) + "\n")


def print_summary(out: dict, as_json: bool) -> None:
    """``out`` as JSON, or one ``key value`` line per entry."""
    if as_json:
        print_json(out)
        return
    width = max(map(len, out), default=0) + 2
    for key, value in out.items():
        print(f"{key:{width}s}{value}")


def declared_option(flag: str, m):
    """argparse type: the option's text as a number checked against the declaration ``m`` (:mod:`lgcf.fields`),
    else the checker's one line naming ``flag`` and the allowed range."""

    def parse(text: str):
        value = text
        for number in (int, float):
            try:
                value = number(text)
                break
            except ValueError:
                continue
        try:
            return check(flag, value, m)
        except FieldError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return parse


def check_options(args, options) -> None:
    """The options declared in the dataclass ``options`` (its fields named as the options: ``load_torque`` for
    ``--load-torque``) checked on ``args`` and normalised, as :func:`declared_option` checks one as it is parsed."""
    for name, m in declared(options).items():
        setattr(args, name, check(f"--{name.replace('_', '-')}", getattr(args, name), m))


def add_study_options(p) -> None:
    """The options of a study of many runs: --workers, --scheduler, --resume, --json."""
    p.add_argument("--workers", type=declared_option("--workers", WORKERS),
                   help="local worker processes (default: one per core; at most one per run and one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on the Dask cluster of this scheduler (tcp://host:port); give only a scheduler you "
                        "trust: Dask exchanges pickled data, which can run code")
    p.add_argument("--resume", action="store_true", help="keep the runs already in DIR, run only the missing ones")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def study_workers(args, n_runs: int) -> int | None:
    """A study's ``--workers`` capped by ``n_runs`` and the cores (not with a Dask ``--scheduler``, whose
    workers run it); the study checks its work against the budget before anything runs
    (:class:`lgcf.studies.runner.StudyBudget`)."""
    return args.workers if args.scheduler is not None else capped_workers(args.workers, n_runs)
