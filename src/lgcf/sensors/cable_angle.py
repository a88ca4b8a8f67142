"""Two-axis cable-angle sensor at the upper lifting point (beyond the paper; docs/sensors.md).

The reading is the cable's angle from vertical at the lifting point, per axis. For a straight cable of length
L (``rover.cable_height_m``, from the hoist) it is (X_lp - X_r) / L, so the rover is X_r = X_lp - L theta with
X_lp the axis's magnetic-scale reading. A real cable adds its bow: under a horizontal acceleration a of both
ends (the lifting point follows the rover) the cable's own mass mu (kg/m) loads it like a transverse weight,
and the slope at the top departs from the chord by mu a L / (2 T) at tension T (the compensated weight);
the first transverse mode, omega_1 = (pi / L) sqrt(T / mu), rings after each acceleration change. Modelled:
the departure mu L y / (2 T) with y the rover's acceleration through that mode (second order, omega_1, the
cable's damping ratio), white noise, a bias drawn at the start drifting as a random walk, quantisation.

What a run needs before the closed loop is this departure of the reading from the straight-cable geometry
(it does not depend on where the lifting point is); :attr:`AngleStream.departure_rad` holds it, quantised
(the quantisation of the whole angle, approximated by that of the departure: the step is a quarter of the
noise). The scale reading the rover position is formed with gets its own noise draw here.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.linalg import expm

from ..errors import LgcfError
from ..params.schema import FacilityParams
from ..sampling import samples_in


class AngleStream(NamedTuple):
    """Cable-angle samples of one run: sample times (s) (m,), arrival times (s) (m,), the reading's departure
    from the straight cable (rad) (m, 2) per axis (NaN: no sample), the scale noise at those instants (m)
    (m, 2) and the bow part of the departure (rad) (m, 2)."""

    t_s: np.ndarray
    arrival_s: np.ndarray
    departure_rad: np.ndarray
    scale_noise_m: np.ndarray
    bow_rad: np.ndarray


def cable_tension_n(params: FacilityParams) -> float:
    """Cable tension T (N): its pull on the trolley, :attr:`FacilityParams.cable_force_n` (unless set, the
    compensated part of the rover's weight, compensated_fraction m g). The cable's model (its bow, its mode)
    needs a taut cable: a pull of 0 N is refused with one line."""
    if not params.cable_force_n > 0:
        raise LgcfError(f"bridge.cable_force_n = {params.cable_force_n!r}: the cable-angle sensor needs a taut "
                        "cable (a pull > 0 N; unset: the compensated part of the rover's weight)")
    return params.cable_force_n


def bow_gain_rad_per_mps2(params: FacilityParams) -> float:
    """Static slope departure at the top per unit horizontal acceleration, mu L / (2 T) (rad s^2/m)."""
    return params.rover.cable_mass_kgpm * params.rover.cable_height_m / (2 * cable_tension_n(params))


def first_mode_radps(params: FacilityParams) -> float:
    """First transverse mode of the cable, (pi / L) sqrt(T / mu) (rad/s); inf for a massless cable."""
    mu = params.rover.cable_mass_kgpm
    return math.inf if mu == 0 else math.pi / params.rover.cable_height_m * math.sqrt(cable_tension_n(params) / mu)


def accel_at(path, t_s: np.ndarray) -> np.ndarray:
    """The rover's (ax, ay) (m/s^2) (m, 2) at ``t_s``: the path's piecewise-constant acceleration."""
    k = np.clip(np.searchsorted(path.t_s, t_s, side="right") - 1, 0, len(path.t_s) - 1)
    return np.column_stack([path.ax_mps2[k], path.ay_mps2[k]])


def mode_response(a: np.ndarray, dt: float, omega: float, zeta: float) -> np.ndarray:
    """y'' + 2 zeta omega y' + omega^2 y = omega^2 a, a held over each dt (exact discretisation), from rest."""
    if not math.isfinite(omega):
        return a.copy()
    A = np.array([[0.0, 1.0, 0.0], [-omega**2, -2 * zeta * omega, omega**2], [0.0, 0.0, 0.0]])
    Phi = expm(A * dt)
    y = np.zeros_like(a)
    x = np.zeros((2, a.shape[1]))
    for i in range(len(a)):
        y[i] = x[0]
        x = Phi[:2, :2] @ x + np.outer(Phi[:2, 2], a[i])
    return y


def measure_angle(path, params: FacilityParams, seed: int) -> AngleStream:
    """Cable-angle samples over ``path`` (its ``duration_s``, ``t_s`` and accelerations), seeded."""
    c = params.cable_angle
    rng = np.random.default_rng([seed, 0x414E])
    n = samples_in(path.duration_s, c.period_s)
    t = np.arange(n) * c.period_s
    bow = bow_gain_rad_per_mps2(params) * mode_response(accel_at(path, t), c.period_s, first_mode_radps(params),
                                                        params.rover.cable_damping_ratio)
    noise = rng.normal(0.0, c.noise_rad, size=(n, 2))
    bias = rng.normal(0.0, c.bias_rad, size=(1, 2)) + np.cumsum(
        rng.normal(0.0, c.bias_walk_rad_rts * math.sqrt(c.period_s), size=(n, 2)), axis=0)
    departure = bow + noise + bias
    if c.quantisation_rad > 0:
        departure = np.round(departure / c.quantisation_rad) * c.quantisation_rad
    scale = rng.normal(0.0, params.sensors.scale_noise_m, size=(n, 2))
    return AngleStream(t, t + c.latency_s, departure, scale, bow)


def rover_from_angle(path, stream: AngleStream, params: FacilityParams) -> np.ndarray:
    """The rover position (m) (m, 2) the estimator forms from each sample: scale reading - L theta, i.e.
    the true rover position minus L times the departure, plus the scale noise."""
    x, y, _, _ = path.at(stream.t_s)
    return np.column_stack([x, y]) - params.rover.cable_height_m * stream.departure_rad + stream.scale_noise_m
