"""Worker processes of the studies: an interrupt is the parent's to handle (it reports it and stops them), and
each run computes on one thread."""

from __future__ import annotations

import signal
from concurrent.futures import ProcessPoolExecutor

from threadpoolctl import threadpool_limits

# A run's matrices are small: more BLAS threads only spin on the core another worker needs (measured in
# docs/design.md, "Timings").
RUN_THREADS = 1


def one_thread_per_run():
    """Limit the linear-algebra libraries (OpenBLAS) to :data:`RUN_THREADS`; the returned limiter, used in a
    ``with``, restores them."""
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
