"""The plant's drive tick (Sec. 2, Fig. 3): every motor's inverter and currents, the DC buses, the drive trains.

Per tick the true shaft state is published first (:func:`start_tick`, which the sensors then sample); after
the controllers have set each running motor's voltage reference, :func:`plant_tick` modulates it (SVPWM,
average or switching inverter, :mod:`.inverter`), integrates the currents exactly (:mod:`.motor`), sums the
torques and advances each axis's rigidly coupled drive train with adhesion (:mod:`.drivetrain`) or, with the
planar bridge, the per-wheel drive trains and the bridge (:mod:`.bridge`). The plant reads only the plant
arrays ``motor_params``, ``axis_params`` (layouts: :mod:`lgcf.layout`).
"""

from __future__ import annotations

import math

from ..frames import inverse_clarke
from ..jit import kernel
from ..layout import (
    AD_E_REGEN,
    AD_E_REGEN_RUN,
    AD_E_REGEN_RUN_PEAK,
    AD_F_TRACTION,
    AD_I_BUS_PEAK,
    AD_P_REGEN_PEAK,
    AD_WIN,
    AI_LOAD_TORQUE,
    AP_ADH_SCALE,
    AP_B_TOT,
    AP_BUS_COUNT,
    AP_COUNT,
    AP_FIRST,
    AP_G,
    AP_J_TOT,
    AP_K,
    AP_MASS,
    AP_MU,
    AP_PN,
    AP_POSITION_AXIS,
    AP_V_SMOOTH,
    AS_OMEGA,
    AS_POS,
    AS_SLIP,
    AS_SPEED,
    AS_THETA,
    BUS_RING,
    BUS_WINDOWS,
    CF_BUS_SUB_TICKS,
    CF_DEAD_TIME,
    CF_DRIVE_PERIOD_S,
    CF_PWM,
    MC_COS_THETA_E,
    MC_COS_TURN,
    MC_OMEGA,
    MC_SIN_THETA_E,
    MC_SIN_TURN,
    MC_THETA,
    MD_I2_INT,
    MD_I_PEAK,
    MD_P_ELEC,
    MD_TORQUE,
    MD_U_ALPHA,
    MD_U_BETA,
    MD_U_PEAK,
    MD_UD_REF,
    MD_UQ_REF,
    MI_ENABLE,
    MI_TORQUE_SCALE,
    MP_AXIS,
    MP_DECAY,
    MP_KT,
    MP_L,
    MP_PN,
    MP_PSI,
    MP_R,
    MP_UDC,
    MS_ID,
    MS_IQ,
    MS_N,
    MS_U_ALPHA_REF,
    MS_U_BETA_REF,
    SC_COS_THETA_E,
    SC_COS_TURN,
    SC_SIN_THETA_E,
    SC_SIN_TURN,
    SC_TORQUE,
    WIN_FILLED,
    WIN_HEAD,
    WIN_I_PEAK,
    WIN_N,
    WIN_P_PEAK,
    WIN_RING,
    WIN_SUM,
    WIN_TICKS,
    WIN_TOTAL,
)
from . import bridge as br
from .drivetrain import mechanics_step
from .inverter import average_period, average_voltage, svpwm_duties, switching_period


@kernel(error_model="numpy", inline="always")
def small_rotation(angle_rad):
    """(cos, sin) of an angle; below 0.05 rad from their Taylor series to the 8th order (error below 1e-17,
    under double precision's rounding), else from math.cos and math.sin."""
    if abs(angle_rad) >= 0.05:
        return math.cos(angle_rad), math.sin(angle_rad)
    x2 = angle_rad * angle_rad
    return (1.0 - x2 * (0.5 - x2 * (1.0 / 24.0 - x2 * (1.0 / 720.0 - x2 / 40320.0))),
            angle_rad * (1.0 - x2 * (1.0 / 6.0 - x2 * (1.0 / 120.0 - x2 / 5040.0))))


@kernel(error_model="numpy", inline="always")
def start_tick(period_s, axis_state, axis_params, scratch, motor_params, motor_scratch, wheels):
    """The true shafts of this tick (drive period ``period_s``): e^{j theta_e} and e^{j omega_e T_d} per axis
    (rigidly coupled shafts) and per motor (its axis's, or with per-wheel shafts, ``wheels`` not empty, its
    own: the wheel's carried rotation, stepped on here), each motor's shaft angle and speed; the torque sum
    cleared."""
    for a in range(axis_state.shape[0]):
        scratch[a, SC_TORQUE] = 0.0
        if wheels.shape[0] > 0:
            continue
        theta_e = axis_params[a, AP_PN] * axis_state[a, AS_THETA]
        turn = axis_params[a, AP_PN] * axis_state[a, AS_OMEGA] * period_s
        scratch[a, SC_COS_THETA_E] = math.cos(theta_e)
        scratch[a, SC_SIN_THETA_E] = math.sin(theta_e)
        scratch[a, SC_COS_TURN] = math.cos(turn)
        scratch[a, SC_SIN_TURN] = math.sin(turn)
    for m in range(motor_scratch.shape[0]):
        if wheels.shape[0] > 0:
            cos_e, sin_e = wheels[m, br.WH_COS_E], wheels[m, br.WH_SIN_E]
            cos_t, sin_t = small_rotation(motor_params[m, MP_PN] * wheels[m, br.WH_OMEGA] * period_s)
            motor_scratch[m, MC_COS_THETA_E], motor_scratch[m, MC_SIN_THETA_E] = cos_e, sin_e
            motor_scratch[m, MC_COS_TURN], motor_scratch[m, MC_SIN_TURN] = cos_t, sin_t
            motor_scratch[m, MC_THETA], motor_scratch[m, MC_OMEGA] = wheels[m, br.WH_THETA], wheels[m, br.WH_OMEGA]
            # the wheel's angle steps by omega T_d this tick (lgcf.plant.bridge.wheels_step): its rotation with
            # it, the product's modulus held at 1 by one Newton step
            cos_n, sin_n = cos_e * cos_t - sin_e * sin_t, sin_e * cos_t + cos_e * sin_t
            norm = 1.5 - 0.5 * (cos_n * cos_n + sin_n * sin_n)
            wheels[m, br.WH_COS_E], wheels[m, br.WH_SIN_E] = cos_n * norm, sin_n * norm
        else:
            a = int(motor_params[m, MP_AXIS])
            motor_scratch[m, MC_COS_THETA_E] = scratch[a, SC_COS_THETA_E]
            motor_scratch[m, MC_SIN_THETA_E] = scratch[a, SC_SIN_THETA_E]
            motor_scratch[m, MC_COS_TURN] = scratch[a, SC_COS_TURN]
            motor_scratch[m, MC_SIN_TURN] = scratch[a, SC_SIN_TURN]
            motor_scratch[m, MC_THETA] = axis_state[a, AS_THETA]
            motor_scratch[m, MC_OMEGA] = axis_state[a, AS_OMEGA]


@kernel(error_model="numpy", inline="always")
def advance_motor(m, u_alpha, u_beta, rot0, turn, omega_m, torque_scale, motor_state, motor_diag, motor_params,
                  config):
    """Modulate, switch and integrate motor m's currents over one period from the true e^{j theta_e}
    ``rot0``, e^{-j omega_e T_d} ``turn`` and shaft speed ``omega_m`` (rad/s); store voltage, torque, power
    and peaks; return the shaft torque (N m, times ``torque_scale``)."""
    period_s = config[CF_DRIVE_PERIOD_S]
    omega_e = motor_params[m, MP_PN] * omega_m
    i_dq = complex(motor_state[m, MS_ID], motor_state[m, MS_IQ])
    u_dc = motor_params[m, MP_UDC]
    r, l, psi = motor_params[m, MP_R], motor_params[m, MP_L], motor_params[m, MP_PSI]
    linear = u_alpha * u_alpha + u_beta * u_beta <= u_dc * u_dc / 3.0
    if config[CF_PWM] == 0.0 and config[CF_DEAD_TIME] == 0.0 and linear:
        u_s = complex(u_alpha, u_beta)  # SVPWM reproduces a reference inside its linear range exactly
    else:
        i_s = i_dq * rot0
        i_a, i_b, i_c = inverse_clarke(i_s.real, i_s.imag)
        d_a, d_b, d_c = svpwm_duties(u_alpha, u_beta, u_dc)
        if config[CF_PWM] != 0.0:
            i_dq, u_s, i_q_mean, p_elec = switching_period(
                i_dq, rot0, omega_e, d_a, d_b, d_c, i_a, i_b, i_c, config[CF_DEAD_TIME], period_s, u_dc, r, l, psi)
        else:
            u_s = average_voltage(d_a, d_b, d_c, i_a, i_b, i_c, config[CF_DEAD_TIME], period_s, u_dc)
    if config[CF_PWM] == 0.0:
        i_dq, i_q_mean, p_elec = average_period(i_dq, u_s, rot0, turn, motor_params[m, MP_DECAY], omega_e, r, l, psi)
    motor_state[m, MS_ID] = i_dq.real
    motor_state[m, MS_IQ] = i_dq.imag
    torque = torque_scale * motor_params[m, MP_KT] * i_q_mean
    motor_diag[m, MD_U_ALPHA] = u_s.real
    motor_diag[m, MD_U_BETA] = u_s.imag
    motor_diag[m, MD_TORQUE] = torque
    motor_diag[m, MD_P_ELEC] = p_elec
    i2 = i_dq.real * i_dq.real + i_dq.imag * i_dq.imag
    if i2 > motor_diag[m, MD_I_PEAK] * motor_diag[m, MD_I_PEAK]:
        motor_diag[m, MD_I_PEAK] = math.sqrt(i2)
    motor_diag[m, MD_I2_INT] += i2 * period_s
    u2 = u_s.real * u_s.real + u_s.imag * u_s.imag
    if u2 > motor_diag[m, MD_U_PEAK] * motor_diag[m, MD_U_PEAK]:
        motor_diag[m, MD_U_PEAK] = math.sqrt(u2)
    return torque


@kernel(error_model="numpy", inline="always")
def disable_motor(m, motor_state, motor_diag):
    """Gates off: no current, no torque, integrators cleared (the peaks and MD_I2_INT stay)."""
    for c in range(MS_N):
        motor_state[m, c] = 0.0
    for c in (MD_UD_REF, MD_UQ_REF, MD_U_ALPHA, MD_U_BETA, MD_TORQUE, MD_P_ELEC):
        motor_diag[m, c] = 0.0


@kernel(error_model="numpy", inline="always")
def bus_windows(a, p_bus, u_dc, axis_diag, config, period_s):
    """Advance the moving windows of axis a's bus power P_bus (layout AD_WIN): add this tick to the current
    sub-block; at its end, store it in the ring (its total updated by the slot entering and the one leaving)
    and, once the ring is full, update the peaks of the mean over the window (the last BUS_RING sub-blocks)."""
    for w in range(BUS_WINDOWS):
        c = AD_WIN + w * WIN_N
        axis_diag[a, c + WIN_SUM] += p_bus * period_s
        axis_diag[a, c + WIN_TICKS] += 1.0
        sub_ticks = config[CF_BUS_SUB_TICKS + w]
        if axis_diag[a, c + WIN_TICKS] < sub_ticks:
            continue
        head = int(axis_diag[a, c + WIN_HEAD])
        axis_diag[a, c + WIN_TOTAL] += axis_diag[a, c + WIN_SUM] - axis_diag[a, c + WIN_RING + head]
        axis_diag[a, c + WIN_RING + head] = axis_diag[a, c + WIN_SUM]
        axis_diag[a, c + WIN_HEAD] = (head + 1) % BUS_RING
        axis_diag[a, c + WIN_SUM] = 0.0
        axis_diag[a, c + WIN_TICKS] = 0.0
        axis_diag[a, c + WIN_FILLED] = min(axis_diag[a, c + WIN_FILLED] + 1.0, BUS_RING)
        if axis_diag[a, c + WIN_FILLED] < BUS_RING:
            continue
        p_mean = axis_diag[a, c + WIN_TOTAL] / (BUS_RING * sub_ticks * period_s)
        if -p_mean > axis_diag[a, c + WIN_P_PEAK]:
            axis_diag[a, c + WIN_P_PEAK] = -p_mean
        if abs(p_mean) / u_dc > axis_diag[a, c + WIN_I_PEAK]:
            axis_diag[a, c + WIN_I_PEAK] = abs(p_mean) / u_dc


@kernel(error_model="numpy", inline="always")
def bus_duty(a, motor_diag, motor_params, axis_diag, axis_params, config, period_s):
    """Accumulate the DC-bus figures of the bus on which axis a's motors (and the AP_BUS_COUNT motors from
    its first on: both end trucks of a planar bridge) share, from this tick's motor powers: per tick and
    over the moving windows (:func:`bus_windows`)."""
    first = int(axis_params[a, AP_FIRST])
    p_bus = 0.0
    for m in range(first, first + int(axis_params[a, AP_BUS_COUNT])):
        p_bus += motor_diag[m, MD_P_ELEC]
    bus_windows(a, p_bus, motor_params[first, MP_UDC], axis_diag, config, period_s)
    i_bus = abs(p_bus) / motor_params[first, MP_UDC]
    if i_bus > axis_diag[a, AD_I_BUS_PEAK]:
        axis_diag[a, AD_I_BUS_PEAK] = i_bus
    if p_bus >= 0.0:
        axis_diag[a, AD_E_REGEN_RUN] = 0.0
        return
    axis_diag[a, AD_E_REGEN] -= p_bus * period_s
    axis_diag[a, AD_E_REGEN_RUN] -= p_bus * period_s
    if axis_diag[a, AD_E_REGEN_RUN] > axis_diag[a, AD_E_REGEN_RUN_PEAK]:
        axis_diag[a, AD_E_REGEN_RUN_PEAK] = axis_diag[a, AD_E_REGEN_RUN]
    if -p_bus > axis_diag[a, AD_P_REGEN_PEAK]:
        axis_diag[a, AD_P_REGEN_PEAK] = -p_bus


@kernel(error_model="numpy", inline="always")
def advance_axis(a, torque, load_torque, axis_state, axis_diag, axis_params, config):
    """Advance axis a's drive train by one period under its motors' summed ``torque`` and the external
    ``load_torque`` (N m, at the shafts)."""
    period_s = config[CF_DRIVE_PERIOD_S]
    omega0 = axis_state[a, AS_OMEGA]
    omega, speed, slip, force = mechanics_step(
        omega0, axis_state[a, AS_SPEED], axis_state[a, AS_SLIP], torque, load_torque, axis_params[a, AP_J_TOT],
        axis_params[a, AP_B_TOT], axis_params[a, AP_K], axis_params[a, AP_MASS], axis_params[a, AP_MU],
        axis_params[a, AP_G], axis_params[a, AP_V_SMOOTH], axis_params[a, AP_ADH_SCALE], period_s)
    axis_state[a, AS_THETA] += omega0 * period_s
    axis_state[a, AS_POS] += 0.5 * (axis_state[a, AS_SPEED] + speed) * period_s
    axis_state[a, AS_OMEGA] = omega
    axis_state[a, AS_SPEED] = speed
    axis_state[a, AS_SLIP] = slip
    axis_diag[a, AD_F_TRACTION] = force


@kernel(error_model="numpy", inline="always")
def advance_wheels(motor_diag, axis_state, axis_diag, axis_input, axis_params, wheels, sides, bridge, bridge_state,
                   period_s):
    """Per-wheel drive trains and the planar bridge (:mod:`lgcf.plant.bridge`): each side (kernel axis) of a
    body advanced under its motors' torques; the axis state follows its side (AS_OMEGA: its wheels' mean
    shaft speed)."""
    n_a = axis_state.shape[0]
    trolley_y = 0.0
    for a in range(n_a):
        if sides[a, br.SD_RAIL] < 0.0 and axis_params[a, AP_POSITION_AXIS] == 1.0:
            trolley_y = sides[a, br.SD_POS]
    for m in range(wheels.shape[0]):
        a = int(wheels[m, br.WH_SIDE])
        wheels[m, br.WH_TORQUE] = motor_diag[m, MD_TORQUE]
        wheels[m, br.WH_LOAD_TORQUE] = axis_input[a, AI_LOAD_TORQUE] / axis_params[a, AP_COUNT]
    br.wheel_limits(wheels, sides, bridge, trolley_y)
    a = 0
    while a < n_a:
        if sides[a, br.SD_RAIL] == 0.0:  # a left end truck; the next side is its bridge's right one
            br.bridge_step(wheels, sides, bridge, bridge_state, a, trolley_y, period_s)
            a += 2
        else:
            br.wheels_step(wheels, sides, a, 1, bridge[br.BR_TROLLEY_MASS], 0.0, 1.0, 0.0, 0.0, period_s)
            a += 1
    for a in range(n_a):
        axis_state[a, AS_POS] = sides[a, br.SD_POS]
        axis_state[a, AS_SPEED] = sides[a, br.SD_SPEED]
        axis_state[a, AS_OMEGA] = axis_state[a, AS_SLIP] = 0.0
        axis_diag[a, AD_F_TRACTION] = 0.0
    for m in range(wheels.shape[0]):
        a = int(wheels[m, br.WH_SIDE])
        axis_state[a, AS_OMEGA] += wheels[m, br.WH_OMEGA] / axis_params[a, AP_COUNT]
        axis_state[a, AS_SLIP] = max(axis_state[a, AS_SLIP], wheels[m, br.WH_SLIP])
        axis_diag[a, AD_F_TRACTION] += wheels[m, br.WH_FORCE]


@kernel(error_model="numpy", inline="always")
def plant_tick(motor_state, axis_state, motor_diag, axis_diag, motor_input, axis_input, scratch, motor_params,
               axis_params, config, motor_scratch, wheels, sides, bridge, bridge_state):
    """One drive period of the plant: each running motor under the voltage reference its controller stored
    (MS_U_ALPHA_REF, MS_U_BETA_REF), a disabled one gated off; the DC buses; the drive trains."""
    period_s = config[CF_DRIVE_PERIOD_S]
    for m in range(motor_state.shape[0]):
        if motor_input[m, MI_ENABLE] == 0.0:
            disable_motor(m, motor_state, motor_diag)
            continue
        a = int(motor_params[m, MP_AXIS])
        rot0 = complex(motor_scratch[m, MC_COS_THETA_E], motor_scratch[m, MC_SIN_THETA_E])
        turn = complex(motor_scratch[m, MC_COS_TURN], -motor_scratch[m, MC_SIN_TURN])
        scratch[a, SC_TORQUE] += advance_motor(m, motor_state[m, MS_U_ALPHA_REF], motor_state[m, MS_U_BETA_REF],
                                               rot0, turn, motor_scratch[m, MC_OMEGA],
                                               motor_input[m, MI_TORQUE_SCALE], motor_state, motor_diag,
                                               motor_params, config)
    for a in range(axis_state.shape[0]):
        if axis_params[a, AP_BUS_COUNT] > 0.0:
            bus_duty(a, motor_diag, motor_params, axis_diag, axis_params, config, period_s)
    if wheels.shape[0] > 0:
        advance_wheels(motor_diag, axis_state, axis_diag, axis_input, axis_params, wheels, sides, bridge,
                       bridge_state, period_s)
    else:
        for a in range(axis_state.shape[0]):
            advance_axis(a, scratch[a, SC_TORQUE], axis_input[a, AI_LOAD_TORQUE], axis_state, axis_diag,
                         axis_params, config)
