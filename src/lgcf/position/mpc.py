"""Online MPC position controller: the QP of Eq. 23 (lgcf.position.formulation) solved by daqp every step."""

from __future__ import annotations

import numpy as np

from ..mpqp.problem import QPSolver
from ..params import AxisParams
from .base import step_inputs
from .feasibility import GuardedController, feasibility_state, guarded_command
from .formulation import Formulation, axis_formulation


class OnlineMPC(GuardedController):
    """v(k) = v(k-1) + u0 Ts with u0 the first move of the QP at theta = [X_u, v(k-1), X_ref] (Eq. 13-14);
    where the QP is infeasible, the safe law of :mod:`lgcf.position.feasibility`. Python only (daqp)."""

    feasibility_label = "online QP"

    def __init__(self, axis: AxisParams, Ts: float, formulation: Formulation):
        self.formulation = formulation
        self.solver = QPSolver(formulation.problem)
        super().__init__(axis, Ts, np.array([Ts, axis.accel_limit_mps2]), feasibility_state())

    def command(self, position_m: float, speed_prev_mps: float, reference: np.ndarray) -> float:
        position_m, speed_prev_mps, reference = step_inputs(position_m, speed_prev_mps, reference, False)
        u, region = self.solver.first_move(np.array([position_m, speed_prev_mps, reference[0]]))
        return guarded_command(self.state, u, region, speed_prev_mps, self.axis.accel_limit_mps2, self.Ts)


def make_online_mpc(params, axis: str) -> OnlineMPC:
    """Registry factory: online MPC of axis ``crane`` or ``trolley``."""
    return OnlineMPC(params.axis(axis), params.position_loop.Ts, axis_formulation(params, axis))
