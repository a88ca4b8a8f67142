"""The drives' control tick (Sec. 2, Fig. 3): speed loops per axis, current loops per motor, end-truck coupling.

One speed PI per kernel axis (the shafts are rigidly coupled, so per-motor speed integrators would drift apart
on their own encoder noise); its i_q* and the field-weakening i_d* go to every running motor's own current loop
(master-slave torque sharing). A disabled motor (MI_ENABLE = 0) leaves the others to carry the load. With a
planar bridge (kernel axes 0 and 1 the crane's end trucks) ``bridge.sync`` couples them (:mod:`.sync`).

The controllers' models and gains are the nominal ones (``motor_nominal``, ``axis_nominal``); of the plant
arrays they read only the DC-bus voltage MP_UDC, which the drive measures. Layouts: :mod:`lgcf.layout`.
"""

from __future__ import annotations

import math

from ..jit import kernel
from ..layout import (
    AD_ID_REF,
    AD_IQ_REF,
    AI_ACCEL_REF,
    AI_SCALE_VALID,
    AP_B_TOT,
    AP_COUNT,
    AP_FF_INERTIA,
    AP_FIRST,
    AP_G,
    AP_K,
    AP_KI_W,
    AP_KP_W,
    AP_MASS,
    AP_MU,
    AP_PN,
    AP_POSITION_AXIS,
    AP_V_SMOOTH,
    AS_DOB,
    AS_I_FF,
    AS_INT_W,
    AS_OMEGA_FILT,
    AS_POS_MEAS,
    CF_ACCEL_FF,
    CF_DELAY,
    CF_DOB,
    CF_DOB_BW,
    CF_DOB_GAIN,
    CF_DRIVE_PERIOD_S,
    CF_FW,
    CF_I_MARGIN,
    CF_KD_SKEW_I,
    CF_KI_SKEW,
    CF_KP_SKEW,
    CF_KP_SKEW_I,
    CF_SPAN,
    CF_SPEED_DELAYED,
    CF_SPEED_FILTER,
    CF_SYNC,
    CF_TROLLEY_MASS,
    CF_U_MARGIN,
    DL_I_ALPHA,
    DL_I_BETA,
    DL_OMEGA,
    DL_THETA_E,
    GS_SKEW_INT,
    MD_UD_REF,
    MD_UQ_REF,
    MI_ENABLE,
    MP_AXIS,
    MP_DECAY,
    MP_IMAX,
    MP_IQ_MAX,
    MP_KI_I,
    MP_KP_I,
    MP_KT,
    MP_L,
    MP_PN,
    MP_PSI,
    MP_R,
    MP_UDC,
    MS_INT_D,
    MS_INT_Q,
    MS_IQ_MEAS,
    MS_U_ALPHA_REF,
    MS_U_BETA_REF,
    SC_COS_ADVANCE,
    SC_COS_TURN_FILT,
    SC_ID_REF,
    SC_IQ_REF,
    SC_SIN_ADVANCE,
    SC_SIN_TURN_FILT,
)
from ..plant.drivetrain import rolling_friction_n
from ..plant.motor import current_step
from .foc import current_pi, field_weakening_id, q_current_limit, speed_pi
from .sync import (
    SYNC_CROSS_COUPLED,
    SYNC_MASTER_SLAVE,
    end_truck_extra_mass_kg,
    observer_step,
    skew_correction_mps,
    skew_current_a,
)

SQRT3 = math.sqrt(3.0)


@kernel(error_model="numpy", inline="always")
def feedforward_current(a, omega_ref, accel_ref, running, motor_nominal, axis_nominal, extra_mass_kg):
    """Per-motor i_q (A) that drives axis a along its reference ``omega_ref`` (rad/s), ``accel_ref`` (m/s^2)
    with the nominal drive train: the torque (m + J k^2) a_ref / k + f_r(v_ref) / k + B k v_ref (rolling
    friction of :mod:`lgcf.plant.drivetrain`, v_ref = omega_ref / k) shared by the ``running`` motors; m is
    the axis's mass plus ``extra_mass_kg`` (a planar bridge's end truck: its share of the trolley's mass
    beyond half, :func:`lgcf.drive.sync.end_truck_extra_mass_kg`)."""
    k = axis_nominal[a, AP_K]
    v_ref = omega_ref / k
    torque = (axis_nominal[a, AP_FF_INERTIA] * accel_ref + extra_mass_kg / k * accel_ref
              + axis_nominal[a, AP_B_TOT] * k * v_ref
              + rolling_friction_n(v_ref, axis_nominal[a, AP_MU], axis_nominal[a, AP_MASS] + extra_mass_kg,
                                   axis_nominal[a, AP_G], axis_nominal[a, AP_V_SMOOTH]) / k)
    return torque / (running * motor_nominal[int(axis_nominal[a, AP_FIRST]), MP_KT])


@kernel(error_model="numpy", inline="always")
def observed_load_current(a, omega_ref, running, axis_state, motor_nominal, axis_nominal, config):
    """Per-motor i_q (A) of axis a's disturbance observer (:func:`lgcf.drive.sync.observer_step`): its
    estimated load torque less the nominal friction torque the feed-forward supplies (with CF_ACCEL_FF),
    shared by the ``running`` motors."""
    k = axis_nominal[a, AP_K]
    lead = axis_nominal[a, AP_FF_INERTIA] / k * config[CF_DOB_BW] * axis_state[a, AS_OMEGA_FILT]
    d_hat = axis_state[a, AS_DOB] - lead
    if config[CF_ACCEL_FF] != 0.0:
        v_ref = omega_ref / k
        d_hat -= (axis_nominal[a, AP_B_TOT] * k * v_ref
                  + rolling_friction_n(v_ref, axis_nominal[a, AP_MU], axis_nominal[a, AP_MASS], axis_nominal[a, AP_G],
                                       axis_nominal[a, AP_V_SMOOTH]) / k)
    return d_hat / (running * motor_nominal[int(axis_nominal[a, AP_FIRST]), MP_KT])


@kernel(error_model="numpy", inline="always")
def control_axis(a, head, read, omega_ref, accel_ref, motor_state, motor_input, motor_params, motor_nominal, axis_state,
                 axis_nominal, scratch, delay_line, config, extra_mass_kg):
    """Speed loop of axis a towards ``omega_ref`` (rad/s; one speed PI per rigidly coupled axis, its i_q*
    shared by the motors); ``accel_ref`` (m/s^2) feeds the feed-forward. The speed samples come from
    delay-line slot ``read`` (CF_DELAY ticks old) with CF_SPEED_DELAYED, else from ``head`` (this tick's).

    The measured speed is the mean over the axis's running motors' encoders, low-passed (bandwidth
    ``speed_filter_radps``); field weakening uses it with the running motors' mean measured i_q of the
    previous tick (not i_q*, which would make i_d* and i_q* chase each other at the current limit).
    Writes AS_OMEGA_FILT, AS_INT_W, AS_I_FF and the scratch's filtered turn, voltage-angle advance and
    current references.
    """
    first = int(axis_nominal[a, AP_FIRST])
    omega_sum = i_q_sum = 0.0
    running = 0
    slot = read if config[CF_SPEED_DELAYED] != 0.0 else head
    for m in range(first, first + int(axis_nominal[a, AP_COUNT])):
        if motor_input[m, MI_ENABLE] != 0.0:
            omega_sum += delay_line[m, slot, DL_OMEGA]
            i_q_sum += motor_state[m, MS_IQ_MEAS]
            running += 1
    if running == 0:
        return
    period_s = config[CF_DRIVE_PERIOD_S]
    omega_filt = axis_state[a, AS_OMEGA_FILT]
    omega = omega_filt + config[CF_SPEED_FILTER] * (omega_sum / running - omega_filt)
    axis_state[a, AS_OMEGA_FILT] = omega
    turn = axis_nominal[a, AP_PN] * omega * period_s
    scratch[a, SC_COS_TURN_FILT] = math.cos(turn)
    scratch[a, SC_SIN_TURN_FILT] = math.sin(turn)
    if config[CF_DELAY] == 1.0:  # advance by half a period: half-angle of the rotation just computed
        c_half = math.sqrt(0.5 * (1.0 + scratch[a, SC_COS_TURN_FILT]))
        scratch[a, SC_COS_ADVANCE] = c_half
        scratch[a, SC_SIN_ADVANCE] = scratch[a, SC_SIN_TURN_FILT] / (2.0 * c_half)
    else:
        advance = turn * (config[CF_DELAY] + 0.5 - (1.0 if config[CF_DELAY] > 1.0 else 0.0))
        scratch[a, SC_COS_ADVANCE] = math.cos(advance)
        scratch[a, SC_SIN_ADVANCE] = math.sin(advance)
    i_max = config[CF_I_MARGIN] * motor_nominal[first, MP_IMAX]
    i_d_ref = 0.0
    if config[CF_FW] != 0.0:
        i_d_ref = field_weakening_id(axis_nominal[a, AP_PN] * omega, i_q_sum / running, motor_nominal[first, MP_R],
                                     motor_nominal[first, MP_L], motor_nominal[first, MP_PSI],
                                     config[CF_U_MARGIN] * motor_params[first, MP_UDC] / SQRT3, i_max)
    i_ff = 0.0
    if config[CF_ACCEL_FF] != 0.0:  # through the measured speed's low-pass, so that it stays in phase with it
        i_ff = axis_state[a, AS_I_FF] + config[CF_SPEED_FILTER] * (
            feedforward_current(a, omega_ref, accel_ref, running, motor_nominal, axis_nominal, extra_mass_kg)
            - axis_state[a, AS_I_FF])
        axis_state[a, AS_I_FF] = i_ff
    i_q_max = min(q_current_limit(i_d_ref, i_max), motor_nominal[first, MP_IQ_MAX])
    i_dob = 0.0
    if config[CF_DOB] != 0.0:
        i_dob = observed_load_current(a, omega_ref, running, axis_state, motor_nominal, axis_nominal, config)
    # gains scaled with the inertia the axis drives (a planar end truck's share of the trolley), so that both
    # end trucks keep one speed bandwidth
    scale = 1.0 + extra_mass_kg / (axis_nominal[a, AP_FF_INERTIA] * axis_nominal[a, AP_K])
    i_q_ref, int_w = speed_pi(omega_ref, omega, axis_state[a, AS_INT_W], scale * axis_nominal[a, AP_KP_W],
                              scale * axis_nominal[a, AP_KI_W], i_q_max, period_s, i_ff + i_dob)
    axis_state[a, AS_INT_W] = int_w
    if config[CF_DOB] != 0.0:
        axis_state[a, AS_DOB] = observer_step(
            axis_state[a, AS_DOB], running * motor_nominal[first, MP_KT] * i_q_ref, omega,
            axis_nominal[a, AP_FF_INERTIA] / axis_nominal[a, AP_K], config[CF_DOB_BW], config[CF_DOB_GAIN])[0]
    scratch[a, SC_ID_REF] = i_d_ref
    scratch[a, SC_IQ_REF] = i_q_ref


@kernel(error_model="numpy", inline="always")
def control_motor(m, read, omega_filt, i_d_ref, i_q_ref, turn_filt, advance, motor_state, motor_params,
                  motor_nominal, delay_line, config):
    """Current loop of motor m from its delayed samples, its axis's filtered speed ``omega_filt`` (rad/s), current
    references (A), e^{-j omega_e T_d} ``turn_filt`` of the filtered speed and voltage-angle ``advance``
    (e^{j angle}); stores the stationary voltage reference (MS_U_ALPHA_REF, MS_U_BETA_REF, V) and returns the
    dq voltage after the Eq. 7 limit (V).

    The predictor, decoupling and gains use the nominal motor (``motor_nominal``); the voltage limit the
    measured DC bus of the plant's ``motor_params``.

    Delay compensation: with a delay of one period or more, the sampled current is first carried one period
    forward through the motor model (:func:`lgcf.plant.motor.current_step`) with the voltage reference
    of the last tick and the filtered speed, so the PI acts on an estimate of the present current; any
    further delay and the half period of the zero-order hold are covered by advancing the angle.
    """
    theta_e = delay_line[m, read, DL_THETA_E]
    omega_e = motor_nominal[m, MP_PN] * omega_filt
    frame = complex(math.cos(theta_e), -math.sin(theta_e))
    i_dq = complex(delay_line[m, read, DL_I_ALPHA], delay_line[m, read, DL_I_BETA]) * frame
    if config[CF_DELAY] >= 1.0:
        u_dq0 = complex(motor_state[m, MS_U_ALPHA_REF], motor_state[m, MS_U_BETA_REF]) * frame
        i_dq = current_step(i_dq, u_dq0, turn_filt, motor_nominal[m, MP_DECAY], omega_e, motor_nominal[m, MP_R],
                            motor_nominal[m, MP_L], motor_nominal[m, MP_PSI])
        frame = frame * turn_filt
    u_d, u_q, int_d, int_q = current_pi(
        i_d_ref, i_q_ref, i_dq.real, i_dq.imag, omega_e, motor_state[m, MS_INT_D],
        motor_state[m, MS_INT_Q], motor_nominal[m, MP_KP_I], motor_nominal[m, MP_KI_I], motor_nominal[m, MP_L],
        motor_nominal[m, MP_PSI], motor_params[m, MP_UDC] / SQRT3, config[CF_DRIVE_PERIOD_S])
    motor_state[m, MS_INT_D] = int_d
    motor_state[m, MS_INT_Q] = int_q
    motor_state[m, MS_IQ_MEAS] = i_dq.imag
    u_s = complex(u_d, u_q) * advance * frame.conjugate()
    motor_state[m, MS_U_ALPHA_REF] = u_s.real
    motor_state[m, MS_U_BETA_REF] = u_s.imag
    return u_d, u_q


@kernel(error_model="numpy", inline="always")
def skew_correction(global_state, axis_state, config):
    """Cross-coupled scheme: the speed correction dv (m/s) of the crane's end trucks (kernel axes 0, 1) from
    the skew their position readings give (a lost scale's: its encoders' odometry)."""
    dv, global_state[GS_SKEW_INT] = skew_correction_mps(
        axis_state[0, AS_POS_MEAS] - axis_state[1, AS_POS_MEAS], global_state[GS_SKEW_INT], config[CF_KP_SKEW],
        config[CF_KI_SKEW], config[CF_DRIVE_PERIOD_S])
    return dv


@kernel(error_model="numpy", inline="always")
def skew_torque(axis_state, axis_nominal, motor_nominal, scratch, config):
    """Cross-coupled scheme, current level: the end trucks' current references (kernel axes 0, 1) moved by
    -/+ di / 2, di = kp_t e + kd_t e' (:func:`lgcf.drive.sync.skew_current_a`; e from the scales, e' from the
    filtered encoder speeds), each within its own limit: where one truck is at its limit the other still
    acts."""
    di = skew_current_a(axis_state[0, AS_POS_MEAS] - axis_state[1, AS_POS_MEAS],
                        (axis_state[0, AS_OMEGA_FILT] - axis_state[1, AS_OMEGA_FILT]) / axis_nominal[0, AP_K],
                        config[CF_KP_SKEW_I], config[CF_KD_SKEW_I])
    for a in range(2):
        first = int(axis_nominal[a, AP_FIRST])
        i_q_max = min(q_current_limit(scratch[a, SC_ID_REF], config[CF_I_MARGIN] * motor_nominal[first, MP_IMAX]),
                      motor_nominal[first, MP_IQ_MAX])
        i_q = scratch[a, SC_IQ_REF] + (-0.5 * di if a == 0 else 0.5 * di)
        scratch[a, SC_IQ_REF] = min(max(i_q, -i_q_max), i_q_max)


@kernel(error_model="numpy", inline="always")
def control_tick(head, read, v_cmd_mps, k, global_state, motor_state, axis_state, motor_diag, axis_diag,
                 motor_input, axis_input, scratch, motor_params, motor_nominal, axis_nominal, config, delay_line):
    """One control tick: every axis's speed loop towards its command ``v_cmd_mps[k]`` (m/s, Eq. 12: omega_ref =
    k v), the end trucks' coupling, then every running motor's current loop, from the samples in delay-line
    slots ``head`` (this tick's) and ``read`` (CF_DELAY ticks old). A lost scale's reading follows the axis's
    encoders (odometry of the filtered speed)."""
    n_a = axis_state.shape[0]
    period_s = config[CF_DRIVE_PERIOD_S]
    dv = extra = 0.0
    # kernel axes 0 and 1 of one position axis: a planar bridge's end trucks
    bridge_sides = n_a > 1 and axis_nominal[0, AP_POSITION_AXIS] == axis_nominal[1, AP_POSITION_AXIS]
    if bridge_sides:
        if config[CF_SYNC] == SYNC_CROSS_COUPLED:
            dv = skew_correction(global_state, axis_state, config)
        trolley_y = axis_state[2, AS_POS_MEAS] if n_a > 2 else 0.0
        extra = end_truck_extra_mass_kg(trolley_y, config[CF_SPAN], config[CF_TROLLEY_MASS])
    for a in range(n_a):
        v_ref = v_cmd_mps[k, a]
        extra_mass = 0.0
        if bridge_sides and a < 2:
            v_ref += -0.5 * dv if a == 0 else 0.5 * dv
            extra_mass = extra if a == 0 else -extra
        control_axis(a, head, read, axis_nominal[a, AP_K] * v_ref, axis_input[a, AI_ACCEL_REF], motor_state,
                     motor_input, motor_params, motor_nominal, axis_state, axis_nominal, scratch, delay_line, config,
                     extra_mass)
    if bridge_sides and config[CF_SYNC] == SYNC_MASTER_SLAVE:
        scratch[1, SC_IQ_REF] = scratch[0, SC_IQ_REF]  # torque following: the right truck takes the left's
    if bridge_sides and config[CF_SYNC] == SYNC_CROSS_COUPLED:
        skew_torque(axis_state, axis_nominal, motor_nominal, scratch, config)
    for a in range(n_a):
        axis_diag[a, AD_ID_REF] = scratch[a, SC_ID_REF]
        axis_diag[a, AD_IQ_REF] = scratch[a, SC_IQ_REF]
        if axis_input[a, AI_SCALE_VALID] == 0.0:  # a lost scale: odometry from the axis's encoders
            axis_state[a, AS_POS_MEAS] += axis_state[a, AS_OMEGA_FILT] / axis_nominal[a, AP_K] * period_s
    for m in range(motor_state.shape[0]):
        if motor_input[m, MI_ENABLE] == 0.0:
            continue
        a = int(motor_nominal[m, MP_AXIS])
        motor_diag[m, MD_UD_REF], motor_diag[m, MD_UQ_REF] = control_motor(
            m, read, axis_state[a, AS_OMEGA_FILT], scratch[a, SC_ID_REF], scratch[a, SC_IQ_REF],
            complex(scratch[a, SC_COS_TURN_FILT], -scratch[a, SC_SIN_TURN_FILT]),
            complex(scratch[a, SC_COS_ADVANCE], scratch[a, SC_SIN_ADVANCE]), motor_state, motor_params,
            motor_nominal, delay_line, config)
