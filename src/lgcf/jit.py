"""The one place where compiled kernels are configured.

Every hot loop is a plain Python function decorated with :func:`kernel`; numba compiles it with
``cache=True`` (compiled once per machine, reused by later runs and by CI's second test session).
Nothing compiles at import: a kernel compiles (or loads from the cache) at its first call, so a run compiles
only the kernels it uses and a command that runs none (``lgcf --help``, ``lgcf info``) compiles nothing. A
kernel passed to another as a first-class function (a position controller's step, taken by the compiled
engine) compiles for the function type's signature when it is first passed. The first compilation of a
process is announced on the logger ``lgcf`` (:data:`COMPILE_NOTE`, level INFO), which the command line shows
on stderr. Setting the environment variable ``NUMBA_DISABLE_JIT=1`` runs everything as plain Python.
Compiled kernels are cached in ``$NUMBA_CACHE_DIR`` if set, else beside the source (``__pycache__``),
else in numba's user-wide folder (``~/.cache/numba``); where none of them can be written (a read-only
installation run with an unwritable HOME) a private temporary folder, removed at exit, is used instead.
A cached kernel is valid only for the lgcf sources it was compiled from, all of them: numba stamps an entry
with its own file alone, while a kernel inlines others from other files (the drive tick, the sensors), so
lgcf's kernels are stamped with :func:`package_stamp` instead (an edit anywhere in the package recompiles).

A kernel reads its arrays without bounds checks, so every public entry point into compiled code checks its
inputs first (:func:`kernel_array`, :func:`kernel_number`): shapes, lengths and finiteness, a ValueError
(:class:`lgcf.errors.LgcfError`) naming the input otherwise.
"""

from __future__ import annotations

import atexit
import functools
import hashlib
import inspect
import logging
import shutil
import tempfile
from pathlib import Path

import numba
import numpy as np
from numba.core import caching, event
from numba.core.caching import InTreeCacheLocator, UserProvidedCacheLocator, UserWideCacheLocator

from .errors import LgcfError

PACKAGE = Path(__file__).resolve().parent
COMPILE_NOTE = "compiling the numerical kernels this run uses (once: later runs load them from the cache)"


def kernel(fn=None, /, *, allocates=True, **options):
    """``numba.njit(cache=True, ...)``; usable as ``@kernel``, ``@kernel(fastmath=False)`` or
    ``@kernel(signature)`` (a numba signature: compiled for exactly that signature at the first call, its
    arguments converted to it, e.g. a kernel passed where the signature has a function type).

    ``allocates=False``: a kernel that creates no array, list or other heap object (and so everything inlined
    into it) is compiled without numba's reference-counted memory. Its array arguments are then not
    reference-counted on every inlined helper: where such a helper branches, numba cannot prune the count's
    atomic updates (their cost measured in docs/skew.md, "Speed of the drive kernel with the planar bridge").
    A kernel that does allocate fails to compile."""
    opts = {"cache": True, **options}
    if not allocates:
        opts["_nrt"] = False  # numba's switch for it (an underscored option: the pinned numba is tested)

    def compile_(f, signature=None):
        if opts["cache"]:
            _ensure_cache_folder(f)
        dispatcher = numba.njit(**opts)(f)
        if signature is None or not hasattr(dispatcher, "compile"):  # NUMBA_DISABLE_JIT: the Python function
            return dispatcher
        return OneSignature(dispatcher, signature)

    if fn is None:
        return compile_
    if callable(fn):
        return compile_(fn)
    return lambda f: compile_(f, fn)


class OneSignature:
    """A kernel of one signature, compiled for it (or loaded from the cache) at its first call; after that
    every call converts its arguments to the signature, none compiles another specialisation."""

    def __init__(self, dispatcher, signature):
        self.dispatcher, self.signature = dispatcher, signature
        self.__doc__, self.__name__ = dispatcher.__doc__, dispatcher.__name__

    def __call__(self, *args):
        if not self.dispatcher.signatures:
            self.dispatcher.compile(self.signature)
            self.dispatcher.disable_compile()
        return self.dispatcher(*args)


@functools.cache
def package_stamp() -> str:
    """A digest of every lgcf source file's content: the stamp of every cached lgcf kernel."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE.rglob("*.py")):
        digest.update(path.relative_to(PACKAGE).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


class _PackageStamp:
    """A numba cache locator's mixin: an lgcf kernel's entry stamped with :func:`package_stamp`."""

    def get_source_stamp(self):
        if Path(self._py_file).resolve().is_relative_to(PACKAGE):
            return package_stamp()
        return super().get_source_stamp()


LOCATORS = tuple(type(base.__name__, (_PackageStamp, base), {})
                 for base in (UserProvidedCacheLocator, InTreeCacheLocator, UserWideCacheLocator))
caching.CacheImpl._locator_classes = [*LOCATORS, *caching.CacheImpl._locator_classes[len(LOCATORS):]]


def _ensure_cache_folder(fn) -> None:
    """Give numba a private temporary cache folder if it can write none of its own for ``fn``'s source
    (it would refuse to compile the kernel at all)."""
    source = inspect.getfile(fn)
    if any(locator.from_function(fn, source) is not None for locator in LOCATORS):
        return
    folder = tempfile.mkdtemp(prefix="lgcf-numba-")
    atexit.register(shutil.rmtree, folder, True)
    numba.config.CACHE_DIR = folder


class CompileNote(event.Listener):
    """Logs :data:`COMPILE_NOTE` at the first compilation of this process (numba's ``numba:compile`` event,
    sent only when a kernel is not in the cache); ``given`` tells whether it was logged."""

    def __init__(self):
        self.given = False

    def on_start(self, ev) -> None:
        if not self.given:
            self.given = True
            logging.getLogger("lgcf").info(COMPILE_NOTE)

    def on_end(self, ev) -> None:
        pass


compile_note = CompileNote()
event.register("numba:compile", compile_note)


def kernel_array(name: str, value, shape: tuple, allow: str = "", dtype=np.float64) -> np.ndarray:
    """``value`` as the C-contiguous array of ``dtype`` a kernel takes, of ``shape`` (per axis a length, or
    None: any length >= 1), every entry finite; ``allow`` = "nan" allows NaN (a missing value), "inf" allows
    +-inf (never), "any" both. Else an LgcfError (a ValueError) naming ``name``."""
    try:
        array = np.ascontiguousarray(value, dtype=dtype)
    except (TypeError, ValueError):
        raise LgcfError(f"{name}: must be an array of numbers") from None
    if array.ndim != len(shape) or any(n < 1 if want is None else n != want
                                       for n, want in zip(array.shape, shape, strict=False)):
        wanted = ", ".join("n" if want is None else str(want) for want in shape)
        raise LgcfError(f"{name}: shape {array.shape}, must be ({wanted}{',' if len(shape) == 1 else ''})"
                        + (" with n >= 1" if None in shape else ""))
    if allow != "any":
        bad = np.isinf(array) if allow == "nan" else np.isnan(array) if allow == "inf" else ~np.isfinite(array)
        if bad.any():
            where = tuple(int(i) for i in np.argwhere(bad)[0])
            raise LgcfError(f"{name}: entry {where} is {array[where]}, must be "
                            f"{dict(nan='finite or NaN', inf='a number').get(allow, 'finite')}")
    return array


def kernel_number(name: str, value, lo: float = -np.inf) -> float:
    """``value`` as a finite float >= ``lo``, else an LgcfError naming ``name``."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise LgcfError(f"{name} = {value!r}: must be a number") from None
    if not (np.isfinite(number) and number >= lo):
        raise LgcfError(f"{name} = {number!r}: must be a finite number" + (f" >= {lo:g}" if lo > -np.inf else ""))
    return number
