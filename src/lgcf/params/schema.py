"""Frozen parameter dataclasses with the paper's values as defaults (Table 1, Table 2, Eq. 34, Sec. 2.1, 4.1).

Every field is declared with :mod:`lgcf.fields` (type, range, unit, allowed values); construction validates
type, finiteness and range and raises :class:`ParameterError` naming the field, so a bad TOML file never
yields a half-built object. Ranges are physical and practical: what real drives, motors, sensors and
facilities have, with a wide margin, and no value whose run would not fit a computer (a drive period of
1e-9 s, an explicit law of hundreds of free moves); docs/limits.md gives each range's reason.
All values are SI (m, s, kg, rad, V, A, N m); the only non-SI field, ``rated_speed_rpm``, is the paper's
nameplate value and is converted by :attr:`MotorParams.rated_speed_radps`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from ..fields import FieldError, build, check_fields, check_keys, choice, flag, num, sub, vec


class ParameterError(FieldError):
    """A parameter has the wrong type, is not finite, is out of range, or is unknown."""


class Params:
    """Mixin: validation on construction, conversion to/from nested dicts with unknown-key checks."""

    def __post_init__(self):
        check_fields(self, "", ParameterError)

    def to_dict(self) -> dict:
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = v.to_dict() if isinstance(v, Params) else (list(v) if isinstance(v, tuple) else v)
        return out

    @classmethod
    def from_dict(cls, data: dict, prefix: str = "", base=None):
        """Build from a (partial) nested dict; missing keys keep the defaults of ``base`` (or the class)."""
        if not isinstance(data, dict):
            raise ParameterError(f"{prefix.rstrip('.') or 'parameters'}: must be a table, got {data!r}")
        base = base if base is not None else cls()
        known = sorted(f.name for f in fields(cls))
        check_keys(prefix, data, known, error=ParameterError)
        values = {}
        for name in known:
            current = getattr(base, name)
            if name not in data:
                values[name] = current
            elif isinstance(current, Params):
                values[name] = type(current).from_dict(data[name], f"{prefix}{name}.", current)
            else:
                values[name] = data[name]
        return build(cls, values, prefix, ParameterError)


@dataclass(frozen=True)
class MotorParams(Params):
    """One surface-mounted PMSM (Table 1). Defaults: crane motor x."""

    dc_bus_v: float = num(380.0, 10, 2000, unit="V")
    rated_current_a: float = num(63.0, 0.1, 2000, unit="A")
    inductance_h: float = num(0.0083, 1e-6, 1, unit="H")
    resistance_ohm: float = num(0.376, 1e-4, 100, unit="ohm")
    flux_wb: float = num(0.9720, 1e-3, 100, unit="Wb")
    inertia_kgm2: float = num(0.2026, 1e-6, 100, unit="kg m^2")
    pole_pairs: int = num(1, 1, 64, integer=True)
    damping_nms: float = num(0.00464, 0, 100, unit="N m s/rad")
    rated_speed_rpm: float = num(2500.0, 10, 1e5, unit="rpm")
    rated_torque_nm: float = num(123.0, 0.01, 1e5, unit="N m")

    @property
    def rated_speed_radps(self) -> float:
        """Rated mechanical speed in rad/s."""
        return self.rated_speed_rpm * 2 * math.pi / 60

    @property
    def current_limit_a(self) -> float:
        """Stator current magnitude limit sqrt(2) I_N of Eq. 7, A."""
        return math.sqrt(2) * self.rated_current_a

    @property
    def voltage_limit_v(self) -> float:
        """Stator voltage magnitude limit Udc/sqrt(3) of Eq. 7, V."""
        return self.dc_bus_v / math.sqrt(3)

    @property
    def torque_constant_nm_per_a(self) -> float:
        """k_t = 1.5 P_n psi_f, N m per A of i_q."""
        return 1.5 * self.pole_pairs * self.flux_wb


def crane_motor() -> MotorParams:
    """Table 1, motors x (1-4)."""
    return MotorParams()


def trolley_motor() -> MotorParams:
    """Table 1, motors y (1, 2)."""
    return MotorParams(
        rated_current_a=20.0, inductance_h=0.0024, resistance_ohm=0.369, flux_wb=0.8815,
        inertia_kgm2=0.0182, damping_nms=0.003, rated_torque_nm=37.4,
    )


@dataclass(frozen=True)
class AxisParams(Params):
    """One moving axis (crane = X, trolley = Y) with its drive train and controller limits (Sec. 2.1, Eq. 17-18).

    ``speed_limit_mps``, ``accel_limit_mps2`` and ``travel_m`` are the position-loop constraints of Eq. 17-18;
    they default to the paper's stated values, not to the derived ones (see :mod:`lgcf.params.derived`).
    ``travel_margin_m``: the commanded position keeps this distance from the ends of travel, so that the
    physical axis, which follows its command with the speed loop's small lag, stays inside +/- travel_m.
    """

    mass_kg: float = num(12000.0, 1, 1e10, unit="kg")
    n_motors: int = num(4, 1, 16, integer=True)
    wheel_radius_m: float = num(0.2, 0.01, 5, unit="m")
    gear_ratio: float = num(10.0, 0.1, 1000)
    rolling_friction: float = num(0.05, 0, 1)
    design_speed_mps: float = num(5.0, 0.01, 100, unit="m/s")
    travel_m: float = num(40.0, 0.1, 1000, unit="m")
    travel_margin_m: float = num(0.01, 0, 1, unit="m")
    speed_limit_mps: float = num(5.0, 0.01, 100, unit="m/s")
    accel_limit_mps2: float = num(1.558, 0.01, 100, unit="m/s^2")
    motor: MotorParams = sub(crane_motor)


def crane_axis() -> AxisParams:
    return AxisParams()


def trolley_axis() -> AxisParams:
    return AxisParams(
        mass_kg=2000.0, n_motors=2, design_speed_mps=3.5, travel_m=10.0, speed_limit_mps=3.5,
        accel_limit_mps2=2.608, motor=trolley_motor(),
    )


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
    the paper's loop).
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


@dataclass(frozen=True)
class RoverParams(Params):
    """The crewed lunar rover and the cable (Sec. 4.1, Eq. 35-40)."""

    max_speed_mps: float = num(4.0, 0.01, 100, unit="m/s")
    max_accel_mps2: float = num(1.0, 0.01, 100, unit="m/s^2")
    accel_snr_db: float = num(20.0, -100, 1000, unit="dB")
    cable_height_m: float = num(10.0, 0.1, 1000, unit="m")
    mass_kg: float = num(700.0, 1, 1e5, unit="kg")
    cable_mass_kgpm: float = num(0.4, 0, 100, unit="kg/m")
    cable_damping_ratio: float = num(0.02, 0, 1, lo_open=True)
    compensated_fraction: float = num(5 / 6, 0, 1, lo_open=True)
    drawbar_pull_factor: float = num(0.8, 0, 100, lo_open=True)
    wheel_load_fraction: float = num(1 / 6, 0, 1, lo_open=True)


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


@dataclass(frozen=True)
class SupervisorParams(Params):
    """Safety supervisor (:mod:`lgcf.safety.supervisor`): vision gating, loss-of-tracking limits, stop.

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


SYNC_SCHEMES = ("independent", "master-slave", "cross-coupled")
RAILS = ("left", "right")


@dataclass(frozen=True)
class BridgeParams(Params):
    """The crane bridge as a planar rigid body on two rails (beyond the paper; :mod:`lgcf.plant.bridge`,
    docs/skew.md).

    ``model``: ``rigid`` (the paper: one body, its motors' shafts coupled, equal loads) or ``planar`` (two
    end trucks at x_left, x_right on rails ``2 trolley.travel_m + span_clearance_m`` apart, each with half
    the crane's motors, every motor on its own wheel; the trolley one body on two wheels of its own). The
    crane axis's ``mass_kg`` is everything its motors move (the paper's gross load): the bridge's own mass
    is that minus the trolley's, its yaw inertia about the vertical ``yaw_inertia_kgm2``. ``cable_force_n``
    is the cable's pull on the trolley (the compensated part of the rover's weight). Guide flanges touch
    the rail when an end truck's yaw, over its ``wheelbase_m``, closes ``flange_clearance_m``: a stiff,
    dissipative lateral contact (``flange_stiffness_n_per_m``, ``flange_damping_ns_per_m``).

    True plant only (the controllers assume nominal wheels and dry rails): the wheels' diameter offsets
    from 2 wheel_radius_m (crane: left truck's two motors, then the right's; defaults at a +/-0.5 mm
    tolerance on 400 mm, the worst sign pattern), each rail's adhesion and rolling-friction scale, and a
    patch on one rail (``patch_rail``) from ``patch_from_m`` to ``patch_to_m`` in X whose adhesion and
    rolling friction are scaled (a wet or dusty patch).

    ``sync`` chooses the crane's synchronisation: per-truck speed loops on one reference
    (``independent``, the paper's assumption), ``master-slave`` (the right truck's motors take the left
    truck's current reference: torque following) or ``cross-coupled`` (the skew measured by the two
    scales is fed back to both trucks' speed references through a PI of gain ``skew_gain_per_s`` and
    integral gain ``skew_integral_ratio`` skew_gain_per_s^2, and to their current references through a PD
    of gains ``skew_current_gain_a_per_m``, ``skew_current_damping_as_per_m``).
    """

    model: str = choice("rigid", ("rigid", "planar"))
    sync: str = choice("cross-coupled", SYNC_SCHEMES)
    span_clearance_m: float = num(2.0, 0, 100, unit="m")
    yaw_inertia_kgm2: float = num(4.0e5, 1, 1e12, unit="kg m^2")
    wheelbase_m: float = num(4.0, 0.1, 100, unit="m")
    flange_clearance_m: float = num(0.01, 1e-4, 0.5, unit="m")
    flange_stiffness_n_per_m: float = num(1e8, 1e3, 1e10, unit="N/m")
    flange_damping_ns_per_m: float = num(1e6, 0, 1e9, unit="N s/m")
    cable_force_n: float = num(8000.0, 0, 1e7, unit="N")
    crane_wheel_diameter_offsets_m: tuple = vec((5e-4, 5e-4, -5e-4, -5e-4), -0.02, 0.02, unit="m")
    trolley_wheel_diameter_offsets_m: tuple = vec((5e-4, -5e-4), -0.02, 0.02, unit="m")
    rail_adhesion_scales: tuple = vec((1.0, 1.0), 1e-3, 10)
    rail_friction_scales: tuple = vec((1.0, 1.0), 0, 10)
    patch_rail: str = choice("none", ("none", *RAILS))
    patch_from_m: float = num(-5.0, -1000, 1000, unit="m")
    patch_to_m: float = num(5.0, -1000, 1000, unit="m", lo_field="patch_from_m")
    patch_adhesion_scale: float = num(0.3, 1e-3, 10)
    patch_friction_scale: float = num(1.5, 0, 10)
    skew_gain_per_s: float = num(20.0, 0, 1000, unit="1/s")
    skew_integral_ratio: float = num(0.25, 0, 10)
    skew_current_gain_a_per_m: float = num(15000.0, 0, 1e7, unit="A/m")
    skew_current_damping_as_per_m: float = num(1500.0, 0, 1e6, unit="A s/m")

    @property
    def planar(self) -> bool:
        return self.model == "planar"


@dataclass(frozen=True)
class FacilityParams(Params):
    """Everything lgcf needs: both axes, the position loop, the sensors and the rover."""

    gravity_mps2: float = num(9.81, 0.1, 100, unit="m/s^2")
    crane: AxisParams = sub(crane_axis)
    trolley: AxisParams = sub(trolley_axis)
    position_loop: PositionLoopParams = sub(PositionLoopParams)
    sensors: SensorParams = sub(SensorParams)
    drive: DriveParams = sub(DriveParams)
    rover: RoverParams = sub(RoverParams)
    estimator: EstimatorParams = sub(EstimatorParams)
    cable_angle: CableAngleParams = sub(CableAngleParams)
    telemetry: TelemetryParams = sub(TelemetryParams)
    fusion: FusionParams = sub(FusionParams)
    supervisor: SupervisorParams = sub(SupervisorParams)
    bridge: BridgeParams = sub(BridgeParams)
    plant: tuple = ()  # the true plant's departures from the nominal: sorted (dotted key, value) pairs

    def __post_init__(self):
        super().__post_init__()
        pairs = tuple(sorted((str(k), v) for k, v in dict(self.plant).items()))
        for key, _ in pairs:
            check_plant_key(key)
        object.__setattr__(self, "plant", pairs)
        if pairs:
            self.plant_params()  # validates the values

    def axis(self, name: str) -> AxisParams:
        """The axis called ``crane`` or ``trolley``."""
        return getattr(self, _axis_name(name))

    def loop(self, name: str) -> AxisLoopParams:
        """Controller tuning of the axis called ``crane`` or ``trolley``."""
        return getattr(self.position_loop, _axis_name(name))

    def plant_params(self) -> FacilityParams:
        """The true plant: these (nominal) parameters with the ``plant`` overrides applied. The controllers
        (inner loops, feed-forward, position loop, estimator) read the nominal set, the simulated plant
        this one; with no overrides the two are equal."""
        if not self.plant:
            return self
        base = FacilityParams(**{f.name: getattr(self, f.name) for f in fields(self) if f.name != "plant"})
        try:
            return with_values(base, dict(self.plant))
        except ParameterError as exc:
            raise ParameterError(f"plant.{exc}") from None

    def to_dict(self) -> dict:
        out = super().to_dict()
        out["plant"] = nested(dict(self.plant))
        return out

    @classmethod
    def from_dict(cls, data: dict, prefix: str = "", base=None):
        """As :meth:`Params.from_dict`; a ``plant`` table holds the true plant's overrides with the nominal's
        keys (e.g. ``[plant.crane] mass_kg = 14000``), merged into those of ``base``."""
        if not isinstance(data, dict) or "plant" not in data:
            return super().from_dict(data, prefix, base)
        data = dict(data)
        plant_table = data.pop("plant")
        if not isinstance(plant_table, dict):
            raise ParameterError(f"{prefix}plant: must be a table, got {plant_table!r}")
        params = super().from_dict(data, prefix, base)
        pairs = {**dict(params.plant), **flat_keys(plant_table)}
        return FacilityParams(**{f.name: getattr(params, f.name) for f in fields(params) if f.name != "plant"},
                              plant=tuple(pairs.items()))


AXES = ("crane", "trolley")


# what the ``plant`` overrides may set: the physical quantities of the axes, their motors and the kinematic
# speed-loop lag; not the motor count (the arrays' structure) nor the controllers' limits and tuning
PLANT_AXIS_KEYS = ("mass_kg", "wheel_radius_m", "gear_ratio", "rolling_friction", "travel_m")
PLANT_MOTOR_KEYS = ("dc_bus_v", "inductance_h", "resistance_ohm", "flux_wb", "inertia_kgm2", "damping_nms")
PLANT_KEYS = (tuple(f"{a}.{k}" for a in ("crane", "trolley") for k in PLANT_AXIS_KEYS)
              + tuple(f"{a}.motor.{k}" for a in ("crane", "trolley") for k in PLANT_MOTOR_KEYS)
              + ("gravity_mps2", "drive.adhesion_scale", "position_loop.speed_loop_tau_s"))


def check_plant_key(key: str) -> None:
    """Refuse a ``plant`` override that is not a physical quantity of the plant (:data:`PLANT_KEYS`)."""
    if key not in PLANT_KEYS:
        raise ParameterError(f"plant.{key}: not a plant quantity (allowed: {', '.join(PLANT_KEYS)})")


def flat_keys(data: dict, prefix: str = "") -> dict:
    """Nested tables as dotted-path values: {"a": {"b": 1}} -> {"a.b": 1} (the inverse of :func:`nested`)."""
    out = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(flat_keys(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _axis_name(name: str) -> str:
    if name not in AXES:
        raise ParameterError(f"axis = {name!r}: must be one of {', '.join(AXES)}")
    return name


def nested(values: dict) -> dict:
    """Dotted-path values as nested tables: {"a.b": 1} -> {"a": {"b": 1}}."""
    data = {}
    for path, v in values.items():
        node = data
        *head, last = path.split(".")
        for key in head:
            node = node.setdefault(key, {})
        node[last] = v
    return data


def with_values(params: Params, values: dict):
    """A copy of ``params`` with dotted-path overrides, e.g. ``{"crane.mass_kg": 14000.0}``; validated."""
    return type(params).from_dict(nested(values), base=params)


def with_plant_values(params: FacilityParams, values: dict) -> FacilityParams:
    """A copy of ``params`` whose true plant departs from the nominal by the dotted-path ``values`` (merged
    into its ``plant`` overrides; keys of :data:`PLANT_KEYS`); the nominal is unchanged. Validated."""
    return FacilityParams.from_dict({"plant": nested(values)}, base=params)
