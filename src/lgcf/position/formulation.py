"""Condensed position-loop MPC QP (Eq. 19-24), shared by the online and the explicit controller.

Per axis, with the incremental model x(k+1) = A x + B u of Eq. 17-18 (x = [X_u, v(k-1)], u in m/s^2) and
the parameter theta = [X_u(k), v(k-1), X_ref(k)] (m, m/s, m; the reference held over the horizon):

    J = sum_{i=0}^{Np-1} [ dx_i' Qbar dx_i + R u_i^2 ] + dx_Np' P dx_Np,   Qbar = C'Qy C + diag(q_state),

where dx_i = x_i - [X_ref, 0] is the predicted state in error coordinates and (K, P) solve the discrete
Riccati equation (Eq. 20) of (A, B, W, R) with W = Qbar (``terminal_weight`` "stage") or W = diag(q_state)
as Eq. 20 is printed ("q"). The decision is the Nc free moves u_0..u_{Nc-1}
(|u_i| <= a_max, hard). After Nc the moves follow the tail: ``lqr`` u_i = -K dx_i (Eq. 19) or ``block``
u_i = u_{Nc-1} (move blocking). The predicted states obey |X| <= travel and |v| <= v_max (Eq. 17-18)
``hard``, ``soft`` or not at all (``none``): x_1..x_Nc by ``state_limits``, x_Nc+1..x_Np by
``tail_state_limits``; the tail moves of the lqr tail obey |u| <= a_max by ``tail_input_limits``.
Soft limits share one slack eps >= 0 in units of the limit (each row is divided by its limit) with
the exact penalty rho (eps + eps^2/2); with w = eps + 1 this is rho/2 w^2 + const and w >= 1, so the
QP keeps the plain form of Eq. 23:

    min_z 1/2 z'Hz + theta'F z   s.t.   A z <= b + S theta,   z = [u_0, .., u_{Nc-1}, (w)],

with the first move u_0 = z[0]. The constant terms of J are dropped. The parameter box is
|X_u|, |X_ref| <= travel + theta_margin_m (room for sensor noise beyond the ends), |v(k-1)| <= v_max.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from ..mpqp.problem import MPQP
from ..params import AXES, AxisParams, FacilityParams, MPCParams, with_values
from .lqi import dlqr
from .model import incremental_model

FORMULATION_VERSION = 1
# Eq. 19-20 as printed: the Riccati equation of Q alone and every limit of Eq. 19 hard over Np
PAPER_LITERAL = {"terminal_weight": "q", "state_limits": "hard", "tail_state_limits": "hard",
                 "tail_input_limits": "hard"}


def paper_literal(params: FacilityParams) -> FacilityParams:
    """``params`` with both axes' MPC formulated as the paper prints it (:data:`PAPER_LITERAL`)."""
    return with_values(params, {f"position_loop.{a}.mpc.{k}": v for a in AXES for k, v in PAPER_LITERAL.items()})


@dataclass(frozen=True)
class Formulation:
    """The QP of one axis with what is needed to read it: K, P (error coordinates), the options and the
    names of theta's entries."""

    problem: MPQP
    n_moves: int
    soft: bool
    K: np.ndarray
    P: np.ndarray
    options: dict
    theta_names: tuple = ("X_u (m)", "v_prev (m/s)", "X_ref (m)")

    @property
    def key(self) -> str:
        """SHA-256 of the QP matrices and the formulation version (the explicit-law cache key)."""
        h = hashlib.sha256(f"lgcf-formulation-{FORMULATION_VERSION}".encode())
        for name in ("H", "F", "A", "b", "S", "theta_min", "theta_max"):
            h.update(np.ascontiguousarray(getattr(self.problem, name)).tobytes())
        return h.hexdigest()[:24]

    def export_dict(self) -> dict:
        """The export-qp file content: the mpQP keys, a description of z and theta, and the Riccati solution
        (K, P) of Eq. 20 in error coordinates."""
        return {
            "description": "min 1/2 z'Hz + theta'Fz s.t. A z <= b + S theta; u0 = z[0]; "
                           f"theta = [{', '.join(self.theta_names)}]; riccati: K, P of Eq. 20 "
                           "(tail u = -K dx, terminal cost dx'P dx)",
            "options": self.options,
            "riccati": {"K": self.K.ravel().tolist(), "P": self.P.tolist()},
            **self.problem.to_dict(),
        }


def build_formulation(axis: AxisParams, mpc: MPCParams, Ts: float) -> Formulation:
    """The condensed QP of Eq. 19-24 for one axis (see module docstring)."""
    A, B, C = incremental_model(Ts)
    Np, Nc, R = mpc.prediction_horizon, mpc.control_horizon, mpc.r_input
    Qbar = mpc.q_output * C.T @ C + np.diag(mpc.q_state)
    W = Qbar if mpc.terminal_weight == "stage" else np.diag(mpc.q_state)
    K, P = dlqr(A, B, W, np.array([[R]]))
    T = np.array([[1.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # dx_0 = T theta
    E = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])  # x_i = dx_i + E theta
    Phi, Gam = np.eye(2), np.zeros((2, Nc))
    Hu, Fu = np.zeros((Nc, Nc)), np.zeros((2, Nc))
    state_rows, tail_rows = [], []
    for i in range(Np):
        Psi, Om = np.zeros((1, 2)), np.zeros((1, Nc))
        if i < Nc:
            Om[0, i] = 1.0
        elif mpc.tail == "lqr":
            Psi, Om = -K @ Phi, -K @ Gam
            tail_rows.append((Psi @ T, Om))
        else:
            Om[0, Nc - 1] = 1.0
        Hu += 2 * (Gam.T @ Qbar @ Gam + R * Om.T @ Om)
        Fu += 2 * (Phi.T @ Qbar @ Gam + R * Psi.T @ Om)
        Phi, Gam = A @ Phi + B @ Psi, A @ Gam + B @ Om
        state_rows.append((Phi @ T + E, Gam))
    Hu += 2 * Gam.T @ P @ Gam
    Fu += 2 * Phi.T @ P @ Gam
    Hu = 0.5 * (Hu + Hu.T)

    rows = []  # (a_u, s, limit, kind): a_u u <= limit + s theta  (and the mirrored row)
    for j in range(Nc):
        e = np.zeros(Nc)
        e[j] = 1.0
        rows.append((e, np.zeros(3), axis.accel_limit_mps2, "hard"))
    for i, (Sx, Gx) in enumerate(state_rows):
        kind = mpc.state_limits if i < Nc else mpc.tail_state_limits
        if kind != "none":
            rows.append((Gx[0], -Sx[0], axis.travel_m, kind))
            rows.append((Gx[1], -Sx[1], axis.speed_limit_mps, kind))
    if mpc.tail_input_limits != "none":
        for St, Gt in tail_rows:
            rows.append((Gt[0], -St[0], axis.accel_limit_mps2, mpc.tail_input_limits))
    A_z, b, S, soft = limit_rows(rows, Nc, 3)
    nz = Nc + soft
    H = np.zeros((nz, nz))
    H[:Nc, :Nc] = Hu
    F = np.zeros((3, nz))
    F[:, :Nc] = T.T @ Fu
    if soft:
        H[Nc, Nc] = mpc.soft_penalty
    reach, vmax = axis.travel_m + mpc.theta_margin_m, axis.speed_limit_mps
    problem = MPQP(H, F, A_z, b, S, np.array([-reach, -vmax, -reach]), np.array([reach, vmax, reach]))
    options = {"axis_Ts_s": Ts, "prediction_horizon": Np, "control_horizon": Nc, "tail": mpc.tail,
               "terminal_weight": mpc.terminal_weight,
               "state_limits": mpc.state_limits, "tail_state_limits": mpc.tail_state_limits,
               "tail_input_limits": mpc.tail_input_limits,
               "soft_penalty": mpc.soft_penalty, "theta_margin_m": mpc.theta_margin_m, "q_output": mpc.q_output,
               "q_state": list(mpc.q_state),
               "r_input": R}
    return Formulation(problem, Nc, soft, K, P, options)


def limit_rows(rows, n_moves: int, n_theta: int):
    """(A, b, S, soft) of the constraints A z <= b + S theta from ``rows`` of (a_u, s, limit, kind): the pair
    +/- a_u u <= limit +/- s theta (u the n_moves moves), divided by its limit; ``kind`` "hard", or "soft":
    the row's limit scaled by the shared w = 1 + slack (last entry of z, with the row w >= 1 appended)."""
    soft = any(kind == "soft" for *_, kind in rows)
    nz = n_moves + soft
    A_rows, b_rows, S_rows = [], [], []
    for a_u, s, limit, kind in rows:
        for sign in (1.0, -1.0):
            a = np.zeros(nz)
            a[:n_moves] = sign * a_u / limit
            b = 1.0
            if kind == "soft":
                a[n_moves] = -1.0
                b = 0.0
            A_rows.append(a)
            b_rows.append(b)
            S_rows.append(sign * s / limit)
    if soft:
        a = np.zeros(nz)
        a[n_moves] = -1.0
        A_rows.append(a)
        b_rows.append(-1.0)
        S_rows.append(np.zeros(n_theta))
    return np.array(A_rows), np.array(b_rows), np.array(S_rows), soft


def axis_formulation(params: FacilityParams, axis: str) -> Formulation:
    """The formulation of axis ``crane`` or ``trolley`` from the facility parameters."""
    return build_formulation(params.axis(axis), params.loop(axis).mpc, params.position_loop.Ts)
