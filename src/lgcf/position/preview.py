"""Preview MPC (beyond the paper): tracking the predicted rover trajectory instead of a held reference.

The rover estimator (:mod:`lgcf.estimation`) gives, at each control instant, the rover's position p, speed
v_r and acceleration a_r; over the horizon the reference is the constant-acceleration prediction
r(t_k + i Ts) = p + v_r i Ts + a_r (i Ts)^2 / 2. With the incremental model of Eq. 17-18 the reference's
speed over step i is vr_i = v_r + a_r Ts (i + 1/2), so in error coordinates

    e_i = X_i - r_i,  w_i = v_i - vr_i,  u_i = a_r + du_i:
    [e, w](i+1) = A [e, w](i) + B du_i   (the A, B of Eq. 17-18),

with dx_0 = [X_u - p, v(k-1) - v_r + a_r Ts / 2]. The parameter of the mpQP is theta = [X_u - p, v(k-1),
v_r, a_r] (m, m/s, m/s, m/s^2). Cost: sum_{i=1}^{Np} (q_output e_i^2 + q_speed w_{i-1}^2) + r_input sum du_i^2,
terminal cost from the Riccati equation (Eq. 20) of (A, B, diag(q_output, q_speed), r_input). Decisions:
``control_horizon`` moves du_0 .. du_{Nc-1}, each held over a block of 1, 2, 4, ... steps, the last block
reaching the end of the horizon (:func:`move_blocks`), so a horizon of seconds costs a few variables.
Constraints: |u_i| = |du_i + a_r| <= a_max (hard; parametric in a_r) and the axis speed
|w_i + vr_i| <= v_max and the speed error |w_i| <= ``speed_error_limit_mps`` (both soft, exact penalty as in
:mod:`lgcf.position.formulation`), imposed at the ends of each move block (v_i is affine in i inside a
block, so that bounds it everywhere). The speed-error bound is what keeps tracking tight when the
acceleration margin is small: the drives give the axis only 0.3-0.4 m/s^2 more than the rover's 1 m/s^2,
and a speed error dv built up while chasing a position error costs dv^2 / (2 margin) of position to undo.
The travel limits are left to the command limiter's braking bound (:func:`lgcf.position.model.limit_speed`),
which keeps the parameter four-dimensional. The speed feed-forward is implicit: v(k) = v(k-1) + (a_r + du_0) Ts
tracks vr_0.
"""

from __future__ import annotations

import numpy as np

from ..jit import kernel
from ..mpqp.law import DEFAULT_TOL, evaluate_law_arrays
from ..mpqp.problem import MPQP, QPSolver
from ..params import AxisParams, FacilityParams, PreviewParams
from .base import step_inputs
from .empc import explicit_law
from .feasibility import GuardedController, feasibility_state, guarded_command
from .formulation import Formulation, limit_rows
from .lqi import dlqr
from .model import incremental_model


def build_preview_formulation(axis: AxisParams, pv: PreviewParams, Ts: float) -> Formulation:
    """The condensed preview QP (see module docstring) as an mpQP in theta = [e, v_prev, v_r, a_r]."""
    A, B, _ = incremental_model(Ts)
    a_max, v_max = axis.accel_limit_mps2, axis.speed_limit_mps
    Np, Nc, R = pv.prediction_horizon, pv.control_horizon, pv.r_input
    block = move_blocks(Np, Nc)
    Q = np.diag([pv.q_output, pv.q_speed])
    K, P = dlqr(A, B, Q, np.array([[R]]))
    T = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, -1.0, 0.5 * Ts]])  # dx_0 = T theta
    Phi, Gam = T.copy(), np.zeros((2, Nc))
    H, F = np.zeros((Nc, Nc)), np.zeros((4, Nc))
    speed_rows = []
    for i in range(Np):
        move = np.zeros((1, Nc))
        move[0, block[i]] = 1.0
        H += 2 * R * move.T @ move
        Phi, Gam = A @ Phi, A @ Gam + B @ move
        W = P if i == Np - 1 else Q
        H += 2 * Gam.T @ W @ Gam
        F += 2 * Phi.T @ W @ Gam
        if i == 0 or i == Np - 1 or block[i] != block[i - 1] or block[i] != block[i + 1]:
            # v_i is affine in i within a block: the block's first and last steps bound it
            vr = np.array([0.0, 0.0, 1.0, Ts * (i + 0.5)])  # vr_i = v_r + a_r Ts (i + 1/2)
            speed_rows.append((Gam[1], Phi[1] + vr, v_max))  # v_i = Gam[1] du + (Phi[1] + vr) theta
            speed_rows.append((Gam[1], Phi[1], pv.speed_error_limit_mps))  # w_i = Gam[1] du + Phi[1] theta
    rows = [(np.eye(Nc)[j], np.array([0.0, 0.0, 0.0, -1.0]), a_max, "hard") for j in range(Nc)]  # |du_j + a_r|
    rows += [(g, -s, limit, "soft") for g, s, limit in speed_rows]  # |v_i| <= v_max w, |w_i| <= w_max w
    A_z, b, S, _ = limit_rows(rows, Nc, 4)
    nz = Nc + 1  # moves and the soft-constraint variable w >= 1
    Hz = np.zeros((nz, nz))
    Hz[:Nc, :Nc] = 0.5 * (H + H.T)
    Hz[Nc, Nc] = pv.soft_penalty
    Fz = np.zeros((4, nz))
    Fz[:, :Nc] = F
    lo = np.array([-pv.error_range_m, -v_max, -v_max, -a_max])
    problem = MPQP(Hz, Fz, A_z, b, S, lo, -lo)
    options = {"kind": "preview", "Ts_s": Ts, **pv.to_dict()}
    theta_names = ("X_u - p (m)", "v_prev (m/s)", "v_r (m/s)", "a_r (m/s^2)")
    return Formulation(problem, Nc, True, K, P, options, theta_names)


def move_blocks(Np: int, Nc: int) -> np.ndarray:
    """Block index of each of the Np predicted moves: Nc blocks of lengths 1, 2, 4, ..., the last one
    stretched (or the blocks shortened from the end) so that they cover Np steps exactly."""
    lengths = [2**j for j in range(Nc)]
    while sum(lengths) > Np and lengths[-1] > 1:
        lengths[-1] -= 1
        lengths.sort()
    lengths[-1] += Np - sum(lengths)
    return np.repeat(np.arange(Nc), lengths)


def preview_formulation(params: FacilityParams, axis: str) -> Formulation:
    """The preview formulation of axis ``crane`` or ``trolley``."""
    return build_preview_formulation(params.axis(axis), params.loop(axis).preview, params.position_loop.Ts)


# parameters = [Ts (s), a_max (m/s^2), v_max (m/s), point-location tolerance]; state: the counts of .feasibility
PV_TS, PV_AMAX, PV_VMAX, PV_TOL = range(4)


@kernel(error_model="numpy")
def preview_theta(position_m, speed_prev_mps, reference, v_max, a_max):
    """theta = [X_u - p, v(k-1), v_r, a_r] of the preview mpQP from the reference row [p, v_r, a_r], the
    reference speed and acceleration clipped to what the axis can do (|v_r| <= v_max, |a_r| <= a_max): a
    rover faster than the facility is followed as closely as the axis allows."""
    return np.array([position_m - reference[0], speed_prev_mps, min(max(reference[1], -v_max), v_max),
                     min(max(reference[2], -a_max), a_max)])


@kernel(error_model="numpy")
def explicit_preview_step(parameters, state, law, position_m, speed_prev_mps, reference):
    """v(k) = v(k-1) + (a_r + du_0) Ts with du_0 from the explicit law at :func:`preview_theta`; the safe
    law outside the feasible set (a tracking error beyond ``error_range_m``)."""
    theta = preview_theta(position_m, speed_prev_mps, reference, parameters[PV_VMAX], parameters[PV_AMAX])
    du, region = evaluate_law_arrays(theta, law, parameters[PV_TOL])
    return guarded_command(state, theta[3] + du, region, speed_prev_mps, parameters[PV_AMAX], parameters[PV_TS])


class PreviewMPC(GuardedController):
    """Preview MPC, explicit (the mpQP solved offline by :mod:`lgcf.mpqp`, compiled step) or online (daqp,
    the same step with the QP solved at theta).

    Its reference row is the predicted rover state (position, speed, acceleration).
    """

    def __init__(self, axis: AxisParams, Ts: float, formulation: Formulation, explicit: bool,
                 tol: float = DEFAULT_TOL):
        self.formulation = formulation
        self.explicit = explicit
        parameters = np.array([Ts, axis.accel_limit_mps2, axis.speed_limit_mps, tol])
        if explicit:
            self.law = explicit_law(formulation)
            self.step_kernel = explicit_preview_step
            self.feasibility_label = "explicit law"
            super().__init__(axis, Ts, parameters, feasibility_state(), self.law.kernel_args())
        else:
            self.solver = QPSolver(formulation.problem)
            self.feasibility_label = "online QP"
            super().__init__(axis, Ts, parameters, feasibility_state())

    def command(self, position_m: float, speed_prev_mps: float, reference: np.ndarray) -> float:
        if self.explicit:
            return super().command(position_m, speed_prev_mps, reference)
        position_m, speed_prev_mps, reference = step_inputs(position_m, speed_prev_mps, reference, False)
        p = self.parameters
        theta = preview_theta(position_m, speed_prev_mps, reference, p[PV_VMAX], p[PV_AMAX])
        du, region = self.solver.first_move(theta)
        return guarded_command(self.state, theta[3] + du, region, speed_prev_mps, p[PV_AMAX], p[PV_TS])


def make_preview_mpc(params: FacilityParams, axis: str, explicit: bool = True) -> PreviewMPC:
    """Registry factory: explicit (default) or online preview MPC of ``axis``."""
    return PreviewMPC(params.axis(axis), params.position_loop.Ts, preview_formulation(params, axis), explicit)
