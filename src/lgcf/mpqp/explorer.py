"""The exploration of an mpQP's parameter space into critical regions (Eq. 25-30), one pass of
:func:`lgcf.mpqp.solver.solve_mpqp`.

Algorithm (chosen over enumerating active sets because every step costs one daqp solve instead of an LP
per candidate set; docs/empc.md gives both costs):

1. Solve the QP at an interior feasible parameter and read off its optimal active set.
2. The critical region of an active set a (Eq. 26-30): lambda_a(theta) >= 0 and the inactive constraints
   hold at z(theta); both affine in theta. Rows are normalised, duplicates and redundant rows removed
   (qhull), and the region is kept only if its Chebyshev ball has radius >= ``r_min`` (lower-dimensional
   regions are dropped).
3. For each facet, step a little past a point of the facet and take the stored region that contains the
   point, else solve the QP there and take (or build) the region that contains it. If that neighbour
   does not cover the whole facet (non-facet-to-facet partitions), the uncovered pieces of the facet are
   split off and explored in turn, so the partition is complete. An infeasible step point means the facet
   lies on the boundary of the feasible set, which is convex, so the whole facet does (a strict solve first
   asks an LP how far the feasible set goes on beyond the point, and steps half as far). A facet of a region
   found across another region's facet is skipped when it lies inside that region (it is covered from
   the other side already).

Degeneracy: the active set at a point is the set of strongly active constraints (lambda > tol); if
that fails (LICQ violated or the region does not contain the point), the candidates with zero slack
are tried, then every linearly independent set between the two, largest first.
"""

from __future__ import annotations

import time
from itertools import combinations

import numpy as np
from scipy.optimize import linprog

from ..errors import LgcfError
from ..limits import mpqp_max_regions, mpqp_max_seconds
from . import exact
from .geometry import chebyshev, dedupe, dependent, hyperplane_basis, irredundant, mul, normalize
from .partition import ROW_BOX, ROW_INACTIVE, ROW_MULTIPLIER, Region, stacked_rows
from .problem import MPQP, QPSolver, feasible_ray, feasible_scale

TOL_REL = 1e-10  # the containment tolerance, times the length scale
REFINE = 10.0  # a solve found incomplete is repeated with every length this much finer
RESOLUTION = 2.0 ** -48  # ... while the containment tolerance stays above this of the largest |theta| (3.6e-15)
DEPENDENT_TOL = 2.0 ** -exact.CANCEL_BITS  # active rows this close to dependent violate LICQ (the data's rounding)


class _Candidates:
    """The candidate active sets of one (strong, zero-slack) pattern, walked lazily in the order of
    :meth:`Explorer._choices`: ``keys`` are those seen so far with a full-dimensional region."""

    def __init__(self, choices):
        self.choices, self.keys, self.seen, self._stack = choices, [], set(), None

    def more(self, built):
        """The next key with a full-dimensional region (``built(key)``), appended to ``keys``; None at the end."""
        for key in self.choices:
            if key not in self.seen:
                self.seen.add(key)
                if built(key) is not None:
                    self.keys.append(key)
                    self._stack = None
                    return key
        return None

    def stacked(self, cache):
        """The rows of the regions of ``keys``, stacked as by :func:`_stacked`."""
        if self._stack is None:
            self._stack = stacked_rows([cache[key] for key in self.keys])
        return self._stack


class Explorer:
    """One exploration (the module's algorithm) of ``p``: :meth:`run` fills ``regions``; ``scale`` is its length
    scale and ``tol`` its containment tolerance; ``n_qp``, ``n_pieces``, ``unresolved``, ``n_thin``, ``n_gap``,
    ``max_gap`` its statistics; :meth:`search`, :meth:`feasible`, :meth:`sample`, :meth:`boundary_facets` and
    :meth:`facets_without_neighbor` what its completeness check reads."""

    def __init__(self, problem: MPQP, r_min_rel: float, step_rel: float, seed: int, progress=None,
                 extent=None, level: int = 0, strict: bool = False):
        self.p = problem
        self.qp = QPSolver(problem)
        self._check_qp = QPSolver(problem, scale_variables=True)  # the completeness check's, in its own units
        scale, self.feasible_lo, self.feasible_hi = extent or feasible_scale(problem)
        self.strict = strict
        self.scale = scale * REFINE ** -level
        self.r_min = r_min_rel * self.scale
        self.step = step_rel * self.scale
        self.tol = TOL_REL * self.scale
        self.exact = exact.integers((problem.H, problem.F, problem.A, problem.b, problem.S, problem.c))
        self.eq = frozenset(problem.equality_indices)
        d = problem.n_theta
        self.box_G = np.r_[np.eye(d), -np.eye(d)]
        self.box_g = np.r_[problem.theta_max, -problem.theta_min]
        self.regions: list[Region] = []
        self.by_active: dict = {}
        self.cache: dict = {}
        self.options: dict = {}
        self.rng = np.random.default_rng(seed)
        self.n_qp = 0
        self.covered: dict = {}  # region index -> {row: neighbours}: facets known to be covered from the other side
        self._stack = None
        self.progress = progress

    # -- one critical region (Eq. 26-30) --
    def region(self, active) -> Region | None:
        """The critical region of the active set ``active``: the KKT system solved exactly
        (:mod:`lgcf.mpqp.exact`), None if its rows are linearly dependent or the region is thinner than r_min."""
        p, act = self.p, [int(a) for a in active]
        if not self.eq <= set(act):
            return None  # the equalities are always active
        nz, d, k = p.n_z, p.n_theta, len(act)
        if self.strict and k and dependent(p.A[act], DEPENDENT_TOL):
            return None  # LICQ fails (to the data's rounding)
        H, F, A, b, S, c = self.exact
        K = [H[i] + [A[a][i] for a in act] for i in range(nz)] + [A[a] + [0] * k for a in act]
        R = [[-F[j][i] for j in range(d)] + [-c[i]] for i in range(nz)] + [S[a] + [b[a]] for a in act]
        sol = exact.solve(K, R)
        if sol is None:
            return None
        Y, D = sol
        sign = 1 if D > 0 else -1
        zY = Y[:nz]
        inact = [i for i in range(p.A.shape[0]) if i not in set(act)]
        rows, rhs, signed = [], [], [a for a in act if a not in self.eq]
        for a, y in zip(act, Y[nz:], strict=True):  # lambda_a(theta) >= 0 (an equality's multiplier is free)
            if a not in self.eq:
                rows.append([-sign * x for x in y[:d]])
                rhs.append(sign * y[d])
        for i in inact:  # A_i z(theta) <= b_i + S_i theta
            if self.strict:
                row, c0 = exact.cancelled([[A[i][c] * zY[c][j] for c in range(nz)] + [-D * S[i][j]] for j in range(d)],
                                          [A[i][c] * zY[c][d] for c in range(nz)] + [-D * b[i]])
            else:
                Az = [sum(A[i][c] * zY[c][j] for c in range(nz)) for j in range(d + 1)]
                row, c0 = [Az[j] - D * S[i][j] for j in range(d)], Az[d] - D * b[i]
            rows.append([sign * x for x in row])
            rhs.append(-sign * c0)
        Gx, gx = exact.unit_rows(rows, rhs)
        if np.any((np.abs(Gx).max(axis=1, initial=0.0) == 0.0) & (gx < 0.0)):
            return None  # 0 <= negative
        G = np.concatenate((self.box_G, Gx))
        g = np.concatenate((self.box_g, gx))
        origin = np.empty((len(g), 2), dtype=np.int64)
        origin[:2 * d, 0], origin[:2 * d, 1] = ROW_BOX, np.tile(np.arange(d), 2)
        k = len(signed)
        origin[2 * d:2 * d + k, 0], origin[2 * d:2 * d + k, 1] = ROW_MULTIPLIER, signed
        origin[2 * d + k:, 0], origin[2 * d + k:, 1] = ROW_INACTIVE, inact
        keep = np.abs(G).max(axis=1) > 0.0
        G, g, origin = G[keep], g[keep], origin[keep]
        first = dedupe(G, g, 1e-10)
        G, g, origin = G[first], g[first], origin[first]
        center, radius = chebyshev(G, g, self.scale)
        if center is None or radius < self.r_min:
            return None
        rows, verts = irredundant(G, g, center, self.tol)
        ratio = np.frompyfunc(lambda x: x / D, 1, 1)
        z = ratio(np.array(Y, dtype=object)).astype(float)
        return Region(tuple(act), G[rows], g[rows], origin[rows], z[:nz, :d], z[:nz, d], z[nz:, :d], z[nz:, d],
                      center, radius, verts)

    def built(self, key: tuple) -> Region | None:
        """:meth:`region` of the active set ``key`` (sorted tuple), built once (degenerate points try the same
        sets often)."""
        if key not in self.cache:
            self.cache[key] = self.region(key)
        return self.cache[key]

    # -- the region that holds a parameter --
    def region_at(self, theta):
        """(region index or None if infeasible); builds and stores a new region when needed."""
        p = self.p
        self.n_qp += 1
        sol = self.qp.solve(theta)
        if sol is None:
            return None
        z, lam = sol
        rhs = p.b + mul(p.S, theta)
        cand = np.flatnonzero(rhs - mul(p.A, z) <= 1e-9 * (1.0 + np.abs(rhs)))
        strong = np.flatnonzero(lam > 1e-9 * max(1.0, float(np.max(np.abs(lam), initial=0.0))))
        strong = np.union1d(np.intersect1d(strong, cand), self.p.equality_indices).astype(int)
        key = tuple(strong.tolist())
        if key in self.by_active and self.regions[self.by_active[key]].contains(theta, self.tol):
            return self.by_active[key]
        i = self.search(theta)
        if i >= 0:
            return i
        # the first candidate in the order of _choices whose region holds theta; stored ones do not (search)
        entry = self._candidates(strong, cand)
        keys = entry.keys
        if keys:
            G, g, starts = entry.stacked(self.cache)
            for m in np.flatnonzero(np.maximum.reduceat(mul(G, theta) - g, starts) <= self.tol):
                if keys[m] not in self.by_active:
                    return self._store(keys[m])
        while (key := entry.more(self.built)) is not None:
            if key not in self.by_active and self.cache[key].contains(theta, self.tol):
                return self._store(key)
        return -2  # feasible, but only lower-dimensional regions hold it

    def _store(self, key: tuple) -> int:
        self.regions.append(self.cache[key])
        self.by_active[key] = len(self.regions) - 1
        return len(self.regions) - 1

    def _candidates(self, strong, cand) -> _Candidates:
        pattern = (tuple(strong.tolist()), tuple(cand.tolist()))
        if pattern not in self.options:
            self.options[pattern] = _Candidates(self._choices(strong, cand))
        return self.options[pattern]

    def search(self, theta, tol: float | None = None) -> int:
        """First stored region containing theta to ``tol`` (default ``self.tol``; one vectorised pass over all
        their rows), or -1."""
        if not self.regions:
            return -1
        if self._stack is None or self._stack[3] != len(self.regions):
            self._stack = (*stacked_rows(self.regions), len(self.regions))
        G, g, starts, _ = self._stack
        inside = np.maximum.reduceat(mul(G, theta) - g, starts) <= (self.tol if tol is None else tol)
        hit = np.flatnonzero(inside)
        return int(hit[0]) if len(hit) else -1

    def _choices(self, strong, cand):
        """Candidate active sets (sorted tuples) at a degenerate point: the strongly active set, all zero-slack
        constraints, the strong set extended by zero-slack ones, then any other subset of them; only sets of
        at most n_z constraints (more cannot be linearly independent), largest first."""
        strong, cand = tuple(strong.tolist()), tuple(cand.tolist())
        yield strong
        if len(cand) == len(strong):
            return
        nz = self.p.n_z
        if len(cand) <= nz:
            yield cand
        strong_set = set(strong)
        extra = tuple(i for i in cand if i not in strong_set)
        for k in range(min(len(extra) - 1, nz - len(strong)), 0, -1):
            for sub in combinations(extra, k):
                yield tuple(sorted(strong + sub))
        for k in range(min(len(cand), nz), -1, -1):
            for sub in combinations(cand, k):
                if not strong_set <= set(sub):
                    yield sub

    # -- exploration --
    def start_point(self):
        p = self.p
        mid = 0.5 * (p.theta_min + p.theta_max)
        if self.qp.solve(mid) is not None:
            return mid
        # Chebyshev centre of {(z, theta): A z - S theta <= b, box}, projected on theta
        # (the equalities held exactly: the centre of the largest ball inside the inequalities, on them)
        nz = p.n_z
        M = np.r_[np.c_[p.A, -p.S], np.c_[np.zeros((len(self.box_g), nz)), self.box_G]]
        h = np.r_[p.b, self.box_g]
        ineq = np.ones(len(h), dtype=bool)
        ineq[list(self.eq)] = False
        n = np.linalg.norm(M, axis=1)
        n = np.where(n > 0.0, n, 1.0)
        cost = np.zeros(M.shape[1] + 1)
        cost[-1] = -1.0
        res = linprog(cost, A_ub=np.c_[M[ineq] / n[ineq, None], np.ones(ineq.sum())], b_ub=h[ineq] / n[ineq],
                      A_eq=np.c_[M[~ineq], np.zeros((~ineq).sum())] if self.eq else None,
                      b_eq=h[~ineq] if self.eq else None,
                      bounds=[(None, None)] * M.shape[1] + [(None, self.scale)], method="highs")
        if res.status != 0 or res.x[-1] <= 0.0:
            raise LgcfError("mpQP: the QP is infeasible for every theta in [theta_min, theta_max]")
        return res.x[nz:-1]

    def neighbor(self, ri, c, normal):
        """Region across a facet of region ri at its point c (outward unit normal).

        Index of the neighbour, -1 if the parameter just across is infeasible, None if unresolved. The step
        starts at ``step`` and shrinks (down to 10 tol) while it jumps over a region thinner than itself.
        """
        step, ray = self.step, not self.strict
        while step >= 10 * self.tol:
            theta = c + step * normal
            if np.all(theta <= self.p.theta_max) and np.all(theta >= self.p.theta_min):
                i = self.search(theta)
                if i < 0 or i == ri or not self.regions[i].contains(c, 10 * self.tol):
                    i = self.region_at(theta)
                if i is None and not ray:  # a strict solve asks how far the feasible set goes beyond c
                    ray, step = True, 0.5 * feasible_ray(self.p, c, normal, step)
                    continue
                if i is None:
                    return -1
                if i >= 0 and i != ri and self.regions[i].contains(c, 10 * self.tol):
                    return i
            step *= 0.1
        theta = c + self.step * normal
        if np.all(theta <= self.p.theta_max) and np.all(theta >= self.p.theta_min):
            return self.nearest_region(ri, c, theta)
        return None

    def nearest_region(self, ri, c, theta):
        """Fallback of :meth:`neighbor` where nearly parallel active rows make the KKT system ill-conditioned
        (the hard position limits of all predicted states at a travel end at rest): the critical regions'
        rows are then accurate only to about 1e-9 of the box, so no region may contain theta to ``tol``.
        Among the stored regions other than ri and the regions of the active sets with slack below 1e-7,
        returns the one nearest to both c and theta if within one step of both (else None; counted in
        ``n_gap``)."""
        p = self.p
        self.n_qp += 1
        sol = self.qp.solve(theta)
        if sol is None:
            return -1
        z, lam = sol
        rhs = p.b + mul(p.S, theta)
        cand = np.flatnonzero(rhs - mul(p.A, z) <= 1e-7 * (1.0 + np.abs(rhs)))
        strong = np.intersect1d(np.flatnonzero(lam > 1e-9 * max(1.0, float(np.max(lam, initial=0.0)))), cand)
        strong = np.union1d(strong, self.p.equality_indices).astype(int)
        self.search(theta)  # brings the stacked rows up to date
        G, g, starts, _ = self._stack
        stored = np.maximum(np.maximum.reduceat(mul(G, theta) - g, starts), np.maximum.reduceat(mul(G, c) - g, starts))
        gap = {i: float(x) for i, x in enumerate(stored) if i != ri}
        entry = self._candidates(strong, cand)
        while entry.more(self.built) is not None:
            pass
        keys = entry.keys
        if keys:
            KG, Kg, Kstarts = entry.stacked(self.cache)
            built = np.maximum(np.maximum.reduceat(mul(KG, theta) - Kg, Kstarts),
                               np.maximum.reduceat(mul(KG, c) - Kg, Kstarts))
            gap.update((key, float(x)) for key, x in zip(keys, built, strict=True) if key not in self.by_active)
        best = min(gap, key=gap.get) if gap else None
        if best is None or gap[best] > self.step:
            return None
        self.n_gap += 1
        self.max_gap = max(self.max_gap, float(gap[best]))
        if isinstance(best, tuple):  # a region not stored yet: only the one taken is stored
            return self._store(best)
        return best

    def cover_facet(self, ri: int, j: int):
        """Find every region across facet j of region ri; record them in the region's neighbor list.

        The facet is explored piece by piece, each piece a polytope in the facet's hyperplane given by its
        own rows: the first is the whole facet (stepped across at the mean of its vertices); when the region
        found across does not cover a piece, the parts of the piece outside it (one reversed row of the
        neighbour each, among the rows the piece's own vertices violate) become new pieces. Pieces thinner
        than ``r_min`` are lower-dimensional and dropped.
        """
        R, d = self.regions[ri], self.p.n_theta
        n, c0 = R.G[j], R.g[j]
        origin = c0 * n
        U = hyperplane_basis(n)
        verts = R.vertices[np.abs(mul(R.vertices, n) - c0) <= 1e-7 * self.scale]
        others = np.flatnonzero(np.arange(len(R.g)) != j)
        # the piece's rows in the hyperplane's coordinates y (theta = origin + U y); the box leaves room for
        # the step across
        PG = np.vstack((R.G[others], self.box_G))
        Pg = np.concatenate((R.g[others], self.box_g - self.step * mul(self.box_G, n)))
        pieces = [(mul(PG, U), Pg - mul(PG, origin), ())]
        point = None
        if len(verts) >= d:
            point = verts.mean(axis=0)
            point -= (mul(n, point) - c0) * n
        found = []
        for _ in range(500):
            if not pieces:
                break
            Gy, gy, cut_by = pieces.pop()
            norm = normalize(Gy, gy, 1e-12)
            if norm is None:
                continue
            Gy, gy, _ = norm
            first = point is not None
            if first:  # the whole facet: its vertices are known, their mean is usually fine
                c, V, point = point, verts, None
            elif d == 1:
                c, V = origin, origin[None, :]
            else:
                cy, radius = chebyshev(Gy, gy, self.scale)
                if cy is None or radius < self.r_min:
                    continue
                rows, vy = irredundant(Gy, gy, cy, self.tol)
                Gy, gy = Gy[rows], gy[rows]
                c, V = origin + mul(U, cy), origin + mul(vy, U.T)
            self.n_pieces += 1
            k = self.neighbor(ri, c, n)
            if k is None and first:
                pieces.append((Gy, gy, cut_by))
                continue
            for v in V if k is None else ():  # c on a lower-dimensional intersection: other points
                k = self.neighbor(ri, 0.5 * (c + v), n)
                if k is not None:
                    break
            if k is None:
                self.unresolved += 1
                continue
            if k in cut_by:
                self.n_thin += 1
                continue
            if k not in found:
                found.append(k)
                if k > ri:
                    self.cover_back(ri, j, k)
            if k == -1:
                break
            N = self.regions[k]
            NGy, Ngy = mul(N.G, U), N.g - mul(N.G, origin)
            for m in np.flatnonzero(np.any(mul(V, N.G.T) > N.g + self.r_min, axis=0)):
                pieces.append((np.vstack((Gy, -NGy[m])), np.append(gy, -Ngy[m]), cut_by + (k,)))
                Gy, gy = np.vstack((Gy, NGy[m])), np.append(gy, Ngy[m])
        R.neighbors[j] = found

    def cover_back(self, ri: int, j: int, k: int):
        """Record each facet of region k opposite facet j of region ri (normals antiparallel to 1e-6) as
        covered by ri alone when all its vertices lie in ri (to ``r_min``, the criterion of
        :meth:`cover_facet`), so that k's exploration skips it."""
        R, N = self.regions[ri], self.regions[k]
        covered = self.covered.setdefault(k, {})
        for m in np.flatnonzero(mul(N.G, R.G[j]) < -1.0 + 1e-6):
            verts = N.vertices[np.abs(mul(N.vertices, N.G[m]) - N.g[m]) <= 1e-7 * self.scale]
            if len(verts) >= self.p.n_theta and np.all(mul(verts, R.G.T) <= R.g + self.r_min):
                covered.setdefault(int(m), [ri])

    # -- what the completeness check reads (lgcf.mpqp.solver.coverage) --
    def boundary_facets(self) -> list:
        """(region, row) of every facet explored with the feasible set's outside across it."""
        return [(R, j) for R in self.regions for j, found in enumerate(R.neighbors) if -1 in found]

    def facets_without_neighbor(self) -> int:
        """Facets explored (not the box's) with nothing found across, not even the outside."""
        return sum(1 for R in self.regions for j in range(len(R.g)) if R.origin[j, 0] != ROW_BOX and not R.neighbors[j])

    def feasible(self, theta) -> bool:
        """Whether the QP at ``theta`` has a solution (daqp, the variables scaled to a unit curvature of the cost
        whatever the exploration's scaling: a solve without ``strict`` of a cost of curvature 3e14, where
        daqp unscaled finds feasible QPs infeasible, is then found incomplete instead of complete)."""
        return self._check_qp.solve(theta) is not None

    def sample(self, n: int) -> np.ndarray:
        """``n`` parameters uniform in the box around the feasible set (the exploration's random stream)."""
        return self.rng.uniform(self.feasible_lo, self.feasible_hi, (n, self.p.n_theta))

    def run(self):
        t0 = time.perf_counter()
        self.unresolved = 0
        self.n_pieces = 0
        self.n_thin = 0
        self.n_gap, self.max_gap = 0, 0.0
        i = self.region_at(self.start_point())
        if i is None or i < 0:
            theta = self.start_point() + self.r_min * self.rng.standard_normal(self.p.n_theta)
            i = self.region_at(theta)
            if i is None or i < 0:
                raise LgcfError("mpQP: no full-dimensional critical region at the start point")
        done = 0
        max_regions, max_s = mpqp_max_regions(), mpqp_max_seconds()
        while done < len(self.regions):
            if len(self.regions) > max_regions:
                raise LgcfError(f"mpQP solve stopped: more than {max_regions} critical regions (set "
                                "LGCF_MPQP_MAX_REGIONS=<count> to allow more)")
            if time.perf_counter() - t0 > max_s:
                raise LgcfError(f"mpQP solve stopped after {max_s:g} s with {len(self.regions)} regions found "
                                "(set LGCF_MPQP_MAX_SECONDS=<s> to allow longer)")
            if self.progress is not None:
                self.progress(done, len(self.regions))
            R = self.regions[done]
            R.neighbors = [[] for _ in range(len(R.g))]
            covered = self.covered.pop(done, {})
            for j in range(len(R.g)):
                if j in covered:
                    R.neighbors[j] = covered[j]
                elif R.origin[j, 0] != ROW_BOX:
                    self.cover_facet(done, j)
            done += 1
        return time.perf_counter() - t0
