"""Rover telemetry over radio (beyond the paper; docs/sensors.md): the rover's inertial/odometry solution,
field-frame acceleration and speed per axis, time-stamped at sampling (every ``period_s``), each with white
noise and a bias (drawn at the start, drifting as a random walk); each packet arrives after a latency
uniform in [latency_min_s, latency_max_s] (jitter) or is lost (probability ``loss_prob``: arrival inf).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..params.schema import FacilityParams
from ..sampling import samples_in
from .cable_angle import accel_at


class TelemetryStream(NamedTuple):
    """Telemetry packets of one run: sample times (s) (m,), arrival times (s) (m,) (inf: lost), acceleration
    (m/s^2) (m, 2) and speed (m/s) (m, 2) per axis."""

    t_s: np.ndarray
    arrival_s: np.ndarray
    accel_mps2: np.ndarray
    speed_mps: np.ndarray


def drifting_bias(rng, sigma: float, walk_rts: float, dt: float, n: int) -> np.ndarray:
    """A bias (n, 2): N(0, sigma^2) at the start plus a random walk of ``walk_rts`` per sqrt(s)."""
    return rng.normal(0.0, sigma, size=(1, 2)) + np.cumsum(rng.normal(0.0, walk_rts * math.sqrt(dt), size=(n, 2)),
                                                           axis=0)


def measure_telemetry(path, params: FacilityParams, seed: int) -> TelemetryStream:
    """Telemetry packets over ``path``, seeded."""
    c = params.telemetry
    rng = np.random.default_rng([seed, 0x544C])
    n = samples_in(path.duration_s, c.period_s)
    t = np.arange(n) * c.period_s
    _, _, vx, vy = path.at(t)
    accel = (accel_at(path, t) + drifting_bias(rng, c.accel_bias_mps2, c.accel_bias_walk_mps2_rts, c.period_s, n)
             + rng.normal(0.0, c.accel_noise_mps2, size=(n, 2)))
    speed = (np.column_stack([vx, vy]) + drifting_bias(rng, c.speed_bias_mps, c.speed_bias_walk_mps_rts,
                                                       c.period_s, n)
             + rng.normal(0.0, c.speed_noise_mps, size=(n, 2)))
    arrival = t + rng.uniform(c.latency_min_s, c.latency_max_s, size=n)
    arrival[rng.random(n) < c.loss_prob] = np.inf
    return TelemetryStream(t, arrival, accel, speed)
