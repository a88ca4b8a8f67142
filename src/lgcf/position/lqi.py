"""Linear-quadratic-integral (LQI) position controller, Eq. 31-34.

Augmented state xi(k) = [e(k), v(k-1), s(k)] with e = X_r - X_u and s the summed error; with the reference
held constant (Eq. 32) the model is Eq. 33:

    xi(k+1) = [[1, -Ts, 0], [0, 1, 0], [1, -Ts, 1]] xi(k) + [-Ts^2, Ts, -Ts^2] u(k),

and u = -K xi (Eq. 31) with K from the discrete algebraic Riccati equation (Eq. 20) for the weights of Eq. 34.
The move is clipped to the acceleration and speed limits; the error sum is frozen while the move is
clipped in the direction the error pushes (anti-windup).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..jit import kernel
from ..params import AxisParams, LQIParams
from .base import PositionController


def lqi_model(Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of Eq. 33."""
    A = np.array([[1.0, -Ts, 0.0], [0.0, 1.0, 0.0], [1.0, -Ts, 1.0]])
    B = np.array([[-Ts * Ts], [Ts], [-Ts * Ts]])
    return A, B


def dlqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Infinite-horizon discrete LQR: (K, P) with u = -K x (Eq. 20)."""
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return K, P


def lqi_gain(Ts: float, weights: LQIParams) -> np.ndarray:
    """K_LQI (1 x 3) for the weights of Eq. 34."""
    A, B = lqi_model(Ts)
    K, _ = dlqr(A, B, np.diag(weights.q), np.array([[weights.r]]))
    return K


# parameters = [k_e, k_v, k_s, Ts (s), a_max (m/s^2), v_max (m/s)]; state = [sum of e (m)]
LQI_KE, LQI_KV, LQI_KS, LQI_TS, LQI_AMAX, LQI_VMAX = range(6)
LQI_SUM = 0


@kernel
def lqi_step(parameters, state, law, position_m, speed_prev_mps, reference):
    """One LQI step on e = reference[0] - position_m; updates ``state``; returns v (m/s). ``law`` unused."""
    Ts, a, vmax = parameters[LQI_TS], parameters[LQI_AMAX], parameters[LQI_VMAX]
    e = reference[0] - position_m
    u_free = -(parameters[LQI_KE] * e + parameters[LQI_KV] * speed_prev_mps
               + parameters[LQI_KS] * (state[LQI_SUM] + e))
    u = min(max(u_free, -a), a)
    v = min(max(speed_prev_mps + u * Ts, -vmax), vmax)
    v_free = speed_prev_mps + u_free * Ts
    if not (v != v_free and (v_free - v) * e > 0):  # freeze the sum while clipped towards the error
        state[LQI_SUM] += e
    return v


class LQIController(PositionController):
    """u = -K_LQI [e, v(k-1), s]; output v(k) = v(k-1) + u Ts."""

    step_kernel = staticmethod(lqi_step)

    def __init__(self, axis: AxisParams, Ts: float, weights: LQIParams):
        k = lqi_gain(Ts, weights).ravel()
        parameters = [k[0], k[1], k[2], Ts, axis.accel_limit_mps2, axis.speed_limit_mps]
        super().__init__(axis, Ts, np.array(parameters), np.zeros(1))
