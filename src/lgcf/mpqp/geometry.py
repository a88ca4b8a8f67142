"""Polytope helpers for critical regions {theta : G theta <= g}: Chebyshev balls, redundancy, vertices."""

from __future__ import annotations

import daqp
import numpy as np
from scipy.optimize import linprog
from scipy.spatial import HalfspaceIntersection, QhullError

from ..jit import kernel

_BIG = 1e30


def normalize(G: np.ndarray, g: np.ndarray, tol: float):
    """Unit-norm rows; rows whose normal is below ``tol`` of the largest row norm are dropped as zero (rounding
    noise, not a direction), or ``None`` if one of them reads 0 <= g < 0 (g below ``tol`` of that norm)."""
    norms = np.sqrt(np.add.reduce(G * G, axis=1))
    limit = tol * float(np.max(norms, initial=0.0))
    keep = norms > limit
    if keep.all():
        return G / norms[:, None], g / norms, keep
    if np.any(g[~keep] < -limit):
        return None
    return G[keep] / norms[keep, None], g[keep] / norms[keep], keep


def mul(A, B) -> np.ndarray:
    """A @ B summed in a fixed order, without a BLAS kernel: the same bits whichever kernels the CPU selects
    (the solver's decisions compare such products with tolerances)."""
    A, B = np.asarray(A), np.asarray(B)
    if B.ndim == 1:
        return np.add.reduce(A * B, axis=-1)
    return np.add.reduce(A[..., :, None] * B, axis=-2)


def dependent(M: np.ndarray, tol: float) -> bool:
    """Whether the rows of M are linearly dependent to within ``tol`` of their norms: some row's distance to the
    span of the others, rows scaled to unit norm, pivoted by a Gram-Schmidt pass (sums in a fixed order), is
    below ``tol`` (two rows opposite up to the data's rounding, not only exactly dependent ones)."""
    norms = np.sqrt(np.add.reduce(M * M, axis=1))
    if np.any(norms == 0.0):
        return True
    res = M / norms[:, None]
    while len(res):
        q = np.add.reduce(res * res, axis=1)
        best = int(np.argmax(q))
        if q[best] <= tol * tol:
            return True
        u = res[best] / np.sqrt(q[best])
        res = np.delete(res, best, axis=0)
        res = res - np.outer(mul(res, u), u)
    return False


def chebyshev(G: np.ndarray, g: np.ndarray, r_max: float, eq: tuple | None = None):
    """Centre and radius of the largest ball in {G theta <= g} (rows unit-norm), optionally inside a hyperplane.

    ``eq = (n, c)`` restricts the centre to n'theta = c and measures distances inside that hyperplane.
    Returns (centre, radius) or (None, -inf) if the set is empty. The LP is solved by daqp's proximal-point
    mode (its cost measured in docs/empc.md), with scipy's HiGHS as fallback.
    """
    d = G.shape[1]
    if eq is None:
        norms = np.ones(len(g))
    else:
        n, c = eq
        tangent = G - np.outer(mul(G, n), n)
        norms = np.linalg.norm(tangent, axis=1)
    k = len(g) + (eq is not None)
    rows = np.zeros((k, d + 1))
    rows[: len(g), :d] = G
    rows[: len(g), d] = norms
    upper = np.full(d + 1 + k, _BIG)
    upper[d] = r_max
    upper[d + 1:d + 1 + len(g)] = g
    lower = np.full(d + 1 + k, -_BIG)
    sense = np.zeros(d + 1 + k, dtype=np.int32)
    if eq is not None:
        rows[-1, :d] = n
        upper[-1] = lower[-1] = c
        sense[-1] = 5
    M = rows[: len(g)]
    cost = np.zeros(d + 1)
    cost[-1] = -1.0
    x, _, flag, _ = daqp.solve(np.zeros((d + 1, d + 1)), cost, np.ascontiguousarray(rows), upper, lower, sense,
                               eps_prox=1e-2, primal_tol=1e-10)
    x = np.asarray(x)
    if flag == 1 and np.all(mul(rows, x) <= upper[d + 1:] + 1e-9 * (1.0 + np.abs(upper[d + 1:]))):
        return _onto(x[:d], eq), float(x[-1])
    if flag == -1:
        return None, -np.inf
    res = linprog(cost, A_ub=M, b_ub=g, A_eq=None if eq is None else rows[-1:], b_eq=None if eq is None else [c],
                  bounds=[(None, None)] * d + [(None, r_max)], method="highs")
    if res.status != 0:
        return None, -np.inf
    return _onto(res.x[:d], eq), float(res.x[-1])


def _onto(x: np.ndarray, eq: tuple | None) -> np.ndarray:
    """x projected onto the hyperplane n'theta = c of ``eq`` (the LP solvers keep equalities only to their
    tolerance, and a centre a little off a facet would not be crossed by a step of that size)."""
    if eq is None:
        return x
    n, c = eq
    return x - (mul(n, x) - c) * n


def dedupe(G: np.ndarray, g: np.ndarray, tol: float) -> np.ndarray:
    """Indices of the first of each group of (numerically) identical unit-norm rows."""
    key = np.round(np.column_stack((G, g)) / tol)
    order = np.lexsort(key.T[::-1])  # stable: the first of equal keys comes first
    k = key[order]
    first = np.ones(len(k), dtype=bool)
    first[1:] = np.any(k[1:] != k[:-1], axis=1)
    return np.sort(order[first])


def irredundant(G: np.ndarray, g: np.ndarray, center: np.ndarray, tol: float):
    """(indices of the facet-defining rows, vertices) of the bounded polytope {G theta <= g}.

    ``center`` must lie strictly inside. Uses qhull's halfspace intersection for d >= 2 (the dual hull's
    vertices are the non-redundant rows), one LP per row when qhull fails, and the interval ends for d = 1.
    """
    d = G.shape[1]
    if d == 1:
        a = G[:, 0]
        hi = np.min(g[a > 0] / a[a > 0])
        lo = np.max(g[a < 0] / a[a < 0])
        up = np.flatnonzero(a > 0)[np.argmin(g[a > 0] / a[a > 0])]
        dn = np.flatnonzero(a < 0)[np.argmax(g[a < 0] / a[a < 0])]
        return np.array([dn, up]), np.array([[lo], [hi]])
    # about the centre as origin, so that qhull's dual points need no BLAS product (exact on every CPU)
    try:
        hs = HalfspaceIntersection(np.c_[G, -(g - mul(G, center))], np.zeros(d))
    except QhullError:
        return _irredundant_lp(G, g, tol)
    verts = np.asarray(hs.intersections) + center
    return facet_rows(G, g, verts, tol), verts


def facet_rows(G, g, verts, tol) -> np.ndarray:
    """Rows whose hyperplane holds d affinely independent vertices (a facet, not a touching plane): the
    differences of the vertices within ``tol`` of the row have d - 1 singular values above ``tol``.

    A pivoted Gram-Schmidt pass decides almost every row (its pivots bound the singular values both ways);
    an SVD decides the rest."""
    G, g, verts = (np.ascontiguousarray(a, dtype=float) for a in (G, g, verts))
    d = G.shape[1]
    state = _facet_state(G, g, verts, float(tol))
    for j in np.flatnonzero(state == 2):
        v = verts[np.abs(mul(verts, G[j]) - g[j]) <= tol]
        state[j] = np.linalg.matrix_rank(v[1:] - v[0], tol=tol) >= d - 1
    return np.flatnonzero(state)


@kernel
def _facet_state(G, g, verts, tol):
    """Per row 1 (facet), 0 (not a facet) or 2 (undecided). With pivots r_1 >= r_2 >= ... of m difference
    vectors, sigma_k <= sqrt(m) r_k, and sigma_k >= r_k / 2^k (Faddeev-Kahan)."""
    n, d = G.shape
    nv = verts.shape[0]
    state = np.zeros(n, dtype=np.int64)
    on = np.empty(nv, dtype=np.int64)
    res = np.empty((nv, d))
    for j in range(n):
        m = 0
        for i in range(nv):
            s = -g[j]
            for c in range(d):
                s += G[j, c] * verts[i, c]
            if abs(s) <= tol:
                on[m] = i
                m += 1
        if m < d:
            continue
        m -= 1
        for i in range(m):
            for c in range(d):
                res[i, c] = verts[on[i + 1], c] - verts[on[0], c]
        state[j] = 1
        for k in range(1, d):  # pivot k: the longest residual, projected out of the others
            best, r2 = 0, -1.0
            for i in range(m):
                q = 0.0
                for c in range(d):
                    q += res[i, c] * res[i, c]
                if q > r2:
                    best, r2 = i, q
            r = np.sqrt(r2)
            if np.sqrt(m) * r <= tol:
                state[j] = 0
                break
            if r <= 2.0 ** (k + 1) * tol:
                state[j] = 2
                break
            u = res[best] / r
            for i in range(m):
                q = 0.0
                for c in range(d):
                    q += res[i, c] * u[c]
                for c in range(d):
                    res[i, c] -= q * u[c]
    return state


def _irredundant_lp(G, g, tol):
    keep = []
    d = G.shape[1]
    for j in range(len(g)):
        others = np.delete(np.arange(len(g)), j)
        res = linprog(-G[j], A_ub=np.r_[G[others], G[j][None]], b_ub=np.r_[g[others], g[j] + 1.0],
                      bounds=[(None, None)] * d, method="highs")
        if res.status == 0 and -res.fun > g[j] + tol:
            keep.append(j)
    keep = np.array(keep, dtype=int)
    return keep, vertices_lp(G[keep], g[keep], tol)


def vertices_lp(G, g, tol):
    """Vertices by enumerating d-subsets of rows (fallback for small, degenerate polytopes)."""
    from itertools import combinations

    d = G.shape[1]
    out = []
    for rows in combinations(range(len(g)), d):
        M = G[list(rows)]
        if abs(np.linalg.det(M)) < 1e-12:
            continue
        v = np.linalg.solve(M, g[list(rows)])
        if np.all(mul(G, v) <= g + tol):
            out.append(v)
    return np.array(out).reshape(-1, d)


def hyperplane_basis(n):
    """Orthonormal basis (d, d-1) of the hyperplane normal to the unit vector n: the last d-1 columns of the
    Householder reflection that maps n onto -sign(n_1) e_1 (the basis an SVD of the row n returns)."""
    w = n.copy()
    w[0] += 1.0 if n[0] >= 0 else -1.0
    return np.eye(len(n))[:, 1:] - np.outer(w, w[1:]) * (2.0 / mul(w, w))
