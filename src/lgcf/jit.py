"""The one place where compiled kernels are configured.

Every hot loop is a plain Python function decorated with :func:`kernel`; numba compiles it with
``cache=True`` (compiled once per machine, reused by later runs and by CI's second test session).
The plain-Python twin is ``fn.py_func``; tests hold the two equal. Setting the environment variable
``NUMBA_DISABLE_JIT=1`` runs everything as plain Python.
"""

from __future__ import annotations

import numba


def kernel(fn=None, **options):
    """``numba.njit(cache=True, ...)``; usable as ``@kernel`` or ``@kernel(fastmath=False)``."""
    opts = {"cache": True, **options}
    if fn is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(fn)
