"""Incremental position-loop model (Eq. 11-18) and the command limiter that keeps an axis inside Eq. 17-18.

State per axis x(k) = [X_u(k), v(k-1)] (position, m; previous speed command, m/s); input u(k) is the
commanded acceleration (m/s^2), so that v(k) = v(k-1) + u(k) Ts (Eq. 13-14) and X(k+1) = X(k) + v(k) Ts
(Eq. 15-16), i.e. x(k+1) = A x(k) + B u(k) with A = [[1, Ts], [0, 1]], B = [Ts^2, Ts] (Eq. 17-18).
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from ..params import AxisParams


def incremental_model(Ts: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of Eq. 17-18 for sampling time Ts (s)."""
    A = np.array([[1.0, Ts], [0.0, 1.0]])
    B = np.array([[Ts * Ts], [Ts]])
    C = np.array([[1.0, 0.0]])
    return A, B, C


@kernel
def braking_speed_limit(distance_m: float, accel_limit: float, Ts: float) -> float:
    """Largest speed (m/s, >= 0) from which the discrete axis can stop within ``distance_m``.

    With X(k+1) = X(k) + v(k) Ts and the speed falling by a Ts per step, starting at v the axis travels
    at most v (v + a Ts) / (2 a) + a Ts^2 / 8 before standstill (exact when v is a multiple of a Ts, the
    last term covers the partial final step); solving for v gives the bound. The bound is invariant:
    from v = bound(d) one step of full deceleration reaches v - a Ts = bound(d - v Ts).
    """
    aT = accel_limit * Ts
    d = max(distance_m - aT * Ts / 8.0, 0.0)
    return 0.5 * (-aT + math.sqrt(aT * aT + 8.0 * accel_limit * d))


@kernel
def limit_speed(v_cmd: float, v_prev: float, position_m: float, a: float, vmax: float, travel: float,
                Ts: float) -> float:
    """Clip a speed command to the acceleration, speed and travel limits of Eq. 17-18 (m/s).

    Order: acceleration (|v - v_prev| <= a Ts), speed (|v| <= vmax), then the braking bound towards
    each end of travel (+/- travel, m), so that an axis started inside its travel never leaves it.
    """
    v = min(max(v_cmd, v_prev - a * Ts), v_prev + a * Ts)
    v = min(max(v, -vmax), vmax)
    v_hi = braking_speed_limit(travel - position_m, a, Ts)
    v_lo = -braking_speed_limit(position_m + travel, a, Ts)
    return min(max(v, v_lo), v_hi)


def command_travel_m(axis: AxisParams) -> float:
    """Half-range the commanded position may use: travel_m - travel_margin_m (m)."""
    return axis.travel_m - axis.travel_margin_m


@kernel
def lag_step(position_m: float, speed_mps: float, v_cmd: float, Ts: float, tau_s: float) -> tuple[float, float]:
    """Advance one axis by Ts under a speed loop modelled as ideal (tau_s = 0) or a first-order lag.

    Ideal: v = v_cmd and X += v Ts (Eq. 15-16). Lag: v' = (v_cmd - v)/tau, integrated exactly over Ts.
    Returns (position_m, speed_mps) at the end of the period.
    """
    if tau_s == 0.0:
        return position_m + v_cmd * Ts, v_cmd
    e = math.exp(-Ts / tau_s)
    dv = speed_mps - v_cmd
    return position_m + v_cmd * Ts + dv * tau_s * (1.0 - e), v_cmd + dv * e
