"""Explicit MPC position controller: the mpQP of lgcf.position.formulation solved offline, evaluated by
tree point location and the region's affine law (Sec. 3; Tondel et al. 2003).

Builds are cached on disk as ``empc-<key>.npz`` (see :class:`lgcf.mpqp.ExplicitLaw`) in
``$LGCF_CACHE_DIR`` or ``~/.cache/lgcf``, where ``key`` hashes the QP matrices, the formulation version and
the solver settings, so a second ``make_controller("empc", ...)`` loads instead of solving.
"""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path

import numpy as np

from ..errors import LgcfError
from ..fileio import check_writable_target
from ..jit import kernel
from ..mpqp.law import DEFAULT_TOL, ExplicitLaw, evaluate_law_arrays, law_from_partition
from ..mpqp.solver import solve_mpqp
from ..params import AxisParams
from .feasibility import FS_REGION, GuardedController, feasibility_state, guarded_command
from .formulation import Formulation, axis_formulation

SOLVER_VERSION = 3


def cache_dir() -> Path:
    """``$LGCF_CACHE_DIR`` if set, else ``~/.cache/lgcf``."""
    return Path(os.environ.get("LGCF_CACHE_DIR") or Path.home() / ".cache" / "lgcf")


def law_file(formulation: Formulation) -> Path:
    """Where the explicit law of ``formulation`` is cached: its key and the solver version in the name."""
    return cache_dir() / f"empc-{formulation.key}-s{SOLVER_VERSION}.npz"


def build_law(formulation: Formulation, progress=None) -> ExplicitLaw:
    """Solve the mpQP and flatten it (no cache); ``meta['build_s']`` is the wall time of both steps."""
    t0 = time.perf_counter()
    partition = solve_mpqp(formulation.problem, progress=progress)
    law = law_from_partition(partition, {"key": formulation.key, "options": formulation.options})
    law.meta["build_s"] = time.perf_counter() - t0
    law.meta["tree_depth"] = law.tree_depth
    return law


def explicit_law(formulation: Formulation, use_cache: bool = True) -> ExplicitLaw:
    """The explicit law of ``formulation``, from the cache when a build with the same key exists. A cache
    entry that is not that law, whole and unchanged (:meth:`ExplicitLaw.load` checks every array and the
    content digest), is rebuilt and overwritten, with one note saying why (logger ``lgcf``); an entry that is
    not a regular file (a folder, a FIFO, a link to a device) is refused before it is opened, as every output."""
    path = law_file(formulation)
    if use_cache:
        check_writable_target(path, "cached explicit law")
    if use_cache and path.exists():
        try:
            law = ExplicitLaw.load(path)
            if law.meta.get("key") != formulation.key:
                raise LgcfError(f"{path}: holds the law of another formulation (key {law.meta.get('key')!r})")
            law.meta["cached"] = True
            return law
        except LgcfError as exc:
            logging.getLogger("lgcf").warning(f"{exc}; rebuilding this cached explicit law")
    law = build_law(formulation)
    if use_cache:
        path.parent.mkdir(parents=True, exist_ok=True)
        law.save(path)
    law.meta["cached"] = False
    return law


# parameters = [Ts (s), a_max (m/s^2), point-location tolerance]; state: the counts of .feasibility
EM_TS, EM_AMAX, EM_TOL = range(3)


@kernel(error_model="numpy")
def explicit_mpc_step(parameters, state, law, position_m, speed_prev_mps, reference):
    """v(k) = v(k-1) + u0 Ts with u0 the first move of the region holding theta = [X_u, v(k-1), X_ref]
    (Eq. 27, tree point location); the safe law outside the feasible set (:func:`guarded_command`)."""
    theta = np.array([position_m, speed_prev_mps, reference[0]])
    u, region = evaluate_law_arrays(theta, law, parameters[EM_TOL])
    return guarded_command(state, u, region, speed_prev_mps, parameters[EM_AMAX], parameters[EM_TS])


class ExplicitMPC(GuardedController):
    """Same interface and first moves as :class:`lgcf.position.mpc.OnlineMPC`, from the stored law."""

    step_kernel = staticmethod(explicit_mpc_step)
    feasibility_label = "explicit law"

    def __init__(self, axis: AxisParams, Ts: float, formulation: Formulation, law: ExplicitLaw | None = None,
                 tol: float = DEFAULT_TOL):
        self.formulation = formulation
        self.law = law if law is not None else explicit_law(formulation)
        self.tol = tol
        super().__init__(axis, Ts, np.array([Ts, axis.accel_limit_mps2, tol]), feasibility_state(),
                         self.law.kernel_args())

    @property
    def last_region(self) -> int:
        """Region of the last step (-1: outside the feasible set, or no step yet)."""
        return int(self.state[FS_REGION])

    def first_move(self, position_m: float, speed_prev_mps: float, reference_m: float) -> float:
        """u0 in m/s^2; raises LgcfError outside the feasible set (never the nearest region's law)."""
        u, r = self.law.evaluate([position_m, speed_prev_mps, reference_m], self.tol)
        if r < 0:
            raise LgcfError(f"explicit MPC: theta = [{position_m}, {speed_prev_mps}, {reference_m}] is outside "
                            "the feasible set of the explicit law")
        return u


def make_explicit_mpc(params, axis: str) -> ExplicitMPC:
    """Registry factory: explicit MPC of axis ``crane`` or ``trolley`` (cached build)."""
    return ExplicitMPC(params.axis(axis), params.position_loop.Ts, axis_formulation(params, axis))


def verify_law(formulation: Formulation, law: ExplicitLaw, samples: int, seed: int, tol: float = DEFAULT_TOL) -> dict:
    """Compare explicit and online (daqp) first moves at ``samples`` random parameters.

    Half are uniform in the parameter box; the other half have a uniform position and speed and a
    tracking error X_ref - X_u drawn from N(0, (5 cm)^2), where the unsaturated regions lie.

    Returns ``max_abs_error`` (m/s^2, over parameters where the QP is feasible and the law answers),
    ``uncovered_feasible`` (QP feasible, law says outside), ``answered_infeasible`` (QP infeasible, law
    answers: only possible within ``tol`` of the feasible set's boundary) and ``infeasible_fraction``.
    """
    from ..mpqp.problem import QPSolver

    p = formulation.problem
    rng = np.random.default_rng(seed)
    thetas = rng.uniform(p.theta_min, p.theta_max, size=(samples, p.n_theta))
    near = slice(samples // 2, samples)
    thetas[near, 2] = np.clip(thetas[near, 0] + rng.normal(0.0, 0.05, samples - samples // 2),
                              p.theta_min[2], p.theta_max[2])
    u_law, region = law.evaluate_many(thetas, tol)
    qp = QPSolver(p)
    err, uncovered, answered, infeasible = 0.0, 0, 0, 0
    for theta, u, r in zip(thetas, u_law, region, strict=True):
        sol = qp.solve(theta)
        if sol is None:
            infeasible += 1
            answered += int(r >= 0)
        elif r < 0:
            uncovered += 1
        else:
            err = max(err, abs(float(sol[0][0]) - float(u)))
    return {"samples": samples, "seed": seed, "max_abs_error": err, "uncovered_feasible": uncovered,
            "answered_infeasible": answered, "infeasible_fraction": infeasible / samples,
            "n_regions": law.n_regions}
