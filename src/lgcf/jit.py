"""The one place where compiled kernels are configured.

Every hot loop is a plain Python function decorated with :func:`kernel`; numba compiles it with
``cache=True`` (compiled once per machine, reused by later runs and by CI's second test session).
A kernel given a signature (``@kernel(signature)``) is compiled for it eagerly: that is how a position
controller's step becomes a first-class function the compiled engine can take as an argument.
Setting the environment variable ``NUMBA_DISABLE_JIT=1`` runs everything as plain Python.
"""

from __future__ import annotations

import numba


def kernel(fn=None, /, **options):
    """``numba.njit(cache=True, ...)``; usable as ``@kernel``, ``@kernel(fastmath=False)`` or
    ``@kernel(signature)`` (a numba signature: compiled eagerly for exactly that signature)."""
    opts = {"cache": True, **options}
    if fn is None:
        return lambda f: numba.njit(**opts)(f)
    if callable(fn):
        return numba.njit(**opts)(fn)
    return lambda f: numba.njit(fn, **opts)(f)
