"""The drive kernel's arrays from the facility's parameters (:func:`build_drive`), and their container.

:func:`build_drive` marshals a :class:`lgcf.params.FacilityParams` into the kernel's arrays (layouts in
:mod:`lgcf.layout`): the true plant's parameters (:meth:`FacilityParams.plant_params`) into ``motor_params``,
``axis_params`` and the planar bridge's arrays, the nominal's into ``motor_nominal``, ``axis_nominal`` (gains
from :func:`lgcf.drive.tuning.drive_gains`), the sensors' and drives' settings into ``config``, and the
initial state. :class:`DriveArrays` holds them in kernel order and maps the run's axes to kernel rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..choices import PWM_MODES
from ..drive.tuning import drive_gains
from ..errors import LgcfError
from ..jit import kernel
from ..layout import (
    AD_N,
    AD_WIN,
    AI_LOAD_TORQUE,
    AI_N,
    AI_SCALE_VALID,
    AP_ADH_SCALE,
    AP_B_TOT,
    AP_BUS_COUNT,
    AP_COUNT,
    AP_FF_INERTIA,
    AP_FIRST,
    AP_G,
    AP_J_TOT,
    AP_K,
    AP_KI_W,
    AP_KP_W,
    AP_MASS,
    AP_MU,
    AP_N,
    AP_PN,
    AP_POSITION_AXIS,
    AP_V_SMOOTH,
    AS_N,
    AS_OMEGA,
    AS_OMEGA_FILT,
    AS_POS,
    AS_POS_MEAS,
    AS_SPEED,
    BUS_RING,
    BUS_WINDOWS,
    CF_ACCEL_FF,
    CF_BUS_SUB_TICKS,
    CF_DEAD_TIME,
    CF_DELAY,
    CF_DOB,
    CF_DOB_BW,
    CF_DOB_GAIN,
    CF_DRIVE_PERIOD_S,
    CF_ENC_COUNT,
    CF_FW,
    CF_I_MARGIN,
    CF_KD_SKEW_I,
    CF_KI_SKEW,
    CF_KP_SKEW,
    CF_KP_SKEW_I,
    CF_N,
    CF_PWM,
    CF_SCALE_EVERY,
    CF_SIG_I,
    CF_SIG_OMEGA,
    CF_SIG_THETA,
    CF_SIG_X,
    CF_SPAN,
    CF_SPEED_DELAYED,
    CF_SPEED_FILTER,
    CF_SYNC,
    CF_TROLLEY_MASS,
    CF_U_MARGIN,
    DL_N,
    DL_OMEGA,
    GS_N,
    MC_N,
    MD_N,
    MI_ENABLE,
    MI_ENCODER_VALID,
    MI_N,
    MI_TORQUE_SCALE,
    MP_AXIS,
    MP_DECAY,
    MP_IMAX,
    MP_IQ_MAX,
    MP_KI_I,
    MP_KP_I,
    MP_KT,
    MP_L,
    MP_N,
    MP_PN,
    MP_PSI,
    MP_R,
    MP_UDC,
    MS_N,
    SC_N,
    WIN_I_PEAK,
    WIN_N,
    WIN_P_PEAK,
)
from ..params.derived import iq_limit_a
from ..params.schema import AXES, RAILS, SYNC_SCHEMES, FacilityParams
from ..plant import bridge as br
from ..sensors.axis import count_angle_rad


@dataclass
class DriveArrays:
    """The kernel's arrays for one set of axes (layouts in :mod:`lgcf.layout`), in kernel order."""

    motor_state: np.ndarray
    axis_state: np.ndarray
    delay_line: np.ndarray
    global_state: np.ndarray
    motor_diag: np.ndarray
    axis_diag: np.ndarray
    motor_input: np.ndarray
    axis_input: np.ndarray
    scratch: np.ndarray
    motor_params: np.ndarray
    axis_params: np.ndarray
    motor_nominal: np.ndarray
    axis_nominal: np.ndarray
    config: np.ndarray
    motor_scratch: np.ndarray
    wheels: np.ndarray
    sides: np.ndarray
    bridge: np.ndarray
    bridge_state: np.ndarray
    axes: tuple

    def kernel_args(self) -> tuple:
        """The arrays in kernel order (positions ``D_*``), of numba type :data:`lgcf.layout.DRIVE_ARRAYS_TYPE`."""
        return (self.motor_state, self.axis_state, self.delay_line, self.global_state, self.motor_diag,
                self.axis_diag, self.motor_input, self.axis_input, self.scratch, self.motor_params,
                self.axis_params, self.motor_nominal, self.axis_nominal, self.config, self.motor_scratch,
                self.wheels, self.sides, self.bridge, self.bridge_state)

    @property
    def n_motors(self) -> int:
        return self.motor_state.shape[0]

    @property
    def planar(self) -> bool:
        """True with per-wheel shafts and the planar bridge (the crane's end trucks two kernel axes)."""
        return self.wheels.shape[0] > 0

    def groups_of(self, axis: str) -> list[int]:
        """Kernel axes (rows of the axis arrays) of ``axis``: itself, or a planar bridge's two end trucks."""
        p = self.axes.index(axis)
        return [g for g in range(self.axis_state.shape[0]) if int(self.axis_params[g, AP_POSITION_AXIS]) == p]

    def motors_of(self, axis: str) -> range:
        """Rows of the motor arrays that belong to ``axis``."""
        groups = self.groups_of(axis)
        first = int(self.axis_params[groups[0], AP_FIRST])
        return range(first, first + sum(int(self.axis_params[g, AP_COUNT]) for g in groups))

    def motor_axis_names(self) -> list[str]:
        """The axis name of every motor row."""
        return [self.axes[int(self.axis_params[int(g), AP_POSITION_AXIS])] for g in self.motor_params[:, MP_AXIS]]



@kernel(error_model="numpy", inline="always")
def axis_mean(axis_state, axis_params, axis_input, p, column, valid_scales):
    """Mean of ``axis_state[:, column]`` over the kernel axes of position axis p (an axis, or a planar
    bridge's end trucks); with ``valid_scales`` over those whose scale works (all if none does)."""
    total, count = 0.0, 0
    for pass_ in range(2):
        for g in range(axis_state.shape[0]):
            if int(axis_params[g, AP_POSITION_AXIS]) != p:
                continue
            if pass_ == 0 and valid_scales and axis_input[g, AI_SCALE_VALID] == 0.0:
                continue
            total = axis_state[g, column] if count == 0 else total + axis_state[g, column]
            count += 1
        if count > 0:
            break
    return total / count


def kernel_groups(params: FacilityParams, axes) -> list[tuple[int, int, int]]:
    """The kernel's axes as (axis index in ``axes``, motor count, rail: 0 left, 1 right, -1 none): one per
    axis, or with the planar bridge (``bridge.model = "planar"``) the crane's two end trucks, each with half
    its motors."""
    groups = []
    for p, name in enumerate(axes):
        n = params.axis(name).n_motors
        if params.bridge.planar and name == "crane":
            groups += [(p, n // 2, 0), (p, n // 2, 1)]
        else:
            groups.append((p, n, -1))
    return groups


def parameter_arrays(params: FacilityParams, nominal: FacilityParams, axes) -> tuple:
    """``(motor_params, axis_params)`` rows of ``axes``' kernel axes (:func:`kernel_groups`; layouts MP_*,
    AP_*) with the physical values of ``params``; the controller's columns (MP_KP_I, MP_KI_I, MP_IMAX,
    AP_KP_W, AP_KI_W, AP_FF_INERTIA) come from ``nominal`` (:func:`lgcf.drive.tuning.drive_gains`), so that
    the plant and the nominal arrays differ only where the plant departs from the nominal. An end truck's
    row carries its share of the axis (mass, rotors) for the feed-forward and the friction it expects."""
    s, d = nominal.sensors, nominal.drive
    groups = kernel_groups(params, axes)
    mp = np.zeros((sum(n for _, n, _ in groups), MP_N))
    ap = np.zeros((len(groups), AP_N))
    first = 0
    for a, (p, count, rail) in enumerate(groups):
        name = axes[p]
        ax, ax_nom = params.axis(name), nominal.axis(name)
        share = count / ax.n_motors
        mot = ax.motor
        g = drive_gains(ax_nom, d, s.drive_period_s)
        rows = slice(first, first + count)
        mp[rows, MP_R] = mot.resistance_ohm
        mp[rows, MP_L] = mot.inductance_h
        mp[rows, MP_PSI] = mot.flux_wb
        mp[rows, MP_PN] = mot.pole_pairs
        mp[rows, MP_KT] = mot.torque_constant_nm_per_a
        mp[rows, MP_IMAX] = ax_nom.motor.current_limit_a
        mp[rows, MP_IQ_MAX] = iq_limit_a(ax_nom, d, nominal.gravity_mps2)
        mp[rows, MP_UDC] = mot.dc_bus_v
        mp[rows, MP_KP_I] = g.kp_current_v_per_a
        mp[rows, MP_KI_I] = g.ki_current_v_per_as
        mp[rows, MP_AXIS] = a
        mp[rows, MP_DECAY] = math.exp(-mot.resistance_ohm * s.drive_period_s / mot.inductance_h)
        k = ax.gear_ratio / ax.wheel_radius_m
        # with the planar bridge the wheels also carry the cable's pull: their rolling friction sees it
        cable_kg = params.cable_force_n / params.gravity_mps2 if params.bridge.planar else 0.0
        ap[a, AP_MASS] = (ax.mass_kg + cable_kg) * share if cable_kg else ax.mass_kg * share
        ap[a, AP_K] = k
        ap[a, AP_MU] = ax.rolling_friction
        ap[a, AP_G] = params.gravity_mps2
        ap[a, AP_V_SMOOTH] = d.friction_smoothing_mps
        ap[a, AP_ADH_SCALE] = params.drive.adhesion_scale
        ap[a, AP_J_TOT] = count * mot.inertia_kgm2
        ap[a, AP_B_TOT] = count * mot.damping_nms
        ap[a, AP_FIRST] = first
        ap[a, AP_COUNT] = count
        ap[a, AP_POSITION_AXIS] = p
        ap[a, AP_BUS_COUNT] = ax.n_motors if rail <= 0 else 0
        ap[a, AP_PN] = mot.pole_pairs
        ap[a, AP_KP_W] = g.kp_speed_a_per_radps
        ap[a, AP_KI_W] = g.ki_speed_a_per_rad
        k_nom = ax_nom.gear_ratio / ax_nom.wheel_radius_m
        ap[a, AP_FF_INERTIA] = (ax_nom.mass_kg * share + count * ax_nom.motor.inertia_kgm2 * k_nom**2) / k_nom
        first += count
    return mp, ap


def bridge_arrays(plant: FacilityParams, axes, mp: np.ndarray, ap: np.ndarray, speed0: np.ndarray,
                  position0: np.ndarray) -> tuple:
    """``(wheels, sides, bridge, bridge_state)`` of :mod:`lgcf.plant.bridge` for the planar bridge with the true
    plant ``plant`` (empty rows for the rigid model)."""
    b = plant.bridge
    bridge = np.zeros(br.BR_N)
    bridge_state = np.zeros(br.BS_N)
    if not b.planar:
        return np.zeros((0, br.WH_N)), np.zeros((0, br.SD_N)), bridge, bridge_state
    crane, trolley = plant.crane, plant.trolley
    if crane.n_motors % 2 or len(b.crane_wheel_diameter_offsets_m) != crane.n_motors \
            or len(b.trolley_wheel_diameter_offsets_m) != trolley.n_motors:
        raise LgcfError(f"bridge.model = 'planar': needs an even crane.n_motors and one wheel-diameter offset per "
                        f"motor (crane {crane.n_motors}: {len(b.crane_wheel_diameter_offsets_m)} given; trolley "
                        f"{trolley.n_motors}: {len(b.trolley_wheel_diameter_offsets_m)} given)")
    bridge[br.BR_SPAN] = br.rail_span_m(plant)
    bridge[br.BR_MASS] = crane.mass_kg - trolley.mass_kg
    if bridge[br.BR_MASS] <= 0.0:
        raise LgcfError(f"bridge.model = 'planar': crane.mass_kg = {crane.mass_kg:g} must exceed trolley.mass_kg "
                        f"= {trolley.mass_kg:g} (the crane's mass is everything its motors move)")
    bridge[br.BR_YAW_INERTIA] = b.yaw_inertia_kgm2
    bridge[br.BR_TROLLEY_MASS] = trolley.mass_kg
    bridge[br.BR_CABLE] = plant.cable_force_n
    bridge[br.BR_G] = plant.gravity_mps2
    bridge[br.BR_WHEELBASE] = b.wheelbase_m
    bridge[br.BR_CLEARANCE] = b.flange_clearance_m
    bridge[br.BR_K_FLANGE] = b.flange_stiffness_n_per_m
    bridge[br.BR_C_FLANGE] = b.flange_damping_ns_per_m
    bridge[br.BR_PATCH_RAIL] = RAILS.index(b.patch_rail) if b.patch_rail in RAILS else -1
    bridge[br.BR_PATCH_FROM] = b.patch_from_m
    bridge[br.BR_PATCH_TO] = b.patch_to_m
    bridge[br.BR_PATCH_ADH] = b.patch_adhesion_scale
    bridge[br.BR_PATCH_MU] = b.patch_friction_scale
    bridge[br.BR_V_SMOOTH] = plant.drive.friction_smoothing_mps
    bridge[br.BR_ADH_SCALE] = plant.drive.adhesion_scale
    bridge[br.BR_ADH_LEFT], bridge[br.BR_ADH_RIGHT] = b.rail_adhesion_scales
    bridge[br.BR_MU_LEFT], bridge[br.BR_MU_RIGHT] = b.rail_friction_scales
    bridge[br.BR_MU] = crane.rolling_friction
    bridge[br.BR_MU_TROLLEY] = trolley.rolling_friction
    groups = kernel_groups(plant, axes)
    sides = np.zeros((len(groups), br.SD_N))
    wheels = np.zeros((mp.shape[0], br.WH_N))
    for g, (p, count, rail) in enumerate(groups):
        sides[g, br.SD_POS] = position0[p]
        sides[g, br.SD_SPEED] = speed0[p]
        sides[g, br.SD_RAIL] = rail
        ax = plant.axis(axes[p])
        offsets = b.crane_wheel_diameter_offsets_m if axes[p] == "crane" else b.trolley_wheel_diameter_offsets_m
        first = int(ap[g, AP_FIRST])
        for j, m in enumerate(range(first, first + count)):
            offset = offsets[j + (count if rail == 1 else 0)]
            k = ax.gear_ratio / (ax.wheel_radius_m + 0.5 * offset)
            wheels[m, br.WH_K] = k
            wheels[m, br.WH_J] = ax.motor.inertia_kgm2
            wheels[m, br.WH_B] = ax.motor.damping_nms
            wheels[m, br.WH_SIDE] = g
            wheels[m, br.WH_RAIL] = rail
            wheels[m, br.WH_LOAD_SHARE] = 1.0 / count
            wheels[m, br.WH_OMEGA] = k * speed0[p]
            wheels[m, br.WH_ADH_SCALE] = 1.0
            wheels[m, br.WH_COS_E] = 1.0  # theta = 0
    return wheels, sides, bridge, bridge_state


def config_array(params: FacilityParams, pwm: str) -> np.ndarray:
    """``config`` (layout CF_*) of the nominal ``params`` with the inverter model ``pwm``."""
    s, d = params.sensors, params.drive
    cfg = np.zeros(CF_N)
    cfg[CF_DRIVE_PERIOD_S] = s.drive_period_s
    cfg[CF_PWM] = PWM_MODES.index(pwm)
    cfg[CF_DEAD_TIME] = d.dead_time_s
    cfg[CF_FW] = d.field_weakening
    cfg[CF_U_MARGIN] = d.voltage_margin
    cfg[CF_I_MARGIN] = d.current_limit_margin
    cfg[CF_ENC_COUNT] = count_angle_rad(s.encoder_bits)
    cfg[CF_SIG_THETA] = s.encoder_angle_noise_rad
    cfg[CF_SIG_OMEGA] = s.encoder_speed_noise_radps
    cfg[CF_SIG_I] = s.current_noise_a
    cfg[CF_SIG_X] = s.scale_noise_m
    cfg[CF_SCALE_EVERY] = max(1, round(s.scale_period_s / s.drive_period_s))
    cfg[CF_DELAY] = s.drive_delay_samples
    cfg[CF_SPEED_FILTER] = 1.0 - math.exp(-d.speed_filter_radps * s.drive_period_s)
    cfg[CF_ACCEL_FF] = d.accel_feedforward
    cfg[CF_SPEED_DELAYED] = s.encoder_speed_delayed
    cfg[CF_SYNC] = SYNC_SCHEMES.index(params.bridge.sync)
    cfg[CF_KP_SKEW] = params.bridge.skew_gain_per_s
    cfg[CF_KI_SKEW] = params.bridge.skew_integral_ratio * params.bridge.skew_gain_per_s**2
    cfg[CF_DOB] = d.disturbance_observer
    cfg[CF_DOB_BW] = d.observer_bandwidth_radps
    cfg[CF_DOB_GAIN] = 1.0 - math.exp(-d.observer_bandwidth_radps * s.drive_period_s)
    cfg[CF_SPAN] = br.rail_span_m(params)
    cfg[CF_TROLLEY_MASS] = params.trolley.mass_kg
    cfg[CF_KP_SKEW_I] = params.bridge.skew_current_gain_a_per_m
    cfg[CF_KD_SKEW_I] = params.bridge.skew_current_damping_as_per_m
    cfg[CF_BUS_SUB_TICKS:CF_BUS_SUB_TICKS + BUS_WINDOWS] = bus_sub_ticks(params)
    return cfg


def bus_sub_ticks(params: FacilityParams) -> list[int]:
    """Drive ticks per sub-block of each moving window of the bus power (``drive.bus_windows_s``, layout
    AD_WIN): the window over BUS_RING sub-blocks, rounded, at least one tick; the window used is BUS_RING
    times this many ticks."""
    period = params.sensors.drive_period_s
    return [max(1, round(w / (BUS_RING * period))) for w in params.drive.bus_windows_s]


def bus_windows_used_s(params: FacilityParams) -> list[float]:
    """The moving windows of the bus power as the kernel takes them (s): BUS_RING sub-blocks of whole ticks."""
    return [BUS_RING * n * params.sensors.drive_period_s for n in bus_sub_ticks(params)]


def bus_window_figures(axis_diag_row: np.ndarray) -> dict:
    """One bus's peaks over its moving windows (layout AD_WIN), in the order of ``drive.bus_windows_s``: the
    regenerated power -P_bus (W) and the DC-bus current |P_bus| / U_dc (A), each of the window's mean."""
    cols = [AD_WIN + w * WIN_N for w in range(BUS_WINDOWS)]
    return {"regen_peak_power_window_w": [float(axis_diag_row[c + WIN_P_PEAK]) for c in cols],
            "peak_bus_current_window_a": [float(axis_diag_row[c + WIN_I_PEAK]) for c in cols]}


def build_drive(params: FacilityParams, axes=AXES, pwm: str = "average", speed0_mps=None,
                load_torque_nm=0.0, position0_m=0.0) -> DriveArrays:
    """Kernel arrays for ``axes`` (crane motors first) at ``position0_m``, at rest or at ``speed0_mps``.

    ``params`` is the nominal set the controllers read (``motor_nominal``, ``axis_nominal``); the plant
    arrays (``motor_params``, ``axis_params``) hold its true plant, :meth:`FacilityParams.plant_params`.
    ``load_torque_nm`` is the external load torque at each motor shaft (N m per motor, one value or one per
    axis). Gains come from :func:`lgcf.drive.tuning.drive_gains` with the nominal parameters.
    """
    if pwm not in PWM_MODES:
        raise LgcfError(f"pwm = {pwm!r}: must be one of {', '.join(PWM_MODES)}")
    axes = tuple(axes)
    n_a = len(axes)
    speed0 = np.zeros(n_a) if speed0_mps is None else np.broadcast_to(np.asarray(speed0_mps, float), (n_a,))
    load = np.broadcast_to(np.asarray(load_torque_nm, float), (n_a,))
    position0 = np.broadcast_to(np.asarray(position0_m, float), (n_a,))
    plant = params.plant_params()
    mp, ap = parameter_arrays(plant, params, axes)
    mp_nom, ap_nom = parameter_arrays(params, params, axes)
    n_m, n_g = mp.shape[0], ap.shape[0]
    axs = np.zeros((n_g, AS_N))
    ai = np.zeros((n_g, AI_N))
    for a, (p, count, _) in enumerate(kernel_groups(params, axes)):
        k = ap[a, AP_K]
        axs[a, AS_SPEED] = speed0[p]
        axs[a, AS_POS] = position0[p]
        axs[a, AS_POS_MEAS] = position0[p]
        axs[a, AS_OMEGA] = k * speed0[p]
        axs[a, AS_OMEGA_FILT] = k * speed0[p]
        ai[a, AI_LOAD_TORQUE] = count * load[p]
        ai[a, AI_SCALE_VALID] = 1.0
    wheels, sides, bridge, bridge_state = bridge_arrays(plant, axes, mp, ap, speed0, position0)
    mi = np.zeros((n_m, MI_N))
    mi[:, MI_TORQUE_SCALE] = 1.0
    mi[:, MI_ENABLE] = 1.0
    mi[:, MI_ENCODER_VALID] = 1.0
    cfg = config_array(params, pwm)
    dl = np.zeros((n_m, params.sensors.drive_delay_samples + 1, DL_N))
    dl[:, :, DL_OMEGA] = axs[mp[:, MP_AXIS].astype(int), AS_OMEGA][:, None]
    return DriveArrays(np.zeros((n_m, MS_N)), axs, dl, np.zeros(GS_N), np.zeros((n_m, MD_N)), np.zeros((n_g, AD_N)),
                       mi, ai, np.zeros((n_g, SC_N)), mp, ap, mp_nom, ap_nom, cfg, np.zeros((n_m, MC_N)), wheels, sides,
                       bridge, bridge_state, axes)
