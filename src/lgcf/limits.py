"""The limits every input and every run is held to (docs/limits.md): input size, nesting, work and memory.

Input files larger than :func:`max_input_bytes` (64 MiB; ``LGCF_MAX_INPUT_BYTES``) or nested deeper than
:data:`MAX_NESTING` levels are refused. Before a run starts its work (simulation steps: one position-loop
step of one axis, one drive tick of one motor, a fiftieth of one QP solve) and the memory of its arrays are
estimated; beyond :func:`max_work` (``LGCF_MAX_WORK``, 1e10 steps, a few hours on one core) or
:func:`max_memory` (``LGCF_MAX_MEMORY``, 8 GiB) it is refused with a line saying how to allow it. Worker
counts are capped by the number of jobs and of cores (:func:`worker_count`). An mpQP solve stops with one
line beyond :func:`mpqp_max_regions` regions (``LGCF_MPQP_MAX_REGIONS``, 20000: with the regions' rows and
affine laws, well under the memory limit) or :func:`mpqp_max_seconds` (``LGCF_MPQP_MAX_SECONDS``, 900 s).
"""

from __future__ import annotations

import math
import os

from .errors import LgcfError

MAX_NESTING = 64
DEFAULTS = {"LGCF_MAX_INPUT_BYTES": 64 * 2**20, "LGCF_MAX_WORK": 1e10, "LGCF_MAX_MEMORY": 8 * 2**30,
            "LGCF_MPQP_MAX_REGIONS": 20_000, "LGCF_MPQP_MAX_SECONDS": 900}
MAX_RUNS = 1_000_000  # runs of one sweep
QP_SOLVE_STEPS = 50  # one daqp solve of an axis's QP costs about as much as 50 simulation steps


def _limit(name: str) -> float:
    """The limit set by the environment variable ``name`` (a number > 0), else its default."""
    text = os.environ.get(name, "").strip()
    if not text:
        return DEFAULTS[name]
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not value > 0:  # also refuses nan
        raise LgcfError(f"{name} = {text!r}: must be a number > 0")
    return value


def max_input_bytes() -> int:
    """Largest input file read, bytes."""
    return int(_limit("LGCF_MAX_INPUT_BYTES"))


def max_work() -> float:
    """Largest work of one command, simulation steps."""
    return _limit("LGCF_MAX_WORK")


def max_memory() -> float:
    """Largest memory of one run's arrays, bytes."""
    return _limit("LGCF_MAX_MEMORY")


def mpqp_max_regions() -> int:
    """Most critical regions an mpQP solve may find before it stops."""
    return int(_limit("LGCF_MPQP_MAX_REGIONS"))


def mpqp_max_seconds() -> float:
    """Longest an mpQP solve may run before it stops, s."""
    return _limit("LGCF_MPQP_MAX_SECONDS")


def size_text(n_bytes: float) -> str:
    """``n_bytes`` in the largest binary unit that keeps it >= 1, e.g. ``74.5 GiB``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n_bytes < 1024 or unit == "PiB":
            return f"{n_bytes:.3g} {unit}"
        n_bytes /= 1024
    raise AssertionError("unreachable")


def check_budget(what: str, work: float = 0.0, memory_bytes: float = 0.0) -> None:
    """Refuse ``what`` (e.g. "simulate: path 1, drive fidelity") if its estimated work or memory is beyond
    the budget, with one line saying why and how to allow it."""
    if memory_bytes > max_memory():
        raise LgcfError(f"{what}: needs about {size_text(memory_bytes)} of memory, beyond the limit of "
                        f"{size_text(max_memory())} (set LGCF_MAX_MEMORY=<bytes> to allow more)")
    if work > max_work():
        raise LgcfError(f"{what}: needs about {work:.3g} simulation steps, beyond the limit of {max_work():.3g} "
                        "(set LGCF_MAX_WORK=<steps> to allow more)")


def worker_count(requested: int | None, jobs: int) -> int:
    """Worker processes for ``jobs`` jobs: ``requested`` (default one per core), at most one per job and
    one per core."""
    cores = os.cpu_count() or 1
    return max(1, min(requested or cores, jobs, cores))
