"""Position-loop PI controller with clamping anti-windup.

v(k) = kp e(k) + ki I(k),  e = X_ref - X_u,  I(k) = I(k-1) + e(k) Ts,
then limited to |v - v(k-1)| <= a_max Ts and |v| <= v_max (Eq. 17-18).

Tuning rule (defaults in :class:`lgcf.params.PIParams`): with an ideal speed loop the axis is an integrator,
so the open loop is kp/s (1 + ki/(kp s)); the crossover is at about kp rad/s and the PI corner ki/kp a
decade below it. kp = 4 rad/s keeps a phase margin of about 65 deg against the 75 ms of vision delay and
hold (50 ms delay + 25 ms average zero-order hold); a higher kp tracks faster but rings, the trade-off the
paper reports for its PI. Anti-windup: the integrator is frozen while the output is limited and the error
would drive it further into the limit (conditional integration).
"""

from __future__ import annotations

import numpy as np

from ..jit import kernel
from ..params import AxisParams, PIParams
from .base import PositionController

# compiled form: parameters cp = [kp (1/s), ki (1/s^2), Ts (s), a_max (m/s^2), v_max (m/s)],
# state cs = [integral of e (m s)]
PI_KP, PI_KI, PI_TS, PI_AMAX, PI_VMAX = range(5)


@kernel
def pi_step(cp, cs, position_m, speed_prev_mps, reference_m):
    """One PI step (compiled; ``pi_step.py_func`` is the plain-Python twin); updates ``cs``; returns v (m/s)."""
    Ts, a, vmax = cp[PI_TS], cp[PI_AMAX], cp[PI_VMAX]
    e = reference_m - position_m
    integral = cs[0] + e * Ts
    v_free = cp[PI_KP] * e + cp[PI_KI] * integral
    v = min(max(v_free, speed_prev_mps - a * Ts), speed_prev_mps + a * Ts)
    v = min(max(v, -vmax), vmax)
    if not (v != v_free and (v_free - v) * e > 0):  # conditional integration (anti-windup)
        cs[0] = integral
    return v


def pi_arrays(axis: AxisParams, Ts: float, gains: PIParams) -> np.ndarray:
    """Parameter vector ``cp`` of :func:`pi_step`."""
    return np.array([gains.kp_per_s, gains.ki_per_s2, Ts, axis.accel_limit_mps2, axis.speed_limit_mps])


class PIController(PositionController):
    """PI on the tracking error; output is the speed command (m/s)."""

    kind = "pi"

    def __init__(self, axis: AxisParams, Ts: float, gains: PIParams):
        super().__init__(axis, Ts)
        self.cp = pi_arrays(axis, Ts, gains)
        self.cs = np.zeros(1)

    def reset(self) -> None:
        self.cs[:] = 0.0

    def step(self, position_m: float, speed_prev_mps: float, reference_m: float) -> float:
        return pi_step(self.cp, self.cs, position_m, speed_prev_mps, reference_m)
