"""The fusion estimator's channels and samples of the built-in rover sensors (:mod:`.fusion`): each sensor's
measurement rows (h, variance, period, gate widening) and its samples per axis, as the sensor registry
(:mod:`lgcf.sim.rover_sensors`) hands them to the filter."""

from __future__ import annotations

import numpy as np

from ..params.schema import FacilityParams
from .fusion import N_STATE, VARIANCE_FLOOR, Channel

# the telemetry noise the filter assumes at least (a noiseless stream is still quantised and rounded)
ACCEL_NOISE_FLOOR_MPS2, SPEED_NOISE_FLOOR_MPS = 0.01, 0.002

def vision_channels(params: FacilityParams, bow_gain_rad_per_mps2: float) -> tuple:
    """The vision: z = p + n (sigma_v, at least the estimator's noise floor)."""
    h = np.zeros(N_STATE)
    h[0] = 1.0
    sigma_v = max(params.sensors.vision_noise_m, params.estimator.noise_floor_m)
    return (Channel(h, sigma_v**2, params.sensors.vision_period_s),)


def angle_channels(params: FacilityParams, bow_gain_rad_per_mps2: float) -> tuple:
    """The cable angle: z = p - L k_bow y + b_angle + n (the angle's noise and quantisation and the scale's)."""
    L, c = params.rover.cable_height_m, params.cable_angle
    h = np.zeros(N_STATE)
    h[0], h[6], h[3] = 1.0, -L * bow_gain_rad_per_mps2, 1.0
    variance = ((L * c.noise_rad) ** 2 + (L * c.quantisation_rad) ** 2 / 12 + params.sensors.scale_noise_m**2
                + VARIANCE_FLOOR)
    return (Channel(h, variance, c.period_s, stuck=True),)


def telemetry_channels(params: FacilityParams, bow_gain_rad_per_mps2: float) -> tuple:
    """The telemetry: z = a + b_accel + n (its gate widened by the rover's largest acceleration change) and
    z = v + b_speed + n."""
    tl = params.telemetry
    accel, speed = np.zeros(N_STATE), np.zeros(N_STATE)
    accel[2], accel[4] = 1.0, 1.0
    speed[1], speed[5] = 1.0, 1.0
    step = (2 * params.rover.max_accel_mps2 / params.fusion.gate_sigma) ** 2
    return (Channel(accel, max(tl.accel_noise_mps2, ACCEL_NOISE_FLOOR_MPS2) ** 2, tl.period_s, step),
            Channel(speed, max(tl.speed_noise_mps, SPEED_NOISE_FLOOR_MPS) ** 2, tl.period_s))


def vision_samples(vision) -> tuple:
    """Per axis, the one channel's samples of a :class:`lgcf.sensors.vision.VisionStream` (the frames to use)."""
    t = vision.t_s
    arrival, raw = t + vision.delay_samples * vision.period_s, np.full(len(t), np.nan)
    return tuple(((t, arrival, z, raw),) for z in (vision.x_m, vision.y_m))


def angle_samples(angle, angle_rover_m) -> tuple:
    """Per axis, the samples of an :class:`lgcf.sensors.cable_angle.AngleStream`: the rover positions formed
    from it, the departure angle as the raw reading."""
    return tuple(((angle.t_s, angle.arrival_s, angle_rover_m[:, a], angle.departure_rad[:, a]),) for a in range(2))


def telemetry_samples(telemetry) -> tuple:
    """Per axis, the acceleration and speed samples of a :class:`lgcf.sensors.telemetry.TelemetryStream`."""
    t, arrival, nan = telemetry.t_s, telemetry.arrival_s, np.full(len(telemetry.t_s), np.nan)
    return tuple(((t, arrival, telemetry.accel_mps2[:, a], nan), (t, arrival, telemetry.speed_mps[:, a], nan))
                 for a in range(2))
