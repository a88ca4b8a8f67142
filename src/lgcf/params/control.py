"""Parameters of the control: the position loop and its controllers (Table 2, Eq. 19, Eq. 34, Sec. 2.2),
the drives' inner loops (Sec. 2, Fig. 3) and the safety supervisor.

Ranges are practical as well as physical: no value whose run would not fit a computer (an explicit law of
hundreds of free moves); docs/limits.md gives each range's reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..fields import choice, num, sub, vec
from .base import Params


@dataclass(frozen=True)
class MPCParams(Params):
    """Position-loop MPC of Eq. 19 (Table 2). Defaults: crane."""

    prediction_horizon: int = num(12, 1, 200, integer=True)
    control_horizon: int = num(2, 1, 8, integer=True, hi_field="prediction_horizon")
    q_state: tuple = vec((1e-5, 1e-5), 0, 1e12)
    q_output: float = num(10000.0, 0, 1e12, lo_open=True)
    r_input: float = num(0.08, 0, 1e12, lo_open=True)
    # Formulation options of the condensed QP (lgcf.position.formulation, docs/empc.md):
    tail: str = choice("lqr", ("lqr", "block"))
    # weight of the Riccati equation (Eq. 20) giving the terminal P and the tail gain K: the stage weight
    # Qy C'C + Q ("stage") or Q alone, as Eq. 20 is printed ("q")
    terminal_weight: str = choice("stage", ("stage", "q"))
    state_limits: str = choice("soft", ("soft", "hard", "none"))
    tail_state_limits: str = choice("none", ("soft", "hard", "none"))
    tail_input_limits: str = choice("none", ("soft", "hard", "none"))
    soft_penalty: float = num(1e9, 0, 1e15, lo_open=True)
    theta_margin_m: float = num(1.0, 0, 100, unit="m")


@dataclass(frozen=True)
class LQIParams(Params):
    """LQI weights of Eq. 34 on [e, v(k-1), integral of e]. Defaults: crane."""

    q: tuple = vec((40000.0, 1e-5, 1.0), 0, 1e12)
    r: float = num(0.1, 0, 1e12, lo_open=True)


@dataclass(frozen=True)
class PIParams(Params):
    """Position-loop PI: v_cmd = kp e + ki integral(e) with conditional-integration anti-windup (no feed-forward).

    Defaults are from a documented rule (see :mod:`lgcf.position.pi`): a crossover of ``kp`` rad/s on the
    integrating axis and the integral corner a decade below it.
    """

    kp_per_s: float = num(4.0, 0, 1000, unit="1/s", lo_open=True)
    ki_per_s2: float = num(0.4, 0, 1e4, unit="1/s^2")


@dataclass(frozen=True)
class PreviewParams(Params):
    """Preview MPC on the predicted rover trajectory (beyond the paper; :mod:`lgcf.position.preview`).

    Weights on the position error e (1/m^2), the speed error w (s^2/m^2) and the acceleration correction du
    (s^4/m^2); ``control_horizon`` free moves, the last held to ``prediction_horizon``; ``error_range_m``
    bounds the tracking error the explicit law covers (beyond it the safe law takes over).
    The acceleration limit is the axis's ``accel_limit_mps2`` (the paper's 1.558 / 2.608 m/s^2), although the
    drives deliver only 1.33 / 1.28 m/s^2 (:func:`lgcf.params.derived.drive_accel_limit_mps2`): planning with
    the drives' limit tracked worse (max dP 0.60 m against 0.18 m on path 2 at drive fidelity, measured),
    since a saturated speed loop keeps pushing while a plan capped below it gives up acceleration.
    """

    prediction_horizon: int = num(20, 1, 400, integer=True)
    control_horizon: int = num(2, 1, 8, integer=True, hi_field="prediction_horizon")
    q_output: float = num(1000.0, 0, 1e12, lo_open=True)
    q_speed: float = num(10.0, 0, 1e12)
    r_input: float = num(0.08, 0, 1e12, lo_open=True)
    soft_penalty: float = num(1e9, 0, 1e15, lo_open=True)
    error_range_m: float = num(2.0, 0, 100, unit="m", lo_open=True)
    speed_error_limit_mps: float = num(0.2, 0, 100, unit="m/s", lo_open=True)


@dataclass(frozen=True)
class AxisLoopParams(Params):
    """Controller tuning of one axis."""

    mpc: MPCParams = sub(MPCParams)
    lqi: LQIParams = sub(LQIParams)
    pi: PIParams = sub(PIParams)
    preview: PreviewParams = sub(PreviewParams)


def crane_loop() -> AxisLoopParams:
    return AxisLoopParams()


def trolley_loop() -> AxisLoopParams:
    return AxisLoopParams(mpc=MPCParams(prediction_horizon=6), lqi=LQIParams(q=(10000.0, 1e-5, 1.0)))


@dataclass(frozen=True)
class PositionLoopParams(Params):
    """Position loop (Sec. 2.2, 4.2): sampling time, per-axis tuning, kinematic speed-loop model.

    ``speed_loop_tau_s`` is the first-order lag used for the speed loop at kinematic fidelity; 0 means ideal
    (the axis speed equals the command of Eq. 13-14 at once). At drive fidelity the speed command is kept
    within ``command_band_mps`` of the drive's measured speed before the limits of Eq. 17-18 (anti-windup of
    the position loop; 0 = off). ``command_delay_steps`` d: the speed command v(k) computed at t_k becomes the
    drives' speed reference at t_k+d (0: at once, as Eq. 15-16's X(k+1) = X(k) + v(k) Ts model it; 1: one step
    later, Eq. 12's n_ref(k+1) = k v(k) read as a delay), at both fidelities.
    """

    Ts: float = num(0.005, 1e-3, 1, unit="s")
    speed_loop_tau_s: float = num(0.0, 0, 10, unit="s")
    command_delay_steps: int = num(0, 0, 10, integer=True)
    command_band_mps: float = num(0.1, 0, 100, unit="m/s")
    crane: AxisLoopParams = sub(crane_loop)
    trolley: AxisLoopParams = sub(trolley_loop)


@dataclass(frozen=True)
class DriveParams(Params):
    """Inner loops and drive-train details of Sec. 2 / Fig. 3 that the paper leaves open (see docs/drive.md).

    The PWM carrier period equals ``SensorParams.drive_period_s`` (10 kHz, one update per carrier period).
    Gains follow from the bandwidths by the rule in :mod:`lgcf.drive.tuning`. ``field_weakening`` is 1 (on)
    or 0 (off: i_d* = 0 at every speed). ``adhesion_scale`` multiplies mu_j of Eq. 8 (1 = dry rail).
    ``accel_feedforward`` is 1 (on: in the closed loop the speed reference ramps over each position step and
    the speed PI gets the current Newton's law asks for along it) or 0 (off: the reference steps and is held,
    the PI alone; the paper's loop). ``torque_limit`` caps the speed PI's i_q* at T_out / k_t with T_out =
    min(T_e, T_j) of Eq. 10 (``eq10``, the paper: 123 N m for the crane motor) or only at the Eq. 7 current
    limit times ``current_limit_margin`` (``current``: 127.3 N m). ``disturbance_observer`` is 1 (on: the
    speed loop adds the load-torque deviation a disturbance observer of bandwidth ``observer_bandwidth_radps``
    estimates from the nominal drive train, :func:`lgcf.drive.sync.observer_step`) or 0 (off: the PI alone,
    the paper's loop). ``rated_overshoot`` is the drive's rated overshoot of a speed or acceleration limit,
    a fraction of the limit: the physical axis counts as past its speed or acceleration limit only beyond it
    (:func:`lgcf.analysis.metrics.axis_violations`, docs/duty.md). ``bus_windows_s`` are the two moving
    windows over which the DC bus's regenerated power and current are also reported (docs/duty.md: 1 ms the
    DC-link capacitor's time scale, 10 ms the braking chopper's and resistor's), each rounded to ten
    sub-blocks of whole drive ticks.
    """

    current_bandwidth_radps: float = num(2 * math.pi * 300.0, 1, 1e5, unit="rad/s")
    speed_bandwidth_radps: float = num(2 * math.pi * 10.0, 0.1, 1e4, unit="rad/s")
    speed_integral_ratio: float = num(0.25, 0, 1)
    speed_filter_radps: float = num(2 * math.pi * 80.0, 1, 1e6, unit="rad/s")
    field_weakening: int = num(1, 0, 1, integer=True)
    voltage_margin: float = num(0.95, 0.5, 1)
    current_limit_margin: float = num(0.98, 0.5, 1)
    dead_time_s: float = num(0.0, 0, 1e-5, unit="s")
    friction_smoothing_mps: float = num(0.01, 0, 1, unit="m/s", lo_open=True)
    adhesion_scale: float = num(1.0, 0, 10, lo_open=True)
    accel_feedforward: int = num(1, 0, 1, integer=True)
    torque_limit: str = choice("eq10", ("eq10", "current"))
    disturbance_observer: int = num(0, 0, 1, integer=True)
    observer_bandwidth_radps: float = num(2 * math.pi * 40.0, 1, 1e4, unit="rad/s")
    rated_overshoot: float = num(0.02, 0, 1)
    bus_windows_s: tuple = vec((1e-3, 1e-2), 1e-5, 10, unit="s", length=2)


@dataclass(frozen=True)
class SupervisorParams(Params):
    """Safety supervisor (:mod:`lgcf.safety.supervisor`): vision gating, loss-of-tracking limits, the rover
    watchdog (:mod:`lgcf.safety.watchdog`), stop.

    The watchdog trips when the newest accepted sample of a rover sensor in use is older than its
    ``<sensor>_stale_s`` (``vision_stale_s``, ``cable_angle_stale_s``, ``telemetry_stale_s``) or the rover
    estimate's position standard deviation exceeds ``estimate_sigma_limit_m`` (the preview controllers' estimate;
    without frames the vision-only estimate passes 1.25 m after about 2.8 s of dead reckoning).
    The controlled stop decelerates each axis at the smaller of its ``accel_limit_mps2`` and
    ``stop_accel_fraction`` times what its drives can deliver (:func:`lgcf.params.derived.drive_accel_limit_mps2`).
    """

    enabled: int = num(1, 0, 1, integer=True)
    tracking_error_limit_m: float = num(2.0, 0, 1000, unit="m", lo_open=True)
    error_rate_limit_mps: float = num(1.5, 0, 1000, unit="m/s", lo_open=True)
    rate_window_s: float = num(0.2, 0, 10, unit="s", lo_open=True)
    outlier_gate_m: float = num(0.1, 0, 1000, unit="m", lo_open=True)
    max_rejected: int = num(3, 0, 1000, integer=True)
    fit_frames: int = num(10, 2, 1000, integer=True)
    coast_limit_s: float = num(2.5, 0, 60, unit="s")
    stop_accel_fraction: float = num(0.9, 0, 1, lo_open=True)
    skew_warning_m: float = num(0.02, 0, 10, unit="m", lo_open=True)
    skew_stop_m: float = num(0.05, 0, 10, unit="m", lo_open=True, lo_field="skew_warning_m")
    vision_stale_s: float = num(3.0, 0, 3600, unit="s", lo_open=True)
    cable_angle_stale_s: float = num(3.0, 0, 3600, unit="s", lo_open=True)
    telemetry_stale_s: float = num(3.0, 0, 3600, unit="s", lo_open=True)
    estimate_sigma_limit_m: float = num(1.25, 0, 1000, unit="m", lo_open=True)
