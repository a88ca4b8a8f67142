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

# parameters = [kp (1/s), ki (1/s^2), Ts (s), a_max (m/s^2), v_max (m/s)]; state = [integral of e (m s)]
PI_KP, PI_KI, PI_TS, PI_AMAX, PI_VMAX = range(5)
PI_INTEGRAL = 0


@kernel
def pi_step(parameters, state, law, position_m, speed_prev_mps, reference):
    """One PI step on e = reference[0] - position_m; updates ``state``; returns v (m/s). ``law`` unused."""
    Ts, a, vmax = parameters[PI_TS], parameters[PI_AMAX], parameters[PI_VMAX]
    e = reference[0] - position_m
    integral = state[PI_INTEGRAL] + e * Ts
    v_free = parameters[PI_KP] * e + parameters[PI_KI] * integral
    v = min(max(v_free, speed_prev_mps - a * Ts), speed_prev_mps + a * Ts)
    v = min(max(v, -vmax), vmax)
    if not (v != v_free and (v_free - v) * e > 0):  # conditional integration (anti-windup)
        state[PI_INTEGRAL] = integral
    return v


class PIController(PositionController):
    """PI on the tracking error; output is the speed command (m/s)."""

    step_kernel = staticmethod(pi_step)

    def __init__(self, axis: AxisParams, Ts: float, gains: PIParams):
        parameters = [gains.kp_per_s, gains.ki_per_s2, Ts, axis.accel_limit_mps2, axis.speed_limit_mps]
        super().__init__(axis, Ts, np.array(parameters), np.zeros(1))
