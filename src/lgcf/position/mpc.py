"""Online MPC position controller: the QP of Eq. 23 (lgcf.position.formulation) solved by daqp every step."""

from __future__ import annotations

import numpy as np

from ..errors import LgcfError
from ..mpqp.problem import QPSolver
from ..params import AxisParams
from .base import PositionController
from .formulation import Formulation


class OnlineMPC(PositionController):
    """v(k) = v(k-1) + u0 Ts with u0 the first move of the QP at theta = [X_u, v(k-1), X_ref] (Eq. 13-14)."""

    def __init__(self, axis: AxisParams, Ts: float, formulation: Formulation):
        super().__init__(axis, Ts)
        self.formulation = formulation
        self.solver = QPSolver(formulation.problem)

    def reset(self) -> None:
        """Stateless: the QP depends only on theta."""

    def first_move(self, position_m: float, speed_prev_mps: float, reference_m: float) -> float:
        """u0 in m/s^2; raises LgcfError if the QP is infeasible at this parameter."""
        sol = self.solver.solve(np.array([position_m, speed_prev_mps, reference_m]))
        if sol is None:
            raise LgcfError(f"online MPC: QP infeasible at theta = [{position_m}, {speed_prev_mps}, {reference_m}]")
        return float(sol[0][0])

    def step(self, position_m: float, speed_prev_mps: float, reference_m: float) -> float:
        return speed_prev_mps + self.first_move(position_m, speed_prev_mps, reference_m) * self.Ts


def make_online_mpc(params, axis: str) -> OnlineMPC:
    """Registry factory: online MPC of axis ``crane`` or ``trolley``."""
    from .formulation import axis_formulation

    return OnlineMPC(params.axis(axis), params.position_loop.Ts, axis_formulation(params, axis))
