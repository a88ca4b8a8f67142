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
    """Per-axis position controller with state (integrators, previous moves).

    A controller with ``preview = True`` tracks the predicted rover state: its ``step`` also takes the
    reference speed (m/s) and acceleration (m/s^2), ``step(position_m, speed_prev_mps, reference_m,
    reference_speed_mps, reference_accel_mps2)``.
    """

    preview = False

    def __init__(self, axis: AxisParams, Ts: float):
        self.axis = axis
        self.Ts = Ts

    @abstractmethod
    def reset(self) -> None:
        """Forget all internal state (call before a new run)."""

    @abstractmethod
    def step(self, position_m: float, speed_prev_mps: float, reference_m: float) -> float:
        """Speed command v(k) in m/s from X_u(k) (m), v(k-1) (m/s) and X_ref(k) (m)."""
