"""Worker processes of the studies: an interrupt is the parent's to handle (it reports it and stops them)."""

from __future__ import annotations

import signal
from concurrent.futures import ProcessPoolExecutor


def quiet_worker() -> None:
    """Initializer of a worker process: SIGINT ignored (Ctrl-C reaches the whole process group, and the
    parent stops the workers), SIGTERM back to its default (it ends the worker at once)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """After an interrupt: cancel the runs not started and end the running ones instead of waiting."""
    processes = list((getattr(pool, "_processes", None) or {}).values())  # no public API before Python 3.14
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join()
