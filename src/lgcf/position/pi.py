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

from ..params import AxisParams, PIParams
from .base import PositionController


class PIController(PositionController):
    """PI on the tracking error; output is the speed command (m/s)."""

    def __init__(self, axis: AxisParams, Ts: float, gains: PIParams):
        super().__init__(axis, Ts)
        self.kp = gains.kp_per_s
        self.ki = gains.ki_per_s2
        self.reset()

    def reset(self) -> None:
        self.integral_ms = 0.0

    def step(self, position_m: float, speed_prev_mps: float, reference_m: float) -> float:
        e = reference_m - position_m
        integral = self.integral_ms + e * self.Ts
        v_free = self.kp * e + self.ki * integral
        u = self.saturate_accel((v_free - speed_prev_mps) / self.Ts)
        vmax = self.axis.speed_limit_mps
        v = min(max(speed_prev_mps + u * self.Ts, -vmax), vmax)
        winding_up = v != v_free and (v_free - v) * e > 0
        if not winding_up:
            self.integral_ms = integral
        return v
