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


# compiled form: parameters cp = [k_e, k_v, k_s, Ts (s), a_max (m/s^2), v_max (m/s)], state cs = [sum of e (m)]
LQI_KE, LQI_KV, LQI_KS, LQI_TS, LQI_AMAX, LQI_VMAX = range(6)


@kernel
def lqi_step(cp, cs, position_m, speed_prev_mps, reference_m):
    """One LQI step (compiled; ``lqi_step.py_func`` is the twin); updates ``cs``; returns v (m/s)."""
    Ts, a, vmax = cp[LQI_TS], cp[LQI_AMAX], cp[LQI_VMAX]
    e = reference_m - position_m
    u_free = -(cp[LQI_KE] * e + cp[LQI_KV] * speed_prev_mps + cp[LQI_KS] * (cs[0] + e))
    u = min(max(u_free, -a), a)
    v = min(max(speed_prev_mps + u * Ts, -vmax), vmax)
    v_free = speed_prev_mps + u_free * Ts
    if not (v != v_free and (v_free - v) * e > 0):  # freeze the sum while clipped towards the error
        cs[0] += e
    return v


def lqi_arrays(axis: AxisParams, Ts: float, weights: LQIParams) -> np.ndarray:
    """Parameter vector ``cp`` of :func:`lqi_step`."""
    k = lqi_gain(Ts, weights).ravel()
    return np.array([k[0], k[1], k[2], Ts, axis.accel_limit_mps2, axis.speed_limit_mps])


class LQIController(PositionController):
    """u = -K_LQI [e, v(k-1), s]; output v(k) = v(k-1) + u Ts."""

    kind = "lqi"

    def __init__(self, axis: AxisParams, Ts: float, weights: LQIParams):
        super().__init__(axis, Ts)
        self.cp = lqi_arrays(axis, Ts, weights)
        self.K = self.cp[:3].copy()
        self.cs = np.zeros(1)

    def reset(self) -> None:
        self.cs[:] = 0.0

    def step(self, position_m: float, speed_prev_mps: float, reference_m: float) -> float:
        return lqi_step(self.cp, self.cs, position_m, speed_prev_mps, reference_m)
