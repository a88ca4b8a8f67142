"""lgcf: track-following servo toolkit for a Lunar Gravity Compensation Facility.

The same numbers on every x86-64 CPU: OpenBLAS and numpy choose their kernels by the CPU when they load
(OpenBLAS's Haswell, SkylakeX or Zen kernels, numpy's AVX2 or AVX-512 loops), and kernels that differ in
the last bit of a sum give drive-fidelity runs that differ at 1e-8 and explicit laws with other regions.
Before numpy loads, lgcf therefore fixes both choices to ones every x86-64 CPU of the last decade runs
(:data:`PORTABLE_NUMERICS`); a variable already set in the environment wins, and where numpy was imported
before lgcf the choice is the CPU's (:func:`lgcf.numerics.numerics_report` says which applies).
"""

import os
import sys

__version__ = "0.1.0"  # the only place the version is written (pyproject.toml reads it)

# environment variable -> value read by OpenBLAS (both numpy's and scipy's copy) and numpy when they load
PORTABLE_NUMERICS = {
    "OPENBLAS_CORETYPE": "Haswell",  # AVX2 + FMA kernels, the same on Intel and AMD
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",  # numpy's AVX-512 loops off: AVX2 at most
}
NUMERICS_PINNED = "numpy" not in sys.modules
if NUMERICS_PINNED:
    for _name, _value in PORTABLE_NUMERICS.items():
        os.environ.setdefault(_name, _value)
