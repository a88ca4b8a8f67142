"""Compiled 10 kHz drive kernel: all motors of all simulated axes in one loop (Sec. 2, Fig. 3).

One call of :func:`drive_tick` advances every motor and axis by one drive period Ts (= PWM carrier period):

1. sensors sample the true state (encoder, current sensors; noise from pre-drawn standard normals) into a
   delay line; the controller reads the sample taken ``delay`` ticks ago (Sec. 2.1: one period);
   the magnetic scale is sampled every ``scale_period / Ts`` ticks;
2. per axis: field weakening -> speed PI; per motor: current PI with decoupling, Eq. 7 limits -> inverse Park
   with the angle advanced by (delay + 1/2) Ts -> SVPWM -> inverter (average or switching) -> exact
   current integration (:mod:`lgcf.plant.motor`);
3. per axis: summed motor torque -> rigidly coupled drive train with adhesion (:mod:`lgcf.plant.drivetrain`).

:func:`drive_chunk` runs many ticks with a per-tick speed-command array and logs state snapshots; it keeps
its full state in the arrays below, so it can be called in chunks and resumed, and a closed-loop kernel can
call :func:`drive_tick` directly (e.g. 50 ticks per 5 ms position step) with no Python in between.

State and parameter arrays (all float64; column indices are the module constants):

* ``mp[n_motors, MP_N]`` motor parameters: MP_R (ohm), MP_L (H), MP_PSI (Wb), MP_PN, MP_KT (N m/A),
  MP_IMAX (sqrt(2) I_N, A), MP_UDC (V), MP_KP_I (V/A), MP_KI_I (V/(A s)), MP_AXIS (index of the motor's
  axis), MP_DECAY (e^{-R Ts / L}).
* ``ms[n_motors, MS_N]`` motor state: MS_ID, MS_IQ (true dq currents at the tick end, A); MS_INT_D,
  MS_INT_Q (current-PI integrators, V); MS_UD_REF, MS_UQ_REF (controller dq voltage after the Eq. 7
  limit, V); MS_U_ALPHA, MS_U_BETA (period-mean applied stationary voltage, V); MS_TORQUE (period-mean
  shaft torque, N m); MS_P_ELEC (period-mean electrical input power 1.5 Re(u conj(i)), W);
  MS_TORQUE_SCALE (multiplies the torque the motor delivers, default 1: unequal sharing); MS_ENABLE
  (1 running, 0 gates off: i = 0, no torque); MS_I_PEAK, MS_U_PEAK (largest |i| at a tick end and largest
  period-mean applied |u| so far, A and V: the Eq. 7 quantities); MS_IQ_MEAS (i_q the current loop last
  used, A); MS_U_ALPHA_REF, MS_U_BETA_REF (stationary voltage reference of the last tick, V);
  MS_ENC_VALID (1 encoder working, 0 lost: the motor's angle and speed are read from the first working
  encoder of its axis, whose shafts are rigidly coupled; with none left the axis's drives trip).
* ``ap[n_axes, AP_N]`` axis parameters: AP_MASS (kg), AP_K (r_g / r_w, rad/m), AP_MU (rolling friction),
  AP_G (m/s^2), AP_V_SMOOTH (m/s), AP_ADH_SCALE, AP_J_TOT (kg m^2, summed rotors), AP_B_TOT (N m s/rad),
  AP_FIRST, AP_COUNT (the axis's motors are rows AP_FIRST .. AP_FIRST + AP_COUNT - 1 of mp/ms), AP_PN
  (pole pairs, common to the axis's motors since their shafts are coupled), AP_KP_W (A s/rad),
  AP_KI_W (A/rad) of the axis's speed PI, AP_FF_INERTIA ((m + J_tot k^2) / k, N m per m/s^2: the summed
  shaft torque that accelerates the axis).
* ``axs[n_axes, AS_N]`` axis state: AS_OMEGA (motor-shaft speed, rad/s), AS_THETA (shaft angle, rad),
  AS_SPEED (axis speed, m/s), AS_POS (axis position, m), AS_SLIP (1 while the wheels slip),
  AS_F_TRACTION (wheel/rail force, N), AS_OMEGA_REF (speed reference, rad/s), AS_LOAD_TORQUE (external
  load torque summed over the axis's shafts, N m, opposing positive speed; set it between calls),
  AS_POS_MEAS (last magnetic-scale reading, m), AS_OMEGA_FILT (filtered measured speed, rad/s), AS_INT_W
  (speed-PI integrator, A), AS_ID_REF, AS_IQ_REF (current references shared by the axis's motors, A);
  AS_COS_THETA_E .. AS_SIN_ADVANCE (scratch: cos/sin of the true theta_e, of the true omega_e Ts, of the
  filtered measured omega_e Ts and of the voltage-angle advance, rewritten every tick); AS_ACCEL_REF
  (acceleration of the speed reference, m/s^2, set by the caller: the feed-forward's input), AS_I_FF
  (the feed-forward current after the speed filter, A).
* ``dl[n_motors, delay + 1, DL_N]`` sensor delay line (DL_THETA_E, DL_OMEGA, DL_I_ALPHA, DL_I_BETA).
* ``gs[GS_N]`` global state: GS_TICK (ticks done), GS_HEAD (delay-line write slot).
* ``cfg[CF_N]`` configuration: CF_TS (s), CF_PWM (0 average, 1 switching), CF_DEAD_TIME (s),
  CF_FW (1 field weakening on), CF_U_MARGIN, CF_I_MARGIN, CF_ENC_COUNT (rad per encoder count),
  CF_SIG_THETA (rad), CF_SIG_OMEGA (rad/s), CF_SIG_I (A), CF_SIG_X (m), CF_SCALE_EVERY (ticks),
  CF_DELAY (ticks), CF_SPEED_FILTER (speed low-pass coefficient 1 - e^{-omega_f Ts}), CF_ACCEL_FF (1: the
  speed PI gets the feed-forward current of :func:`feedforward_current`).
* noise row ``z[N]`` per tick, standard normals: motor m uses z[4m .. 4m + 3] (theta_e, omega_m,
  i_alpha, i_beta), axis a uses z[4 n_motors + a] (scale); :func:`noise_width` gives N.
  :func:`drive_chunk` draws it from a seeded ``numpy.random.Generator`` (numba reproduces NumPy's
  numbers); a caller of :func:`drive_tick` passes its own row (zeros: noise-free).
* speed command ``v_cmd[n_axes]`` per tick: axis speed reference (m/s), converted with Eq. 12 (omega = k v).

Control structure: one speed PI per axis (the shafts are rigidly coupled, so per-motor speed integrators
would drift apart on their own encoder noise); its i_q* and the field-weakening i_d* go to every running
motor's own current loop (master-slave torque sharing). A disabled motor (MS_ENABLE = 0) leaves the others
to carry the load; MS_TORQUE_SCALE models a motor that delivers less torque than its current implies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import types

from ..drive.foc import (
    current_pi,
    field_weakening_id,
    q_current_limit,
    speed_pi,
)
from ..drive.tuning import drive_gains
from ..errors import LgcfError
from ..frames import inverse_clarke
from ..jit import kernel
from ..params.schema import AXES, FacilityParams
from ..plant.drivetrain import mechanics_step, rolling_friction_n
from ..plant.inverter import average_period, average_voltage, svpwm_duties, switching_period
from ..plant.motor import current_step
from ..sensors.current import current_sample
from ..sensors.encoder import count_angle_rad, encoder_sample
from ..sensors.scale import scale_sample

(MP_R, MP_L, MP_PSI, MP_PN, MP_KT, MP_IMAX, MP_UDC, MP_KP_I, MP_KI_I, MP_AXIS, MP_DECAY) = range(11)
MP_N = 11
(MS_ID, MS_IQ, MS_INT_D, MS_INT_Q, MS_UD_REF, MS_UQ_REF, MS_U_ALPHA, MS_U_BETA, MS_TORQUE, MS_P_ELEC,
 MS_TORQUE_SCALE, MS_ENABLE, MS_I_PEAK, MS_U_PEAK, MS_IQ_MEAS, MS_U_ALPHA_REF, MS_U_BETA_REF,
 MS_ENC_VALID) = range(18)
MS_N = 18
(AP_MASS, AP_K, AP_MU, AP_G, AP_V_SMOOTH, AP_ADH_SCALE, AP_J_TOT, AP_B_TOT, AP_FIRST, AP_COUNT,
 AP_PN, AP_KP_W, AP_KI_W, AP_FF_INERTIA) = range(14)
AP_N = 14
(AS_OMEGA, AS_THETA, AS_SPEED, AS_POS, AS_SLIP, AS_F_TRACTION, AS_OMEGA_REF, AS_LOAD_TORQUE,
 AS_POS_MEAS, AS_OMEGA_FILT, AS_INT_W, AS_ID_REF, AS_IQ_REF, AS_COS_THETA_E, AS_SIN_THETA_E,
 AS_COS_OMEGA_TS, AS_SIN_OMEGA_TS, AS_COS_OMEGA_FILT_TS, AS_SIN_OMEGA_FILT_TS, AS_COS_ADVANCE,
 AS_SIN_ADVANCE, AS_ACCEL_REF, AS_I_FF) = range(23)
AS_N = 23
DL_THETA_E, DL_OMEGA, DL_I_ALPHA, DL_I_BETA = range(4)
DL_N = 4
GS_TICK, GS_HEAD = range(2)
GS_N = 2
(CF_TS, CF_PWM, CF_DEAD_TIME, CF_FW, CF_U_MARGIN, CF_I_MARGIN, CF_ENC_COUNT, CF_SIG_THETA, CF_SIG_OMEGA,
 CF_SIG_I, CF_SIG_X, CF_SCALE_EVERY, CF_DELAY, CF_SPEED_FILTER, CF_ACCEL_FF) = range(15)
CF_N = 15
SQRT3 = math.sqrt(3.0)


def noise_width(n_motors: int, n_axes: int) -> int:
    """Standard normals needed per tick."""
    return 4 * n_motors + n_axes


@kernel(error_model="numpy", inline="always")
def axis_trig(axs, ap, cfg):
    """Per-axis trig of this tick: e^{j theta_e} and e^{j omega_e Ts} of the true shaft state."""
    for a in range(axs.shape[0]):
        theta_e = ap[a, AP_PN] * axs[a, AS_THETA]
        wts = ap[a, AP_PN] * axs[a, AS_OMEGA] * cfg[CF_TS]
        axs[a, AS_COS_THETA_E] = math.cos(theta_e)
        axs[a, AS_SIN_THETA_E] = math.sin(theta_e)
        axs[a, AS_COS_OMEGA_TS] = math.cos(wts)
        axs[a, AS_SIN_OMEGA_TS] = math.sin(wts)


@kernel(error_model="numpy", inline="always")
def stator_current(m, ms, mp, axs):
    """True stationary current i_alpha + j i_beta (A) of motor m."""
    a = int(mp[m, MP_AXIS])
    return complex(ms[m, MS_ID], ms[m, MS_IQ]) * complex(axs[a, AS_COS_THETA_E], axs[a, AS_SIN_THETA_E])


@kernel(error_model="numpy", inline="always")
def working_encoder(m, a, ms, mp):
    """Motor m's own encoder if it works, else the first working encoder of axis a, else -1."""
    if ms[m, MS_ENC_VALID] != 0.0:
        return m
    for j in range(ms.shape[0]):
        if int(mp[j, MP_AXIS]) == a and ms[j, MS_ENC_VALID] != 0.0:
            return j
    return -1


@kernel(error_model="numpy", inline="always")
def sample_sensors(ms, mp, axs, dl, gs, cfg, z):
    """Write this tick's sensor samples into the delay line; return the slot the controller reads."""
    depth = dl.shape[1]
    head = int(gs[GS_HEAD])
    for m in range(ms.shape[0]):
        a = int(mp[m, MP_AXIS])
        src = working_encoder(m, a, ms, mp)
        if src < 0:  # every encoder of the axis lost: its drives trip
            ms[m, MS_ENABLE] = 0.0
            src = m
        theta_e, omega = encoder_sample(axs[a, AS_THETA], axs[a, AS_OMEGA], mp[m, MP_PN], cfg[CF_ENC_COUNT],
                                        cfg[CF_SIG_THETA], cfg[CF_SIG_OMEGA], z[4 * src], z[4 * src + 1])
        i_s = stator_current(m, ms, mp, axs)
        i_alpha, i_beta = current_sample(i_s.real, i_s.imag, cfg[CF_SIG_I], z[4 * m + 2], z[4 * m + 3])
        dl[m, head, DL_THETA_E] = theta_e
        dl[m, head, DL_OMEGA] = omega
        dl[m, head, DL_I_ALPHA] = i_alpha
        dl[m, head, DL_I_BETA] = i_beta
    gs[GS_HEAD] = (head + 1) % depth
    return (head + 1) % depth


@kernel(error_model="numpy", inline="always")
def feedforward_current(a, running, mp, axs, ap):
    """Per-motor i_q (A) that drives axis a along its reference with the nominal drive train: the torque
    (m + J k^2) a_ref / k + f_r(v_ref) / k + B k v_ref (rolling friction of :mod:`lgcf.plant.drivetrain`,
    v_ref = omega_ref / k) shared by the ``running`` motors."""
    k = ap[a, AP_K]
    v_ref = axs[a, AS_OMEGA_REF] / k
    torque = (ap[a, AP_FF_INERTIA] * axs[a, AS_ACCEL_REF] + ap[a, AP_B_TOT] * k * v_ref
              + rolling_friction_n(v_ref, ap[a, AP_MU], ap[a, AP_MASS], ap[a, AP_G], ap[a, AP_V_SMOOTH]) / k)
    return torque / (running * mp[int(ap[a, AP_FIRST]), MP_KT])


@kernel(error_model="numpy", inline="always")
def control_axis(a, read, ms, mp, axs, ap, dl, cfg):
    """Speed loop of axis a (one speed PI per rigidly coupled axis, its i_q* shared by the motors).

    The measured speed is the mean over the axis's running motors' encoders, low-passed (bandwidth
    ``speed_filter_radps``); field weakening uses it with the running motors' mean measured i_q of the
    previous tick (not i_q*, which would make i_d* and i_q* chase each other at the current limit).
    Writes AS_OMEGA_FILT, AS_INT_W, AS_I_FF, AS_ID_REF, AS_IQ_REF.
    """
    first = int(ap[a, AP_FIRST])
    omega_sum = i_q_sum = 0.0
    running = 0
    for m in range(first, first + int(ap[a, AP_COUNT])):
        if ms[m, MS_ENABLE] != 0.0:
            omega_sum += dl[m, read, DL_OMEGA]
            i_q_sum += ms[m, MS_IQ_MEAS]
            running += 1
    if running == 0:
        return
    omega = axs[a, AS_OMEGA_FILT] + cfg[CF_SPEED_FILTER] * (omega_sum / running - axs[a, AS_OMEGA_FILT])
    axs[a, AS_OMEGA_FILT] = omega
    wts = ap[a, AP_PN] * omega * cfg[CF_TS]
    axs[a, AS_COS_OMEGA_FILT_TS] = math.cos(wts)
    axs[a, AS_SIN_OMEGA_FILT_TS] = math.sin(wts)
    if cfg[CF_DELAY] == 1.0:  # advance by half a period: half-angle of the rotation just computed
        c_half = math.sqrt(0.5 * (1.0 + axs[a, AS_COS_OMEGA_FILT_TS]))
        axs[a, AS_COS_ADVANCE] = c_half
        axs[a, AS_SIN_ADVANCE] = axs[a, AS_SIN_OMEGA_FILT_TS] / (2.0 * c_half)
    else:
        advance = wts * (cfg[CF_DELAY] + 0.5 - (1.0 if cfg[CF_DELAY] > 1.0 else 0.0))
        axs[a, AS_COS_ADVANCE] = math.cos(advance)
        axs[a, AS_SIN_ADVANCE] = math.sin(advance)
    i_max = cfg[CF_I_MARGIN] * mp[first, MP_IMAX]
    i_d_ref = 0.0
    if cfg[CF_FW] != 0.0:
        i_d_ref = field_weakening_id(ap[a, AP_PN] * omega, i_q_sum / running, mp[first, MP_R], mp[first, MP_L],
                                     mp[first, MP_PSI], cfg[CF_U_MARGIN] * mp[first, MP_UDC] / SQRT3, i_max)
    i_ff = 0.0
    if cfg[CF_ACCEL_FF] != 0.0:  # through the measured speed's low-pass, so that it stays in phase with it
        i_ff = axs[a, AS_I_FF] + cfg[CF_SPEED_FILTER] * (feedforward_current(a, running, mp, axs, ap) - axs[a, AS_I_FF])
        axs[a, AS_I_FF] = i_ff
    i_q_ref, int_w = speed_pi(axs[a, AS_OMEGA_REF], omega, axs[a, AS_INT_W], ap[a, AP_KP_W], ap[a, AP_KI_W],
                              q_current_limit(i_d_ref, i_max), cfg[CF_TS], i_ff)
    axs[a, AS_INT_W] = int_w
    axs[a, AS_ID_REF] = i_d_ref
    axs[a, AS_IQ_REF] = i_q_ref


@kernel(error_model="numpy", inline="always")
def control_motor(m, read, ms, mp, axs, dl, cfg):
    """Current loop of motor m from its delayed samples; returns the stationary voltage reference (V).

    Delay compensation: with a delay of one period or more, the sampled current is first carried one period
    forward through the motor model (:func:`lgcf.plant.motor.current_step`) with the voltage reference
    of the last tick and the filtered speed, so the PI acts on an estimate of the present current; any
    further delay and the half period of the zero-order hold are covered by advancing the angle.
    """
    a = int(mp[m, MP_AXIS])
    ts = cfg[CF_TS]
    theta_e = dl[m, read, DL_THETA_E]
    omega_e = mp[m, MP_PN] * axs[a, AS_OMEGA_FILT]
    frame = complex(math.cos(theta_e), -math.sin(theta_e))
    i_dq = complex(dl[m, read, DL_I_ALPHA], dl[m, read, DL_I_BETA]) * frame
    if cfg[CF_DELAY] >= 1.0:
        u_dq0 = complex(ms[m, MS_U_ALPHA_REF], ms[m, MS_U_BETA_REF]) * frame
        turn = complex(axs[a, AS_COS_OMEGA_FILT_TS], -axs[a, AS_SIN_OMEGA_FILT_TS])
        i_dq = current_step(i_dq, u_dq0, turn, mp[m, MP_DECAY], omega_e, mp[m, MP_R], mp[m, MP_L],
                            mp[m, MP_PSI])
        frame = frame * turn
    u_d, u_q, int_d, int_q = current_pi(
        axs[a, AS_ID_REF], axs[a, AS_IQ_REF], i_dq.real, i_dq.imag, omega_e, ms[m, MS_INT_D], ms[m, MS_INT_Q],
        mp[m, MP_KP_I], mp[m, MP_KI_I], mp[m, MP_L], mp[m, MP_PSI], mp[m, MP_UDC] / SQRT3, ts)
    ms[m, MS_INT_D] = int_d
    ms[m, MS_INT_Q] = int_q
    ms[m, MS_IQ_MEAS] = i_dq.imag
    ms[m, MS_UD_REF] = u_d
    ms[m, MS_UQ_REF] = u_q
    u_s = complex(u_d, u_q) * complex(axs[a, AS_COS_ADVANCE], axs[a, AS_SIN_ADVANCE]) * frame.conjugate()
    ms[m, MS_U_ALPHA_REF] = u_s.real
    ms[m, MS_U_BETA_REF] = u_s.imag
    return u_s.real, u_s.imag


@kernel(error_model="numpy", inline="always")
def advance_motor(m, u_alpha, u_beta, ms, mp, axs, cfg):
    """Modulate, switch and integrate motor m's currents over one period; store torque and power."""
    a = int(mp[m, MP_AXIS])
    ts = cfg[CF_TS]
    rot0 = complex(axs[a, AS_COS_THETA_E], axs[a, AS_SIN_THETA_E])
    omega_e = mp[m, MP_PN] * axs[a, AS_OMEGA]
    i_dq = complex(ms[m, MS_ID], ms[m, MS_IQ])
    u_dc = mp[m, MP_UDC]
    linear = u_alpha * u_alpha + u_beta * u_beta <= u_dc * u_dc / 3.0
    if cfg[CF_PWM] == 0.0 and cfg[CF_DEAD_TIME] == 0.0 and linear:
        u_s = complex(u_alpha, u_beta)  # SVPWM reproduces a reference inside its linear range exactly
    else:
        i_s = i_dq * rot0
        i_a, i_b, i_c = inverse_clarke(i_s.real, i_s.imag)
        d_a, d_b, d_c = svpwm_duties(u_alpha, u_beta, u_dc)
        if cfg[CF_PWM] != 0.0:
            i_dq, u_s, i_q_mean, p_elec = switching_period(
                i_dq, rot0, omega_e, d_a, d_b, d_c, i_a, i_b, i_c, cfg[CF_DEAD_TIME], ts, u_dc,
                mp[m, MP_R], mp[m, MP_L], mp[m, MP_PSI])
        else:
            u_s = average_voltage(d_a, d_b, d_c, i_a, i_b, i_c, cfg[CF_DEAD_TIME], ts, u_dc)
    if cfg[CF_PWM] == 0.0:
        turn = complex(axs[a, AS_COS_OMEGA_TS], -axs[a, AS_SIN_OMEGA_TS])
        i_dq, i_q_mean, p_elec = average_period(i_dq, u_s, rot0, turn, mp[m, MP_DECAY], omega_e,
                                                mp[m, MP_R], mp[m, MP_L], mp[m, MP_PSI])
    ms[m, MS_ID] = i_dq.real
    ms[m, MS_IQ] = i_dq.imag
    ms[m, MS_U_ALPHA] = u_s.real
    ms[m, MS_U_BETA] = u_s.imag
    ms[m, MS_TORQUE] = ms[m, MS_TORQUE_SCALE] * mp[m, MP_KT] * i_q_mean
    ms[m, MS_P_ELEC] = p_elec
    i2 = i_dq.real * i_dq.real + i_dq.imag * i_dq.imag
    if i2 > ms[m, MS_I_PEAK] * ms[m, MS_I_PEAK]:
        ms[m, MS_I_PEAK] = math.sqrt(i2)
    u2 = u_s.real * u_s.real + u_s.imag * u_s.imag
    if u2 > ms[m, MS_U_PEAK] * ms[m, MS_U_PEAK]:
        ms[m, MS_U_PEAK] = math.sqrt(u2)


@kernel(error_model="numpy", inline="always")
def disable_motor(m, ms):
    """Gates off: no current, no torque, integrators cleared."""
    for c in (MS_ID, MS_IQ, MS_INT_D, MS_INT_Q, MS_UD_REF, MS_UQ_REF, MS_U_ALPHA, MS_U_BETA, MS_TORQUE,
              MS_P_ELEC, MS_IQ_MEAS, MS_U_ALPHA_REF, MS_U_BETA_REF):
        ms[m, c] = 0.0


@kernel(error_model="numpy", inline="always")
def advance_axis(a, ms, ap, axs, cfg):
    """Sum the axis's motor torques and advance its drive train by one period."""
    ts = cfg[CF_TS]
    first = int(ap[a, AP_FIRST])
    torque = 0.0
    for m in range(first, first + int(ap[a, AP_COUNT])):
        torque += ms[m, MS_TORQUE]
    omega0 = axs[a, AS_OMEGA]
    omega, speed, slip, force = mechanics_step(
        omega0, axs[a, AS_SPEED], axs[a, AS_SLIP], torque, axs[a, AS_LOAD_TORQUE], ap[a, AP_J_TOT],
        ap[a, AP_B_TOT], ap[a, AP_K], ap[a, AP_MASS], ap[a, AP_MU], ap[a, AP_G], ap[a, AP_V_SMOOTH],
        ap[a, AP_ADH_SCALE], ts)
    axs[a, AS_THETA] += omega0 * ts
    axs[a, AS_POS] += 0.5 * (axs[a, AS_SPEED] + speed) * ts
    axs[a, AS_OMEGA] = omega
    axs[a, AS_SPEED] = speed
    axs[a, AS_SLIP] = slip
    axs[a, AS_F_TRACTION] = force


@kernel(error_model="numpy")
def drive_tick(ms, mp, axs, ap, dl, gs, cfg, v_cmd, z):
    """Advance all motors and axes by one drive period with axis speed commands ``v_cmd`` (m/s)."""
    axis_trig(axs, ap, cfg)
    read = sample_sensors(ms, mp, axs, dl, gs, cfg, z)
    n_m = ms.shape[0]
    if int(gs[GS_TICK]) % int(cfg[CF_SCALE_EVERY]) == 0:
        for a in range(axs.shape[0]):
            axs[a, AS_POS_MEAS] = scale_sample(axs[a, AS_POS], cfg[CF_SIG_X], z[4 * n_m + a])
    for a in range(axs.shape[0]):
        axs[a, AS_OMEGA_REF] = ap[a, AP_K] * v_cmd[a]
        control_axis(a, read, ms, mp, axs, ap, dl, cfg)
    for m in range(n_m):
        if ms[m, MS_ENABLE] == 0.0:
            disable_motor(m, ms)
            continue
        u_alpha, u_beta = control_motor(m, read, ms, mp, axs, dl, cfg)
        advance_motor(m, u_alpha, u_beta, ms, mp, axs, cfg)
    for a in range(axs.shape[0]):
        advance_axis(a, ms, ap, axs, cfg)
    gs[GS_TICK] += 1.0


@kernel(error_model="numpy")
def drive_chunk(ms, mp, axs, ap, dl, gs, cfg, v_cmd, rng, mlog, alog, log_every):
    """Run ``v_cmd.shape[0]`` ticks; ``v_cmd[k]`` feeds tick k, whose noise row is drawn from ``rng``.

    ``rng`` is a ``numpy.random.Generator`` (numba draws the same numbers as NumPy, and advances its
    state in place, so consecutive chunks continue one stream). After every ``log_every`` ticks the rows
    of ``ms`` and ``axs`` are copied into ``mlog[r]`` and ``alog[r]`` (r = 0, 1, ...; rows beyond the
    logs' length are not written).
    """
    z = np.empty(4 * ms.shape[0] + axs.shape[0])
    for k in range(v_cmd.shape[0]):
        for j in range(z.shape[0]):
            z[j] = rng.standard_normal()
        drive_tick(ms, mp, axs, ap, dl, gs, cfg, v_cmd[k], z)
        if (k + 1) % log_every == 0:
            r = (k + 1) // log_every - 1
            if r < mlog.shape[0]:
                mlog[r] = ms
                alog[r] = axs


PWM_MODES = ("average", "switching")
_F1, _F2, _F3 = (types.Array(types.float64, n, "C") for n in (1, 2, 3))
DRIVE_ARRAYS_TYPE = types.Tuple((_F2, _F2, _F2, _F2, _F3, _F1, _F1))


@dataclass
class DriveArrays:
    """The kernel's arrays for one set of axes (layout in the module docstring); pass them in this order."""

    ms: np.ndarray
    mp: np.ndarray
    axs: np.ndarray
    ap: np.ndarray
    dl: np.ndarray
    gs: np.ndarray
    cfg: np.ndarray
    axes: tuple

    def kernel_args(self) -> tuple:
        """The arrays in kernel order, of numba type :data:`DRIVE_ARRAYS_TYPE`."""
        return self.ms, self.mp, self.axs, self.ap, self.dl, self.gs, self.cfg

    @property
    def n_motors(self) -> int:
        return self.ms.shape[0]

    def motors_of(self, axis: str) -> range:
        """Rows of ``ms``/``mp`` that belong to ``axis``."""
        a = self.axes.index(axis)
        first = int(self.ap[a, AP_FIRST])
        return range(first, first + int(self.ap[a, AP_COUNT]))


def build_drive(params: FacilityParams, axes=AXES, pwm: str = "average", speed0_mps=None,
                load_torque_nm=0.0, position0_m=0.0) -> DriveArrays:
    """Kernel arrays for ``axes`` (crane motors first) at ``position0_m``, at rest or at ``speed0_mps``.

    ``load_torque_nm`` is the external load torque at each motor shaft (N m per motor, one value or one per
    axis). Gains come from :func:`lgcf.drive.tuning.drive_gains`.
    """
    if pwm not in PWM_MODES:
        raise LgcfError(f"pwm = {pwm!r}: must be one of {', '.join(PWM_MODES)}")
    axes = tuple(axes)
    n_a = len(axes)
    speed0 = np.zeros(n_a) if speed0_mps is None else np.broadcast_to(np.asarray(speed0_mps, float), (n_a,))
    load = np.broadcast_to(np.asarray(load_torque_nm, float), (n_a,))
    position0 = np.broadcast_to(np.asarray(position0_m, float), (n_a,))
    s, d = params.sensors, params.drive
    counts = [params.axis(name).n_motors for name in axes]
    n_m = sum(counts)
    mp = np.zeros((n_m, MP_N))
    ap = np.zeros((n_a, AP_N))
    axs = np.zeros((n_a, AS_N))
    first = 0
    for a, name in enumerate(axes):
        ax = params.axis(name)
        mot = ax.motor
        g = drive_gains(ax, d, s.drive_period_s)
        rows = slice(first, first + ax.n_motors)
        mp[rows, MP_R] = mot.resistance_ohm
        mp[rows, MP_L] = mot.inductance_h
        mp[rows, MP_PSI] = mot.flux_wb
        mp[rows, MP_PN] = mot.pole_pairs
        mp[rows, MP_KT] = mot.torque_constant_nm_per_a
        mp[rows, MP_IMAX] = mot.current_limit_a
        mp[rows, MP_UDC] = mot.dc_bus_v
        mp[rows, MP_KP_I] = g.kp_current_v_per_a
        mp[rows, MP_KI_I] = g.ki_current_v_per_as
        mp[rows, MP_AXIS] = a
        mp[rows, MP_DECAY] = math.exp(-mot.resistance_ohm * s.drive_period_s / mot.inductance_h)
        k = ax.gear_ratio / ax.wheel_radius_m
        ap[a] = 0.0
        ap[a, AP_MASS] = ax.mass_kg
        ap[a, AP_K] = k
        ap[a, AP_MU] = ax.rolling_friction
        ap[a, AP_G] = params.gravity_mps2
        ap[a, AP_V_SMOOTH] = d.friction_smoothing_mps
        ap[a, AP_ADH_SCALE] = d.adhesion_scale
        ap[a, AP_J_TOT] = ax.n_motors * mot.inertia_kgm2
        ap[a, AP_B_TOT] = ax.n_motors * mot.damping_nms
        ap[a, AP_FIRST] = first
        ap[a, AP_COUNT] = ax.n_motors
        ap[a, AP_PN] = mot.pole_pairs
        ap[a, AP_KP_W] = g.kp_speed_a_per_radps
        ap[a, AP_KI_W] = g.ki_speed_a_per_rad
        ap[a, AP_FF_INERTIA] = (ax.mass_kg + ap[a, AP_J_TOT] * k * k) / k
        axs[a, AS_SPEED] = speed0[a]
        axs[a, AS_POS] = position0[a]
        axs[a, AS_POS_MEAS] = position0[a]
        axs[a, AS_OMEGA] = k * speed0[a]
        axs[a, AS_OMEGA_REF] = k * speed0[a]
        axs[a, AS_OMEGA_FILT] = k * speed0[a]
        axs[a, AS_LOAD_TORQUE] = ax.n_motors * load[a]
        first += ax.n_motors
    ms = np.zeros((n_m, MS_N))
    ms[:, MS_TORQUE_SCALE] = 1.0
    ms[:, MS_ENABLE] = 1.0
    ms[:, MS_ENC_VALID] = 1.0
    cfg = np.zeros(CF_N)
    cfg[CF_TS] = s.drive_period_s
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
    dl = np.zeros((n_m, s.drive_delay_samples + 1, DL_N))
    dl[:, :, DL_OMEGA] = axs[mp[:, MP_AXIS].astype(int), AS_OMEGA][:, None]
    return DriveArrays(ms, mp, axs, ap, dl, np.zeros(GS_N), cfg, axes)
