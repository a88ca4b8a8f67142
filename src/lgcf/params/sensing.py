"""Parameters of the sensing: the sensors of Sec. 2.1 and 4.1, the cable-angle sensor and the rover telemetry
beyond the paper, and the estimators that turn their samples into the rover's state (docs/sensors.md).

Ranges are practical as well as physical: no sampling period whose run would not fit a computer (a drive
period of 1e-9 s); docs/limits.md gives each range's reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..fields import flag, num
from .base import Params


@dataclass(frozen=True)
class SensorParams(Params):
    """Sensors of Sec. 2.1 and 4.1: noise standard deviations, sampling periods and delays.

    ``drive_delay_samples`` delays theta_e, i_d and i_q (Sec. 2.1: one sampling period); the encoder speed
    reaches the speed loop at once (``encoder_speed_delayed = false``, the paper's list) or as late as they."""

    drive_period_s: float = num(1e-4, 1e-5, 1e-3, unit="s")
    encoder_bits: int = num(17, 1, 32, integer=True)
    encoder_angle_noise_rad: float = num(math.radians(0.001), 0, 1, unit="rad")
    encoder_speed_noise_radps: float = num(0.2, 0, 1000, unit="rad/s")
    current_noise_a: float = num(0.2, 0, 1000, unit="A")
    drive_delay_samples: int = num(1, 0, 100, integer=True)
    encoder_speed_delayed: bool = flag(False)
    scale_period_s: float = num(1e-3, 1e-5, 1, unit="s")
    scale_noise_m: float = num(1e-5, 0, 1, unit="m")
    vision_period_s: float = num(0.05, 1e-3, 1, unit="s")
    vision_noise_m: float = num(0.01, 0, 10, unit="m")
    vision_delay_samples: int = num(1, 0, 100, integer=True)


@dataclass(frozen=True)
class EstimatorParams(Params):
    """Rover-state predictor on the delayed 20 Hz vision (beyond the paper; :mod:`lgcf.estimation.rover`).

    Constant-acceleration Kalman filter with white jerk of PSD ``jerk_psd`` (m^2/s^5) at the vision noise
    ``jerk_psd_noise_m``, scaled by (jerk_psd_noise_m / sigma)^2 for another noise sigma (faster for less
    noise), started at rest with an unknown acceleration (``start_accel_sigma_mps2``), plus a bank of
    acceleration-jump hypotheses over the last ``window_frames`` frames (jump ~ N(0, ``jump_sigma_mps2``^2),
    prior ``jump_prob`` per frame, 0 = no bank; a hypothesis counts from ``min_age_frames`` frames on and is
    committed at posterior ``commit_prob``). Frames with an innovation beyond ``gate_sigma`` standard
    deviations are rejected, at most ``max_rejected`` in a row. The vision noise is taken as at least
    ``noise_floor_m``.
    """

    jerk_psd: float = num(0.1, 0, 1e6, unit="m^2/s^5", lo_open=True)
    jerk_psd_noise_m: float = num(0.01, 0, 1, unit="m", lo_open=True)
    start_accel_sigma_mps2: float = num(1.0, 0, 100, unit="m/s^2")
    jump_sigma_mps2: float = num(1.0, 0, 1e4, unit="m/s^2", lo_open=True)
    jump_prob: float = num(0.03, 0, 0.5)
    window_frames: int = num(20, 1, 1000, integer=True)
    commit_prob: float = num(0.95, 0, 1, lo_open=True, hi_open=True)
    min_age_frames: int = num(2, 0, 1000, integer=True)
    gate_sigma: float = num(8.0, 0, 1e6, lo_open=True)
    max_rejected: int = num(2, 0, 1000, integer=True)
    noise_floor_m: float = num(1e-3, 0, 1, unit="m", lo_open=True)


@dataclass(frozen=True)
class CableAngleParams(Params):
    """Two-axis cable-angle sensor at the upper lifting point (beyond the paper; :mod:`lgcf.sensors.cable_angle`,
    docs/sensors.md): a sample every ``period_s`` reaching the loop ``latency_s`` later, white noise
    ``noise_rad`` (1 sigma), quantisation step ``quantisation_rad``, a bias drawn with ``bias_rad`` (1 sigma)
    that drifts as a random walk of ``bias_walk_rad_rts`` rad/sqrt(s)."""

    period_s: float = num(0.002, 1e-4, 1, unit="s")
    latency_s: float = num(0.002, 0, 0.05, unit="s")
    noise_rad: float = num(math.radians(0.02), 0, 0.1, unit="rad")
    quantisation_rad: float = num(math.radians(0.005), 0, 0.01, unit="rad")
    bias_rad: float = num(math.radians(0.05), 0, 0.1, unit="rad")
    bias_walk_rad_rts: float = num(math.radians(0.001), 0, 0.01, unit="rad/s^0.5")


@dataclass(frozen=True)
class TelemetryParams(Params):
    """Rover telemetry over radio (beyond the paper; :mod:`lgcf.sensors.telemetry`, docs/sensors.md): the
    rover's field-frame acceleration and speed every ``period_s``, time-stamped at sampling, each with white
    noise, a bias drawn at the start (1 sigma) and a random-walk drift (per sqrt(s)); each packet arrives
    after a latency uniform in [``latency_min_s``, ``latency_max_s``] or is lost with ``loss_prob``."""

    period_s: float = num(0.01, 1e-3, 1, unit="s")
    accel_noise_mps2: float = num(0.05, 0, 10, unit="m/s^2")
    accel_bias_mps2: float = num(0.01, 0, 10, unit="m/s^2")
    accel_bias_walk_mps2_rts: float = num(0.001, 0, 1, unit="m/s^2/s^0.5")
    speed_noise_mps: float = num(0.01, 0, 10, unit="m/s")
    speed_bias_mps: float = num(0.01, 0, 10, unit="m/s")
    speed_bias_walk_mps_rts: float = num(0.001, 0, 1, unit="m/s/s^0.5")
    latency_min_s: float = num(0.01, 0, 1, unit="s")
    latency_max_s: float = num(0.03, 0, 1, unit="s", lo_field="latency_min_s")
    loss_prob: float = num(0.02, 0, 0.9)


@dataclass(frozen=True)
class FusionParams(Params):
    """Multi-rate, delay-aware fusion of vision, cable angle and telemetry (beyond the paper;
    :mod:`lgcf.estimation.fusion`, docs/sensors.md).

    Constant-acceleration rover with white jerk of PSD ``jerk_psd`` (m^2/s^5) and bias states; every sample
    is processed at its sampling instant among those that have arrived; one older than ``max_age_s`` on
    arrival is discarded. A sample beyond ``gate_sigma`` standard deviations is rejected; a sensor rejected
    for ``reject_s`` in a row, an angle reading repeated ``stuck_samples`` times, or a sensor whose removal
    moves the estimate by more than ``separation_sigma`` standard deviations (and the floors) for
    ``separation_s`` is excluded for the rest of the run."""

    jerk_psd: float = num(2.0, 0, 1e6, unit="m^2/s^5", lo_open=True)
    max_age_s: float = num(0.06, 0.001, 1, unit="s")
    gate_sigma: float = num(6.0, 0, 1e6, lo_open=True)
    reject_s: float = num(0.1, 0, 10, unit="s", lo_open=True)
    stuck_samples: int = num(25, 2, 10000, integer=True)
    separation_sigma: float = num(6.0, 0, 1e6, lo_open=True)
    separation_floor_m: float = num(0.005, 0, 10, unit="m")
    separation_floor_mps: float = num(0.03, 0, 10, unit="m/s")
    separation_floor_mps2: float = num(0.3, 0, 100, unit="m/s^2")
    separation_s: float = num(0.05, 0, 10, unit="s", lo_open=True)
