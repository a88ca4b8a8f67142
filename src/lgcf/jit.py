"""The one place where compiled kernels are configured.

Every hot loop is a plain Python function decorated with :func:`kernel`; numba compiles it with
``cache=True`` (compiled once per machine, reused by later runs and by CI's second test session).
A kernel given a signature (``@kernel(signature)``) is compiled for it eagerly: that is how a position
controller's step becomes a first-class function the compiled engine can take as an argument.
Setting the environment variable ``NUMBA_DISABLE_JIT=1`` runs everything as plain Python.
Compiled kernels are cached in ``$NUMBA_CACHE_DIR`` if set, else beside the source (``__pycache__``),
else in numba's user-wide folder (``~/.cache/numba``); where none of them can be written (a read-only
installation run with an unwritable HOME) a private temporary folder, removed at exit, is used instead.
"""

from __future__ import annotations

import atexit
import inspect
import shutil
import tempfile

import numba
from numba.core.caching import InTreeCacheLocator, UserProvidedCacheLocator, UserWideCacheLocator

LOCATORS = (UserProvidedCacheLocator, InTreeCacheLocator, UserWideCacheLocator)


def kernel(fn=None, /, *, allocates=True, **options):
    """``numba.njit(cache=True, ...)``; usable as ``@kernel``, ``@kernel(fastmath=False)`` or
    ``@kernel(signature)`` (a numba signature: compiled eagerly for exactly that signature).

    ``allocates=False``: a kernel that creates no array, list or other heap object (and so everything inlined
    into it) is compiled without numba's reference-counted memory. Its array arguments are then not
    reference-counted on every inlined helper: where such a helper branches, numba cannot prune the count's
    atomic updates (measured: 25 ns a call against 1.5 ns, a helper of three array arguments with one branch),
    and the drive kernel's tick ran 1.4-2.0x faster without them. A kernel that does allocate fails to compile."""
    opts = {"cache": True, **options}
    if not allocates:
        opts["_nrt"] = False  # numba's switch for it (an underscored option: the pinned numba is tested)

    def compile_(f, *signature):
        if opts["cache"]:
            _ensure_cache_folder(f)
        return numba.njit(*signature, **opts)(f)

    if fn is None:
        return compile_
    if callable(fn):
        return compile_(fn)
    return lambda f: compile_(f, fn)


def _ensure_cache_folder(fn) -> None:
    """Give numba a private temporary cache folder if it can write none of its own for ``fn``'s source
    (it would refuse to compile the kernel at all)."""
    source = inspect.getfile(fn)
    if any(locator.from_function(fn, source) is not None for locator in LOCATORS):
        return
    folder = tempfile.mkdtemp(prefix="lgcf-numba-")
    atexit.register(shutil.rmtree, folder, True)
    numba.config.CACHE_DIR = folder
