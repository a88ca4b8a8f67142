"""Critical-region maps (Eq. 26-29) in exact integer arithmetic, rounded once at the end.

Every float is a dyadic rational, so the problem data scaled by one power of two are integers, and the
KKT system of an active set is solved exactly by fraction-free Gauss-Jordan elimination. The region's rows
are then the correctly rounded values of the exact rows: they do not depend on which BLAS kernels the CPU
selects, and a row that cancels exactly (an inactive constraint that the active ones determine) is exactly
zero instead of rounding noise that normalisation would blow up to a unit row.
"""

from __future__ import annotations

import math

import numpy as np


def integers(arrays) -> list:
    """The float arrays ``arrays`` as nested lists of ints, all scaled by the same power of two."""
    ratios = [[float(x).as_integer_ratio() for x in np.ravel(a)] for a in arrays]
    shift = max((den.bit_length() - 1 for rs in ratios for _, den in rs), default=0)
    out = []
    for a, rs in zip(arrays, ratios, strict=True):
        flat = [num << (shift - den.bit_length() + 1) for num, den in rs]
        out.append(np.array(flat, dtype=object).reshape(np.shape(a)).tolist())
    return out


def solve(K: list, R: list):
    """(Y, D) with K Y = D R exactly (D = +-det K != 0), or None if K is singular; fraction-free Gauss-Jordan
    elimination (every division below is exact)."""
    n = len(K)
    M = [list(K[i]) + list(R[i]) for i in range(n)]
    prev = 1
    for k in range(n):
        p = next((i for i in range(k, n) if M[i][k] != 0), None)
        if p is None:
            return None
        M[k], M[p] = M[p], M[k]
        pivot, row_k = M[k][k], M[k]
        for i in range(n):
            if i != k:
                row, f = M[i], M[i][k]
                M[i] = [(pivot * a - f * b) // prev for a, b in zip(row, row_k, strict=True)]
        prev = pivot
    return [row[n:] for row in M], prev


CANCEL_BITS = 40  # a sum below 2^-40 (9.1e-13) of its terms' magnitudes is rounding noise of the data


def cancelled(row_terms: list, const_terms: list):
    """(row, constant) of an affine function of theta given as sums of exact terms (``row_terms[j]`` summing
    to its coefficient j, ``const_terms`` to its constant). Where every coefficient cancels below
    2^-CANCEL_BITS of its terms' magnitudes, the row is zero, and so is the constant if it cancels likewise:
    the data are rounded to 1.1e-16 of themselves, so an inactive constraint that the active ones determine
    only up to that rounding (a pair of opposite inequalities whose coefficients are not exactly opposite)
    leaves such a remainder, which normalisation would blow up to a unit row."""
    row = [sum(terms) for terms in row_terms]
    if all(_noise(x, terms) for x, terms in zip(row, row_terms, strict=True)):
        const = sum(const_terms)
        return [0] * len(row), 0 if _noise(const, const_terms) else const
    return row, sum(const_terms)


def _noise(total: int, terms: list) -> bool:
    return abs(total) << CANCEL_BITS <= sum(abs(t) for t in terms)


def unit_rows(G: list, g: list):
    """Integer rows (G, g) of ``G theta <= g`` as float64 unit rows (correctly rounded before the norm);
    a row with G = 0 is returned as zeros with g reduced to its sign (+1, 0 or -1)."""
    d = len(G[0]) if G else 0
    Gf, gf = np.zeros((len(G), d)), np.zeros(len(G))
    for i, (row, c) in enumerate(zip(G, g, strict=True)):
        bits = max(abs(x).bit_length() for x in row)
        if bits == 0:
            gf[i] = (c > 0) - (c < 0)
            continue
        s = bits - 64
        scaled = [_ratio(x, s) for x in row]
        norm = math.sqrt(math.fsum(x * x for x in scaled))
        Gf[i] = [x / norm for x in scaled]
        gf[i] = _ratio(c, s) / norm
    return Gf, gf


def _ratio(x: int, s: int) -> float:
    """x / 2^s correctly rounded; +-inf beyond the float range."""
    try:
        return x / (1 << s) if s >= 0 else float(x << -s)
    except OverflowError:
        return math.copysign(math.inf, x)
