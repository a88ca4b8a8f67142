"""The multi-parametric QP and its file format (Eq. 23-24 in the form used by every mpQP tool).

    min_z 1/2 z'Hz + theta'F z + c'z   s.t.   A_i z <= b_i + S_i theta (i not in E),
                                             A_i z  = b_i + S_i theta (i in E),   theta_min <= theta <= theta_max.

Shapes: H (nz, nz) symmetric positive definite, F (d, nz), c (nz,), A (m, nz), b (m,), S (m, d), theta box
(d,); E the rows held with equality. The JSON file holds these keys (lists of lists / lists; ``c`` and
``equality_indices`` optional, default zero and none), so other tools can solve the same problem; any other
key is refused except the descriptive ``description``, ``options``, ``riccati`` and ``source``. A bound may be
open: -inf in theta_min, +inf in theta_max (``null`` in the file); :func:`bounded` closes it where the
constraints bound the feasible parameter set.
"""

from __future__ import annotations

from dataclasses import dataclass

import daqp
import numpy as np
from scipy.optimize import linprog

from ..errors import LgcfError
from ..fileio import atomic_write_text, json_text, read_json
from ..jit import kernel_array
from .geometry import mul

KEYS = ("H", "F", "A", "b", "S", "theta_min", "theta_max")
OPTIONAL = ("c", "equality_indices")
DESCRIPTIVE = ("description", "options", "riccati", "source")
VECTORS = ("b", "theta_min", "theta_max", "c")
_BIG = 1e30


@dataclass(frozen=True)
class MPQP:
    """A validated mpQP (see module docstring); arrays are float64 and C-contiguous."""

    H: np.ndarray
    F: np.ndarray
    A: np.ndarray
    b: np.ndarray
    S: np.ndarray
    theta_min: np.ndarray
    theta_max: np.ndarray
    c: np.ndarray | None = None
    equality_indices: tuple = ()

    def __post_init__(self):
        if self.c is None:
            object.__setattr__(self, "c", np.zeros(np.shape(self.H)[0]))
        for key in (*KEYS, "c"):
            value = np.ascontiguousarray(np.asarray(getattr(self, key), dtype=float))
            open_bound = {"theta_min": -np.inf, "theta_max": np.inf}.get(key)
            if not np.all(np.isfinite(value) | (value == open_bound)):
                raise LgcfError(f"{key}: every entry must be a finite number"
                                + (f" or {open_bound} (unbounded)" if open_bound is not None else ""))
            object.__setattr__(self, key, value)
        nz, d = self.H.shape[0], self.theta_min.shape[0] if self.theta_min.ndim == 1 else -1
        m = self.A.shape[0] if self.A.ndim == 2 else -1
        want = {"H": (nz, nz), "F": (d, nz), "A": (m, nz), "b": (m,), "S": (m, d), "theta_max": (d,), "c": (nz,)}
        for key, shape in want.items():
            if getattr(self, key).shape != shape or min(shape) < 1:
                raise LgcfError(f"{key}: shape {getattr(self, key).shape}, must be {shape} (nz={nz}, d={d}, m={m})")
        if not np.allclose(self.H, self.H.T, rtol=1e-10, atol=1e-12 * np.abs(self.H).max()):
            raise LgcfError("H: must be symmetric")
        try:
            np.linalg.cholesky(self.H)
        except np.linalg.LinAlgError:
            raise LgcfError("H: must be positive definite (a semi-definite cost, and an mpLP with H = 0, is not "
                            "supported: the solver needs a unique optimiser z(theta))") from None
        if np.any(self.theta_min >= self.theta_max):
            raise LgcfError("theta_min: every entry must be below theta_max")
        eq = self.equality_indices
        if (not isinstance(eq, list | tuple) or any(isinstance(i, bool) or not isinstance(i, int | np.integer)
                                                    for i in eq)
                or len(set(eq)) != len(eq) or any(not 0 <= i < m for i in eq)):
            raise LgcfError(f"equality_indices: must be distinct row indices of A in 0..{m - 1}")
        object.__setattr__(self, "equality_indices", tuple(sorted(int(i) for i in eq)))

    @property
    def n_z(self) -> int:
        return self.H.shape[0]

    @property
    def n_theta(self) -> int:
        return self.theta_min.shape[0]

    @property
    def open_bounds(self) -> list:
        """The open bounds, as the file names them (``theta_min[1]``, ...)."""
        return [f"{key}[{j}]" for key in ("theta_min", "theta_max")
                for j in np.flatnonzero(~np.isfinite(getattr(self, key)))]

    def to_dict(self) -> dict:
        out = {key: getattr(self, key).tolist() for key in KEYS}
        for key in ("theta_min", "theta_max"):  # an open bound is null (JSON has no infinity)
            out[key] = [x if np.isfinite(x) else None for x in out[key]]
        if np.any(self.c):
            out["c"] = self.c.tolist()
        if self.equality_indices:
            out["equality_indices"] = list(self.equality_indices)
        return out

    @classmethod
    def from_dict(cls, data) -> MPQP:
        """An MPQP from the file's object: every entry a JSON number (not a string, not true/false), the
        matrices lists of equally long rows."""
        if not isinstance(data, dict):
            raise LgcfError("mpQP file: must be a JSON object with keys " + ", ".join(KEYS))
        missing = [k for k in KEYS if k not in data]
        if missing:
            raise LgcfError(f"{missing[0]}: missing key (required: {', '.join(KEYS)})")
        unknown = [k for k in data if k not in (*KEYS, *OPTIONAL, *DESCRIPTIVE)]
        if unknown:
            raise LgcfError(f"{unknown[0]}: unknown key (allowed: {', '.join((*KEYS, *OPTIONAL, *DESCRIPTIVE))})")
        arrays = {k: _numbers(k, _closed(k, data[k]), 1 if k in VECTORS else 2) for k in (*KEYS, "c") if k in data}
        for key, value in (("theta_min", -np.inf), ("theta_max", np.inf)):
            if isinstance(data[key], list):
                arrays[key][[i for i, x in enumerate(data[key]) if x is None]] = value
        return cls(**arrays, equality_indices=data.get("equality_indices", ()))

    def save(self, path, extra: dict | None = None) -> None:
        """Write the JSON file atomically (:func:`lgcf.fileio.atomic_write_text`); ``extra`` adds descriptive keys."""
        atomic_write_text(path, json_text({**(extra or {}), **self.to_dict()}, indent=None))

    @classmethod
    def load(cls, path) -> MPQP:
        """The mpQP of a JSON file (:func:`lgcf.fileio.read_json`'s limits, then :meth:`from_dict`)."""
        return cls.from_dict(read_json(path, "mpQP file"))


def _closed(key: str, value):
    """``value`` with each ``null`` of a bound list (an open bound) as 0.0, for :func:`_numbers`."""
    if key in ("theta_min", "theta_max") and isinstance(value, list):
        return [0.0 if x is None else x for x in value]
    return value


def _numbers(key: str, value, ndim: int) -> np.ndarray:
    """``value`` as a float array of ``ndim`` dimensions: a list of numbers (``ndim`` 1) or a list of equally
    long lists of numbers (2); anything else is one LgcfError line naming the first bad entry."""
    rows = value if ndim == 2 else [value]
    if not isinstance(value, list) or (ndim == 2 and not all(isinstance(r, list) for r in rows)):
        raise LgcfError(f"mpQP file: entries must be numbers in nested lists ({key} must be a list of "
                        f"{'lists of numbers' if ndim == 2 else 'numbers'})")
    width = len(rows[0]) if rows else 0
    for i, row in enumerate(rows):
        if len(row) != width:
            raise LgcfError(f"mpQP file: entries must be numbers in nested lists ({key}: row {i} has "
                            f"{len(row)} entries, row 0 {len(rows[0])})")
        for j, x in enumerate(row):
            if isinstance(x, bool) or not isinstance(x, int | float):
                at = f"[{i}][{j}]" if ndim == 2 else f"[{j}]"
                raise LgcfError(f"mpQP file: entries must be numbers in nested lists ({key}{at} = {x!r})")
            if isinstance(x, int) and not -_BIG < x < _BIG:
                raise LgcfError(f"{key}: every entry must be a finite number")
    return np.array(value, dtype=float).reshape(len(value), width) if ndim == 2 else np.array(value, dtype=float)


def variable_scales(H: np.ndarray) -> np.ndarray:
    """Per variable the power of two T_i with T_i^2 H_ii in [1/2, 2): z = T y is exact in floats and the cost's
    curvature in y is about 1, which daqp's absolute tolerances need (at H = 3e14 it finds feasible QPs
    infeasible)."""
    return np.array([2.0 ** -int(np.round(0.5 * np.log2(h))) for h in np.diag(H)])


class QPSolver:
    """Solves the mpQP at one parameter with daqp: ``solve(theta) -> (z, lam) or None if infeasible``;
    ``scale_variables`` solves it in y = z / T (:func:`variable_scales`)."""

    def __init__(self, problem: MPQP, scale_variables: bool = False):
        self.p = problem
        self._T = variable_scales(problem.H) if scale_variables else np.ones(problem.n_z)
        self._H = self._T[:, None] * problem.H * self._T
        self._blower = np.full(problem.A.shape[0], -_BIG)
        # rows scaled to unit norm in z, so that daqp's primal tolerance means the same on every row (a
        # limit row on x_1 has coefficients Ts^2 / travel = 6e-7)
        A = problem.A * self._T
        norms = np.linalg.norm(A, axis=1)
        self._scale = np.where(norms > 0.0, norms, 1.0)
        self._A = A / self._scale[:, None]
        self._sense = np.zeros(problem.A.shape[0], dtype=np.int32)
        self._eq = np.asarray(problem.equality_indices, dtype=int)
        self._sense[self._eq] = 5  # daqp: active and immutable, i.e. an equality

    def solve(self, theta):
        """(z, multipliers) of the QP at ``theta``, or None where it is infeasible or ``theta`` is not finite (a
        theta of another shape is refused: daqp reads the arrays unchecked)."""
        p = self.p
        theta = kernel_array("theta", theta, (p.n_theta,), "any")
        if not np.isfinite(theta).all():
            return None
        f = (mul(p.F.T, theta) + p.c) * self._T
        bu = (p.b + mul(p.S, theta)) / self._scale
        bl = self._blower.copy()
        bl[self._eq] = bu[self._eq]
        y, _, flag, info = daqp.solve(self._H, f, self._A, bu, bl, self._sense.copy(), primal_tol=1e-12,
                                      dual_tol=1e-12)
        if flag != 1:
            return None
        return self._T * np.asarray(y), np.asarray(info["lam"]) / self._scale

    def first_move(self, theta) -> tuple[float, int]:
        """(z[0], 0) at theta, or (nan, -1) where the QP is infeasible: the convention of the explicit law's
        (u0, region)."""
        sol = self.solve(theta)
        return (float(sol[0][0]), 0) if sol is not None else (np.nan, -1)


def feasible_scale(p: MPQP):
    """(length, lo, hi): the box [lo, hi] around the feasible parameter set (one LP per bound over (z, theta))
    and the length all geometric tolerances are relative to, its largest side, or the parameter box's if that
    is not 2x larger (so a box far wider than the feasible set does not coarsen the tolerances, and the
    shipped laws keep the box's)."""
    box = float(np.max(p.theta_max - p.theta_min))
    nz, d = p.n_z, p.n_theta
    eq = np.zeros(len(p.b), dtype=bool)
    eq[list(p.equality_indices)] = True
    M = np.c_[p.A, -p.S]
    lo, hi = np.empty(d), np.empty(d)
    for j in range(d):
        for sense, out in ((1.0, lo), (-1.0, hi)):
            cost = np.zeros(nz + d)
            cost[nz + j] = sense
            res = linprog(cost, A_ub=M[~eq], b_ub=p.b[~eq], A_eq=M[eq] if eq.any() else None,
                          b_eq=p.b[eq] if eq.any() else None,
                          bounds=[(None, None)] * nz + list(zip(p.theta_min, p.theta_max, strict=True)),
                          method="highs")
            if res.status != 0:
                return box, p.theta_min, p.theta_max  # infeasible or unbounded in z: the start point reports it
            out[j] = res.x[nz + j]
    extent = float(np.max(hi - lo))
    return (extent if 0.0 < extent < 0.5 * box else box), lo, hi


def bounded(p: MPQP) -> tuple[MPQP, dict]:
    """(``p`` with each open bound closed, {bound: value}): an open bound becomes the feasible parameter set's
    extent on that side (one LP over (z, theta)), widened by a quarter of the set's side along it (of its
    largest side where it is flat), so no row of the box touches the feasible set and the partition covers all
    of it. One LgcfError line naming the bound where the constraints leave the set unbounded on that side."""
    if not p.open_bounds:
        return p, {}
    nz, d = p.n_z, p.n_theta
    eq = np.zeros(len(p.b), dtype=bool)
    eq[list(p.equality_indices)] = True
    M = np.c_[p.A, -p.S]
    box = [(lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None)
           for lo, hi in zip(p.theta_min, p.theta_max, strict=True)]
    extent = np.empty((2, d))  # the feasible set's lowest and highest theta_j
    for j in range(d):
        for side, key in enumerate(("theta_min", "theta_max")):
            cost = np.zeros(nz + d)
            cost[nz + j] = 1.0 if side == 0 else -1.0
            res = linprog(cost, A_ub=M[~eq], b_ub=p.b[~eq], A_eq=M[eq] if eq.any() else None,
                          b_eq=p.b[eq] if eq.any() else None, bounds=[(None, None)] * nz + box, method="highs")
            if res.status == 2:
                raise LgcfError("mpQP: the QP is infeasible for every theta in [theta_min, theta_max]")
            if res.status == 3:
                raise LgcfError(f"{key}[{j}]: null (unbounded), but the feasible parameter set is unbounded "
                                f"{('below', 'above')[side]} along theta[{j}] (the QP is feasible however "
                                f"{('low', 'high')[side]} theta[{j}] goes) and only a bounded one is partitioned: "
                                f"give a finite {key}[{j}]")
            if res.status != 0:
                raise LgcfError(f"{key}[{j}]: the feasible parameter set's extent along theta[{j}] could not be "
                                f"computed ({res.message}): give a finite {key}[{j}]")
            extent[side, j] = res.x[nz + j]
    sides = extent[1] - extent[0]
    top = float(np.max(sides))
    margin = 0.25 * np.where(sides > 0.0, sides, top if top > 0.0 else 1.0)
    theta_min = np.where(np.isfinite(p.theta_min), p.theta_min, extent[0] - margin)
    theta_max = np.where(np.isfinite(p.theta_max), p.theta_max, extent[1] + margin)
    closed = {f"{key}[{j}]": float(value[j]) for key, value, given in (("theta_min", theta_min, p.theta_min),
                                                                       ("theta_max", theta_max, p.theta_max))
              for j in np.flatnonzero(~np.isfinite(given))}
    return MPQP(p.H, p.F, p.A, p.b, p.S, theta_min, theta_max, p.c, p.equality_indices), closed


def feasible_ray(p: MPQP, theta: np.ndarray, direction: np.ndarray, t_max: float) -> float:
    """The largest t in [0, t_max] with theta + t direction feasible (inside the box, some z satisfying the
    constraints): one LP over (z, t) about theta, so its tolerances apply to the distance from theta, not to
    the magnitude of theta; 0 if theta itself is infeasible to the LP's tolerance."""
    nz = p.n_z
    for j in range(p.n_theta):  # the box along the ray
        if direction[j] > 0.0:
            t_max = min(t_max, (p.theta_max[j] - theta[j]) / direction[j])
        elif direction[j] < 0.0:
            t_max = min(t_max, (p.theta_min[j] - theta[j]) / direction[j])
    if not t_max > 0.0:
        return 0.0
    M = np.c_[p.A, -mul(p.S, direction)]
    norms = np.linalg.norm(M, axis=1)
    norms = np.where(norms > 0.0, norms, 1.0)
    M, h = M / norms[:, None], (p.b + mul(p.S, theta)) / norms
    eq = np.zeros(len(h), dtype=bool)
    eq[list(p.equality_indices)] = True
    cost = np.zeros(nz + 1)
    cost[-1] = -1.0
    res = linprog(cost, A_ub=M[~eq], b_ub=h[~eq], A_eq=M[eq] if eq.any() else None, b_eq=h[eq] if eq.any() else None,
                  bounds=[(None, None)] * nz + [(0.0, t_max)], method="highs",
                  options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10})
    return float(res.x[-1]) if res.status == 0 else 0.0
