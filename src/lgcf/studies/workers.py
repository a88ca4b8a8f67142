"""Worker processes of the studies: how many a study may ask for (:data:`lgcf.fields.WORKERS`), an interrupt is the
parent's to handle (it reports it and stops them), and each run computes on one thread."""

from __future__ import annotations

import signal
from typing import TYPE_CHECKING

from ..fields import WORKERS, check

if TYPE_CHECKING:  # the command line reads WORKERS: nothing heavy at import
    from concurrent.futures import ProcessPoolExecutor

# A run's matrices are small: more BLAS threads only spin on the core another worker needs (measured in
# docs/design.md, "Timings").
RUN_THREADS = 1


def check_workers(workers, name: str = "workers") -> int | None:
    """``workers`` (None: one per core) checked against :data:`WORKERS`; an error names ``name``."""
    return None if workers is None else check(name, workers, WORKERS)


def one_thread_per_run():
    """Limit the linear-algebra libraries (OpenBLAS) to :data:`RUN_THREADS`; the returned limiter, used in a
    ``with``, restores them."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(RUN_THREADS)


def one_thread_in_this_worker() -> None:
    """:func:`one_thread_per_run` for the rest of a worker process's life."""
    one_thread_per_run()


def quiet_worker() -> None:
    """Initializer of a worker process: SIGINT ignored (Ctrl-C reaches the whole process group, and the
    parent stops the workers), SIGTERM back to its default (it ends the worker at once), one thread per run."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    one_thread_in_this_worker()


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """After an interrupt: cancel the runs not started and end the running ones instead of waiting."""
    processes = list((getattr(pool, "_processes", None) or {}).values())  # no public API before Python 3.14
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join()
