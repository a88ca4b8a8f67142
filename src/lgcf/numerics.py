"""Which floating-point kernels this process computes with (see :mod:`lgcf`'s docstring)."""

from __future__ import annotations

import os

from . import NUMERICS_PINNED, PORTABLE_NUMERICS


def numerics_report() -> dict:
    """The BLAS libraries' kernel sets (threadpoolctl), numpy's disabled CPU features, and whether both are
    lgcf's portable choice (``portable``: True where every run of this process gives the numbers the same
    pinned versions give on any x86-64 CPU)."""
    import numpy as np
    from threadpoolctl import threadpool_info

    blas = sorted({str(i.get("architecture")) for i in threadpool_info() if i.get("internal_api") == "openblas"})
    features = np._core._multiarray_umath.__cpu_features__
    portable = (NUMERICS_PINNED and blas == [PORTABLE_NUMERICS["OPENBLAS_CORETYPE"]]
                and not features.get("X86_V4", False)
                and os.environ.get("NPY_DISABLE_CPU_FEATURES") == PORTABLE_NUMERICS["NPY_DISABLE_CPU_FEATURES"])
    return {"blas_kernels": blas, "numpy_avx512": bool(features.get("X86_V4", False)), "portable": bool(portable)}
