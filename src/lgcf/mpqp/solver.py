"""Exact mpQP solver by geometric exploration of the parameter space (Eq. 25-30): the exploration
(:class:`lgcf.mpqp.explorer.Explorer`, its algorithm in that module), repeated finer where a strict solve finds
it incomplete, and its statistics.
"""

from __future__ import annotations

import time

import numpy as np

from .explorer import REFINE, RESOLUTION, TOL_REL, Explorer
from .geometry import chebyshev
from .partition import Partition, Region
from .problem import MPQP, bounded, feasible_ray, feasible_scale, variable_scales

SAMPLES = 1000  # uniform parameters of the completeness check


def boundary_coverage(ex: Explorer) -> tuple[int, int]:
    """(facets ``ex`` found on the feasible set's boundary, those beyond which it goes on uncovered). Beyond the
    Chebyshev centre c of each such facet in its hyperplane, the farthest feasible parameter along the normal
    (:func:`feasible_ray`) is t away; c + t/2 normal must be in a region, to the containment tolerance or
    t/4 if smaller (a strip narrower than the tolerance is a strip, not rounding), but not below RESOLUTION
    of |theta| (rounding). Parameters sampled in the box miss a feasible strip many orders narrower than
    the box; this check does not."""
    uncovered = 0
    box = float(np.max(ex.p.theta_max - ex.p.theta_min))
    facets = ex.boundary_facets()
    for R, j in facets:
        others = np.arange(len(R.g)) != j
        c, _ = chebyshev(R.G[others], R.g[others], ex.scale, (R.G[j], R.g[j]))
        if c is None:
            continue
        t = 0.5 * feasible_ray(ex.p, c, R.G[j], box)
        theta = c + t * R.G[j]
        tol = max(min(ex.tol, t / 2), RESOLUTION * float(np.max(np.abs(theta))))
        if t > 0.0 and ex.feasible(theta) and ex.search(theta, tol) < 0:
            uncovered += 1
    return len(facets), uncovered


def sampled_coverage(ex: Explorer, n: int) -> tuple[int, int]:
    """(feasible parameters in no region of ``ex``, feasible parameters) among ``n`` uniform in the box around
    the feasible set: the independent completeness check (the QP at each, against one pass over all regions'
    rows)."""
    uncovered = feasible = 0
    for theta in ex.sample(n):
        if ex.feasible(theta):
            feasible += 1
            uncovered += ex.search(theta) < 0
    return uncovered, feasible


def coverage(ex: Explorer) -> dict:
    """The completeness figures of one exploration: sampled parameters, facets without a neighbour, the
    feasible set beyond the facets found on its boundary."""
    uncovered, feasible = sampled_coverage(ex, SAMPLES)
    boundary, boundary_uncovered = boundary_coverage(ex)
    return {"sampled_feasible": feasible, "sampled_uncovered": uncovered,
            "facets_without_neighbor": ex.facets_without_neighbor(),
            "boundary_facets": boundary, "boundary_uncovered": boundary_uncovered}


def parameter_scales(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Per parameter the power of two D_j <= 1 that brings the side hi_j - lo_j of the box around the feasible
    set to within a factor 2 of its largest side (1 for that side, for sides already within a factor 2 and for
    empty ones): theta = D u is exact in floats, and in u every side is as long as the largest."""
    sides = np.asarray(hi, dtype=float) - np.asarray(lo, dtype=float)
    top = float(np.max(sides, initial=0.0))
    out = np.ones(len(sides))
    for j, side in enumerate(sides):
        if 0.0 < side < 0.5 * top:
            out[j] = 2.0 ** -int(np.floor(np.log2(top / side)))
    return out


def _in_units(p: MPQP, D: np.ndarray, T: np.ndarray) -> MPQP:
    """The mpQP of ``p`` in the parameters u = theta / D and variables y = z / T (theta' F z = u' D F T y,
    S theta = S D u, A z = A T y; exact, the multipliers unchanged)."""
    return MPQP(T[:, None] * p.H * T, D[:, None] * p.F * T, p.A * T, p.b, p.S * D, p.theta_min / D,
                p.theta_max / D, p.c * T, p.equality_indices)


def _in_problem_units(R: Region, D: np.ndarray, T: np.ndarray) -> Region:
    """Region ``R`` of :func:`_in_units`'s mpQP as a region of the original one: its rows G u <= g as
    (G / D) theta <= g, normalised again, its laws' columns divided by D and the optimiser's rows times T, its
    vertices and centre times D, and as radius that of the ball about the centre inside the image of R's
    Chebyshev ball."""
    G = R.G / D
    norms = np.sqrt(np.add.reduce(G * G, axis=1))
    return Region(R.active, G / norms[:, None], R.g / norms, R.origin, T[:, None] * R.z_F / D, T * R.z_g,
                  R.lam_F / D, R.lam_g, R.center * D, R.radius * float(np.min(D)), R.vertices * D, R.neighbors)


def solve_mpqp(problem: MPQP, *, r_min_rel: float = 1e-9, step_rel: float = 1e-8, seed: int = 0,
               progress=None, strict: bool = False) -> Partition:
    """Partition the feasible parameter set of ``problem`` into critical regions (exact, complete).

    The solve stops with an LgcfError beyond the limits of :mod:`lgcf.limits` (regions, seconds); each
    region's work is short, so Ctrl-C stops it promptly. ``progress(done, found)`` is called before each
    region's facets are explored.

    ``r_min_rel`` (times ``stats["length_scale"]``: the largest side of the box around the feasible set, or of
    the parameter box) is the smallest Chebyshev radius a region may have; thinner (lower-dimensional) regions
    are dropped. ``step_rel`` is the step across a facet. ``seed`` drives the perturbation used when the start
    point lies on a region boundary.

    An open bound (-inf in theta_min, +inf in theta_max) is closed beyond the feasible set
    (:func:`lgcf.mpqp.problem.bounded`, ``stats["closed_bounds"]``), so the partition covers all of it; where
    the constraints leave the set unbounded on that side, the solve is refused naming the bound.

    Completeness is checked independently (``stats["complete"]``: sampled parameters, facets without a
    neighbour, the feasible set beyond each facet found on its boundary). ``strict`` (what ``lgcf mpqp solve``
    uses) solves in the problem's own units, each parameter scaled by a power of two to the largest side of
    the box around the feasible set (:func:`parameter_scales`) and each variable to a unit curvature of the
    cost (:func:`lgcf.mpqp.problem.variable_scales`), the regions mapped back (``stats["parameter_scales"]``,
    ``stats["variable_scales"]``), and decides to the data's precision: a constraint row that cancels to the
    data's rounding counts as zero (:func:`lgcf.mpqp.exact.cancelled`), active rows dependent to it violate
    LICQ, a step across a facet that leaves the feasible set is cut to the feasible set's extent beyond it,
    and an incomplete solve is repeated with the length scale REFINE times smaller each time while the
    containment tolerance stays above RESOLUTION of the largest |theta| (a feasible set far wider than its
    critical regions, regions 1e3 wide in a box 1e12 wide, is then solved or reported incomplete). The
    explicit-MPC laws are built without it: their golden runs pin their regions, and the preview laws have
    regions cut by such rows.
    """
    problem, closed = bounded(problem)
    original, D, T = problem, np.ones(problem.n_theta), np.ones(problem.n_z)
    if strict:
        D, T = parameter_scales(*feasible_scale(problem)[1:]), variable_scales(problem.H)
        problem = _in_units(problem, D, T)
    extent = feasible_scale(problem)
    magnitude = float(np.max(np.abs(np.r_[extent[1], extent[2]])))
    solve_s, level = 0.0, 0
    while True:
        ex = Explorer(problem, r_min_rel, step_rel, seed, progress, extent, level, strict)
        t0 = time.perf_counter()
        ex.run()
        figures = coverage(ex)
        solve_s += time.perf_counter() - t0
        complete = (ex.unresolved == 0 and figures["sampled_uncovered"] == 0 and figures["sampled_feasible"] > 0
                    and figures["facets_without_neighbor"] == 0 and figures["boundary_uncovered"] == 0)
        if complete or not strict or TOL_REL * ex.scale / REFINE < RESOLUTION * magnitude:
            break
        level += 1
    stats = {"n_qp": ex.n_qp, "facet_points": ex.n_pieces, "unresolved_facets": ex.unresolved, **figures,
             "complete": complete, "length_scale": ex.scale,
             "refinements": level, "thin_pieces": ex.n_thin, "facets_across_gaps": ex.n_gap, "max_gap": ex.max_gap,
             **({"parameter_scales": D.tolist(), "variable_scales": T.tolist()} if strict else {}),
             **({"closed_bounds": closed} if closed else {})}
    rescaled = np.any(D != 1.0) or np.any(T != 1.0)
    regions = [_in_problem_units(R, D, T) for R in ex.regions] if rescaled else ex.regions
    return Partition(original, regions, solve_s, stats)
