"""The one interface every position controller implements (PI, LQI, online MPC, explicit MPC).

A controller runs one axis at the position-loop rate (Ts). Each call of :meth:`PositionController.step`
gets the measured axis position X_u(k) (m), the previous speed command v(k-1) (m/s) and the reference
X_ref(k) (m), and returns the new speed command v(k) = v(k-1) + u(k) Ts (m/s, Eq. 13-14); Eq. 12 turns
it into the motor speed reference.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from ..params import AxisParams


class PositionController(ABC):
    """Per-axis position controller with state (integrators, previous moves)."""

    def __init__(self, axis: AxisParams, Ts: float):
        self.axis = axis
        self.Ts = Ts

    @abstractmethod
    def reset(self) -> None:
        """Forget all internal state (call before a new run)."""

    @abstractmethod
    def step(self, position_m: float, speed_prev_mps: float, reference_m: float) -> float:
        """Speed command v(k) in m/s from X_u(k) (m), v(k-1) (m/s) and X_ref(k) (m)."""

    def saturate_accel(self, u_mps2: float) -> float:
        """Clip a commanded acceleration to +/- accel_limit_mps2 (Eq. 17-18)."""
        a = self.axis.accel_limit_mps2
        return min(max(u_mps2, -a), a)
