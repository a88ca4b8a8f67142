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


class LQIController(PositionController):
    """u = -K_LQI [e, v(k-1), s]; output v(k) = v(k-1) + u Ts."""

    def __init__(self, axis: AxisParams, Ts: float, weights: LQIParams):
        super().__init__(axis, Ts)
        self.K = lqi_gain(Ts, weights).ravel()
        self.reset()

    def reset(self) -> None:
        self.error_sum_m = 0.0

    def step(self, position_m: float, speed_prev_mps: float, reference_m: float) -> float:
        e = reference_m - position_m
        k_e, k_v, k_s = self.K
        u_free = -(k_e * e + k_v * speed_prev_mps + k_s * (self.error_sum_m + e))
        u = self.saturate_accel(u_free)
        vmax = self.axis.speed_limit_mps
        v = min(max(speed_prev_mps + u * self.Ts, -vmax), vmax)
        clipped = v != speed_prev_mps + u_free * self.Ts
        if not (clipped and (u_free * self.Ts + speed_prev_mps - v) * e > 0):
            self.error_sum_m += e
        return v
