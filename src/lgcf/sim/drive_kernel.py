"""Compiled 10 kHz drive kernel: all motors of all simulated axes in one loop (Sec. 2, Fig. 3).

Each tick of :func:`run_ticks` advances every motor and axis by one drive period T_d (= PWM carrier period;
the position loop's period is Ts):

1. sensors sample the true state (encoder, current sensors; noise from pre-drawn standard normals) into a
   delay line; the controller reads theta_e and the currents sampled ``delay`` ticks ago (Sec. 2.1: one
   period) and the speed of this tick (or as late, CF_SPEED_DELAYED); the magnetic scale is sampled every
   ``scale_period / T_d`` ticks;
2. per axis: field weakening -> speed PI; per motor: current PI with decoupling, Eq. 7 limits -> inverse Park
   with the angle advanced by (delay + 1/2) T_d -> SVPWM -> inverter (average or switching) -> exact
   current integration (:mod:`lgcf.plant.motor`);
3. per axis: summed motor torque -> rigidly coupled drive train with adhesion (:mod:`lgcf.plant.drivetrain`).

:func:`drive_chunk` runs many ticks with a per-tick speed-command array and logs state and diagnostics
snapshots; the kernel keeps everything it needs in the arrays below, so it can be called in chunks and
resumed, and a closed-loop kernel can call :func:`run_ticks` directly (e.g. 50 ticks per 5 ms position
step) with no Python in between.

The arrays, all float64 and C-contiguous, travel as one tuple in this order (:meth:`DriveArrays.kernel_args`,
numba type :data:`DRIVE_ARRAYS_TYPE`); each holds one kind of thing, its columns are the module constants
with the array's prefix. State (what the next tick needs):

* ``motor_state[n_motors, MS_N]``: MS_ID, MS_IQ (true dq currents at the tick end, A); MS_INT_D, MS_INT_Q
  (current-PI integrators, V); MS_IQ_MEAS (i_q the current loop last used, A); MS_U_ALPHA_REF,
  MS_U_BETA_REF (stationary voltage reference of the last tick, V).
* ``axis_state[n_axes, AS_N]``: AS_OMEGA (motor-shaft speed, rad/s), AS_THETA (shaft angle, rad), AS_SPEED
  (axis speed, m/s), AS_POS (axis position, m), AS_SLIP (1 while the wheels slip), AS_POS_MEAS (last
  magnetic-scale reading, m), AS_OMEGA_FILT (filtered measured speed, rad/s), AS_INT_W (speed-PI
  integrator, A), AS_I_FF (the feed-forward current after the speed filter, A).
* ``delay_line[n_motors, delay + 1, DL_N]``: sensor samples DL_THETA_E (rad), DL_OMEGA (rad/s), DL_I_ALPHA,
  DL_I_BETA (A).
* ``global_state[GS_N]``: GS_TICK (ticks done), GS_HEAD (delay-line write slot).

Diagnostics (written for logs and metrics, never read to advance the state):

* ``motor_diag[n_motors, MD_N]``: MD_UD_REF, MD_UQ_REF (controller dq voltage after the Eq. 7 limit, V);
  MD_U_ALPHA, MD_U_BETA (period-mean applied stationary voltage, V); MD_TORQUE (period-mean shaft torque,
  N m); MD_P_ELEC (period-mean electrical input power 1.5 Re(u conj(i)), W); MD_I_PEAK, MD_U_PEAK (largest
  |i| at a tick end and largest period-mean applied |u| so far, A and V: the Eq. 7 quantities); MD_I2_INT
  (running integral of |i_dq|^2 at the tick ends, A^2 s: the copper heating; |i_dq| is the phase-current
  amplitude, so the phase RMS current over a time T is sqrt(MD_I2_INT / (2 T))).
* ``axis_diag[n_axes, AD_N]``: AD_ID_REF, AD_IQ_REF (current references of the axis's motors, A);
  AD_F_TRACTION (wheel/rail force, N). The axis's motors share one DC bus, whose power P_bus is the sum of
  their MD_P_ELEC (W, lossless inverter): AD_E_REGEN (running integral of max(-P_bus, 0), J: the energy
  returned to the bus), AD_E_REGEN_RUN (the same since the bus last drew power, J), AD_E_REGEN_RUN_PEAK
  (largest AD_E_REGEN_RUN so far, J: the energy of the longest braking), AD_P_REGEN_PEAK (largest
  -P_bus, W), AD_I_BUS_PEAK (largest |P_bus| / U_dc, A: the DC-bus current).

Fault and external inputs (set by the caller between calls; the kernel writes only MI_ENABLE, see below):

* ``motor_input[n_motors, MI_N]``: MI_TORQUE_SCALE (multiplies the torque the motor delivers, default 1:
  unequal sharing); MI_ENABLE (1 running, 0 gates off: i = 0, no torque); MI_ENCODER_VALID (1 encoder
  working, 0 lost: the motor's angle and speed are read from the first working encoder of its axis, whose
  shafts are rigidly coupled; with none left the kernel sets the axis's MI_ENABLE to 0).
* ``axis_input[n_axes, AI_N]``: AI_LOAD_TORQUE (external load torque summed over the axis's shafts, N m,
  opposing positive speed); AI_ACCEL_REF (acceleration of the speed reference, m/s^2: the feed-forward's
  input).

Scratch (rewritten every tick before it is read):

* ``scratch[n_axes, SC_N]``: SC_COS_THETA_E, SC_SIN_THETA_E (true theta_e); SC_COS_TURN, SC_SIN_TURN (true
  omega_e T_d); SC_COS_TURN_FILT, SC_SIN_TURN_FILT (filtered measured omega_e T_d); SC_COS_ADVANCE,
  SC_SIN_ADVANCE (voltage-angle advance); SC_ID_REF, SC_IQ_REF (current references, A); SC_TORQUE (summed
  shaft torque of the axis's motors, N m).

Parameters and configuration (set by :func:`build_drive`; the true plant's in ``motor_params`` and
``axis_params``, the controllers' in the nominal arrays; the bus-sag and encoder-burst faults of
:func:`lgcf.sim.closed_loop.apply_drive_fault` change MP_UDC and CF_SIG_THETA, CF_SIG_OMEGA):

* ``motor_params[n_motors, MP_N]``: MP_R (ohm), MP_L (H), MP_PSI (Wb), MP_PN, MP_KT (N m/A), MP_IMAX
  (sqrt(2) I_N, A), MP_UDC (V), MP_KP_I (V/A), MP_KI_I (V/(A s)), MP_AXIS (index of the motor's axis),
  MP_DECAY (e^{-R T_d / L}), MP_IQ_MAX (the speed PI's i_q* limit, A: T_out / k_t of Eq. 10 with
  ``drive.torque_limit = "eq10"``, CF_I_MARGIN MP_IMAX with ``"current"``).
* ``axis_params[n_axes, AP_N]``: AP_MASS (kg; with the planar bridge the load its wheels carry over g,
  the cable's pull included, which its rolling friction sees), AP_K (r_g / r_w, rad/m), AP_MU (rolling friction), AP_G
  (m/s^2), AP_V_SMOOTH (m/s), AP_ADH_SCALE, AP_J_TOT (kg m^2, summed rotors), AP_B_TOT (N m s/rad),
  AP_FIRST, AP_COUNT (the axis's motors are rows AP_FIRST .. AP_FIRST + AP_COUNT - 1 of the motor arrays),
  AP_PN (pole pairs, common to the axis's motors since their shafts are coupled), AP_KP_W (A s/rad),
  AP_KI_W (A/rad) of the axis's speed PI, AP_FF_INERTIA ((m + J_tot k^2) / k, N m per m/s^2: the summed
  shaft torque that accelerates the axis).
* ``motor_nominal[n_motors, MP_N]``, ``axis_nominal[n_axes, AP_N]``: the same layouts with the controllers'
  nominal values (:meth:`lgcf.params.FacilityParams.plant_params` gives the plant its own). The control
  code (speed and current PI, current predictor, decoupling, field weakening, feed-forward, Eq. 12's
  omega_ref = k v) reads only these, and of the plant arrays only MP_UDC (the drive measures its bus); the
  plant code (motors, inverter, drive train, sensors) reads only ``motor_params`` and ``axis_params``. The
  controller columns (gains, limits, AP_FF_INERTIA) are the nominal's in both.
* ``config[CF_N]``: CF_DRIVE_PERIOD_S (T_d, s), CF_PWM (0 average, 1 switching), CF_DEAD_TIME (s), CF_FW
  (1 field weakening on), CF_U_MARGIN, CF_I_MARGIN, CF_ENC_COUNT (rad per encoder count), CF_SIG_THETA
  (rad), CF_SIG_OMEGA (rad/s), CF_SIG_I (A), CF_SIG_X (m), CF_SCALE_EVERY (ticks), CF_DELAY (ticks),
  CF_SPEED_FILTER (speed low-pass coefficient 1 - e^{-omega_f T_d}), CF_ACCEL_FF (1: the speed PI gets the
  feed-forward current of :func:`feedforward_current`), CF_SPEED_DELAYED (1: the speed loop reads the
  encoder speed CF_DELAY ticks late like theta_e and the currents; 0: this tick's sample, the paper's Sec.
  2.1, which delays only theta_e, i_d and i_q); CF_SYNC (the planar bridge's scheme, an index of
  ``SYNC_SCHEMES``), CF_KP_SKEW (1/s), CF_KI_SKEW (1/s^2) of its speed-reference coupling, CF_KP_SKEW_I
  (A/m), CF_KD_SKEW_I (A s/m) of its current-level coupling, CF_SPAN (nominal rail span, m),
  CF_TROLLEY_MASS (nominal trolley mass, kg); CF_DOB (1: the speed loops' disturbance observer on),
  CF_DOB_BW (its bandwidth, rad/s), CF_DOB_GAIN (1 - e^{-w_q T_d}).

The planar bridge (``bridge.model = "planar"``, :mod:`lgcf.plant.bridge`): the crane's two end trucks are
two kernel axes (rows 0 and 1, left and right, each with half its motors; the trolley row 2), each with
its own speed loop and scale; AP_POSITION_AXIS maps a kernel axis to its position axis, AP_BUS_COUNT is
the number of motors on the DC bus that starts at its first motor (0: counted with the previous row).
``motor_scratch[n_motors, MC_N]`` holds each motor's true e^{j theta_e} and e^{j omega_e T_d} of the tick
(its axis's with rigid shafts, its own wheel's with the planar bridge); ``wheels``, ``sides``, ``bridge``,
``bridge_state`` are the planar bridge's arrays (layouts in :mod:`lgcf.plant.bridge`; no rows for the
rigid axes). AS_DOB is a speed loop's observer state (N m), AI_SCALE_VALID (1 working, 0 lost: the
reading then follows the axis's encoders), GS_SKEW_INT the cross-coupling's skew integral (m s).

Per tick k, outside the tuple:

* noise row ``noise[k, N]``, standard normals: motor m uses columns 4m .. 4m + 3 (theta_e, omega_m, i_alpha,
  i_beta), axis a column 4 n_motors + a (scale); :func:`noise_width` gives N. :func:`drive_chunk` draws
  the rows from a seeded ``numpy.random.Generator`` (numba reproduces NumPy's numbers); a caller of
  :func:`run_ticks` passes its own rows (zeros: noise-free).
* speed command ``v_cmd_mps[k, n_axes]``: axis speed reference (m/s), converted with Eq. 12 (omega = k v).

Control structure: one speed PI per axis (the shafts are rigidly coupled, so per-motor speed integrators
would drift apart on their own encoder noise); its i_q* and the field-weakening i_d* go to every running
motor's own current loop (master-slave torque sharing). A disabled motor (MI_ENABLE = 0) leaves the others
to carry the load; MI_TORQUE_SCALE models a motor that delivers less torque than its current implies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import types

from ..choices import PWM_MODES
from ..drive.foc import (
    current_pi,
    field_weakening_id,
    q_current_limit,
    speed_pi,
)
from ..drive.sync import (
    SYNC_CROSS_COUPLED,
    SYNC_MASTER_SLAVE,
    end_truck_extra_mass_kg,
    observer_step,
    skew_correction_mps,
    skew_current_a,
)
from ..drive.tuning import drive_gains
from ..errors import LgcfError
from ..frames import inverse_clarke
from ..jit import kernel
from ..params.derived import iq_limit_a
from ..params.schema import AXES, RAILS, SYNC_SCHEMES, FacilityParams
from ..plant import bridge as br
from ..plant.drivetrain import mechanics_step, rolling_friction_n
from ..plant.inverter import average_period, average_voltage, svpwm_duties, switching_period
from ..plant.motor import current_step
from ..sensors.current import current_sample
from ..sensors.encoder import count_angle_rad, encoder_sample
from ..sensors.scale import scale_sample

MS_ID, MS_IQ, MS_INT_D, MS_INT_Q, MS_IQ_MEAS, MS_U_ALPHA_REF, MS_U_BETA_REF = range(7)
MS_N = 7
(AS_OMEGA, AS_THETA, AS_SPEED, AS_POS, AS_SLIP, AS_POS_MEAS, AS_OMEGA_FILT, AS_INT_W, AS_I_FF,
 AS_DOB) = range(10)
AS_N = 10
DL_THETA_E, DL_OMEGA, DL_I_ALPHA, DL_I_BETA = range(4)
DL_N = 4
GS_TICK, GS_HEAD, GS_SKEW_INT = range(3)
GS_N = 3
MD_UD_REF, MD_UQ_REF, MD_U_ALPHA, MD_U_BETA, MD_TORQUE, MD_P_ELEC, MD_I_PEAK, MD_U_PEAK, MD_I2_INT = range(9)
MD_N = 9
(AD_ID_REF, AD_IQ_REF, AD_F_TRACTION, AD_E_REGEN, AD_E_REGEN_RUN, AD_E_REGEN_RUN_PEAK, AD_P_REGEN_PEAK,
 AD_I_BUS_PEAK) = range(8)
AD_N = 8
MI_TORQUE_SCALE, MI_ENABLE, MI_ENCODER_VALID = range(3)
MI_N = 3
AI_LOAD_TORQUE, AI_ACCEL_REF, AI_SCALE_VALID = range(3)
AI_N = 3
(SC_COS_THETA_E, SC_SIN_THETA_E, SC_COS_TURN, SC_SIN_TURN, SC_COS_TURN_FILT, SC_SIN_TURN_FILT, SC_COS_ADVANCE,
 SC_SIN_ADVANCE, SC_ID_REF, SC_IQ_REF, SC_TORQUE) = range(11)
SC_N = 11
MC_COS_THETA_E, MC_SIN_THETA_E, MC_COS_TURN, MC_SIN_TURN = range(4)
MC_N = 4
(MP_R, MP_L, MP_PSI, MP_PN, MP_KT, MP_IMAX, MP_UDC, MP_KP_I, MP_KI_I, MP_AXIS, MP_DECAY, MP_IQ_MAX) = range(12)
MP_N = 12
(AP_MASS, AP_K, AP_MU, AP_G, AP_V_SMOOTH, AP_ADH_SCALE, AP_J_TOT, AP_B_TOT, AP_FIRST, AP_COUNT,
 AP_PN, AP_KP_W, AP_KI_W, AP_FF_INERTIA, AP_POSITION_AXIS, AP_BUS_COUNT) = range(16)
AP_N = 16
(CF_DRIVE_PERIOD_S, CF_PWM, CF_DEAD_TIME, CF_FW, CF_U_MARGIN, CF_I_MARGIN, CF_ENC_COUNT, CF_SIG_THETA,
 CF_SIG_OMEGA, CF_SIG_I, CF_SIG_X, CF_SCALE_EVERY, CF_DELAY, CF_SPEED_FILTER, CF_ACCEL_FF,
 CF_SPEED_DELAYED, CF_SYNC, CF_KP_SKEW, CF_KI_SKEW, CF_DOB, CF_DOB_BW, CF_DOB_GAIN, CF_SPAN,
 CF_TROLLEY_MASS, CF_KP_SKEW_I, CF_KD_SKEW_I) = range(26)
CF_N = 26
SQRT3 = math.sqrt(3.0)


def noise_width(n_motors: int, n_axes: int) -> int:
    """Standard normals needed per tick (``n_axes`` counts the kernel's axes: with the planar bridge the
    crane's two end trucks are two)."""
    return 4 * n_motors + n_axes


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
    """Scratch of this tick (drive period ``period_s``): e^{j theta_e} and e^{j omega_e T_d} of the true shaft
    state, per axis (rigidly coupled shafts) and per motor (its axis's, or with per-wheel shafts, ``wheels``
    not empty, its own: the wheel's carried rotation, stepped on here); the torque sum cleared."""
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


@kernel(error_model="numpy", inline="always")
def stator_current(m, motor_state, motor_scratch):
    """True stationary current i_alpha + j i_beta (A) of motor m."""
    return (complex(motor_state[m, MS_ID], motor_state[m, MS_IQ])
            * complex(motor_scratch[m, MC_COS_THETA_E], motor_scratch[m, MC_SIN_THETA_E]))


@kernel(error_model="numpy", inline="always")
def working_encoder(a, motor_input, motor_params):
    """The first motor of axis a whose encoder works, else -1."""
    for j in range(motor_input.shape[0]):
        if int(motor_params[j, MP_AXIS]) == a and motor_input[j, MI_ENCODER_VALID] != 0.0:
            return j
    return -1


@kernel(error_model="numpy", inline="always")
def sample_sensors(head, motor_state, motor_input, motor_params, axis_state, motor_scratch, wheels, delay_line,
                   config, noise, k):
    """Write this tick's sensor samples (standard normals ``noise[k]``) into slot ``head`` of the delay line; an
    encoder reads its axis's shaft, or with per-wheel shafts (``wheels`` not empty) its own motor's."""
    for m in range(motor_state.shape[0]):
        a = int(motor_params[m, MP_AXIS])
        src = m
        if motor_input[m, MI_ENCODER_VALID] == 0.0:
            src = working_encoder(a, motor_input, motor_params)
            if src < 0:  # every encoder of the axis lost: its drives trip
                motor_input[m, MI_ENABLE] = 0.0
                src = m
        if wheels.shape[0] > 0:
            theta, omega_m = wheels[src, br.WH_THETA], wheels[src, br.WH_OMEGA]
        else:
            theta, omega_m = axis_state[a, AS_THETA], axis_state[a, AS_OMEGA]
        theta_e, omega = encoder_sample(theta, omega_m, motor_params[m, MP_PN], config[CF_ENC_COUNT],
                                        config[CF_SIG_THETA], config[CF_SIG_OMEGA], noise[k, 4 * src],
                                        noise[k, 4 * src + 1])
        i_s = stator_current(m, motor_state, motor_scratch)
        i_alpha, i_beta = current_sample(i_s.real, i_s.imag, config[CF_SIG_I], noise[k, 4 * m + 2],
                                          noise[k, 4 * m + 3])
        delay_line[m, head, DL_THETA_E] = theta_e
        delay_line[m, head, DL_OMEGA] = omega
        delay_line[m, head, DL_I_ALPHA] = i_alpha
        delay_line[m, head, DL_I_BETA] = i_beta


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
    The controller's models and gains are the nominal ones (``motor_nominal``, ``axis_nominal``); of the plant
    arrays it reads only the DC-bus voltage, which the drive measures.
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
    (e^{j angle}); returns the stationary voltage reference and the dq voltage after the Eq. 7 limit (V).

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
    return u_s.real, u_s.imag, u_d, u_q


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
def bus_duty(a, motor_diag, motor_params, axis_diag, axis_params, period_s):
    """Accumulate the DC-bus figures of the bus on which axis a's motors (and the AP_BUS_COUNT motors from
    its first on: both end trucks of a planar bridge) share, from this tick's motor powers."""
    first = int(axis_params[a, AP_FIRST])
    p_bus = 0.0
    for m in range(first, first + int(axis_params[a, AP_BUS_COUNT])):
        p_bus += motor_diag[m, MD_P_ELEC]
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


@kernel(error_model="numpy", allocates=False)
def run_ticks(motor_state, axis_state, delay_line, global_state, motor_diag, axis_diag, motor_input, axis_input,
              scratch, motor_params, axis_params, motor_nominal, axis_nominal, config, motor_scratch, wheels, sides,
              bridge, bridge_state, v_cmd_mps, noise):
    """Advance all motors and axes by ``v_cmd_mps.shape[0]`` drive periods, tick k with the axis speed commands
    ``v_cmd_mps[k]`` (m/s) and the standard normals ``noise[k]``; the arrays in the order of
    :meth:`DriveArrays.kernel_args`."""
    n_m, n_a = motor_state.shape[0], axis_state.shape[0]
    planar = wheels.shape[0] > 0
    for k in range(v_cmd_mps.shape[0]):
        start_tick(config[CF_DRIVE_PERIOD_S], axis_state, axis_params, scratch, motor_params, motor_scratch, wheels)
        head = int(global_state[GS_HEAD])
        sample_sensors(head, motor_state, motor_input, motor_params, axis_state, motor_scratch, wheels, delay_line,
                       config, noise, k)
        read = (head + 1) % delay_line.shape[1]  # the controller reads the sample taken CF_DELAY ticks ago
        global_state[GS_HEAD] = read
        if int(global_state[GS_TICK]) % int(config[CF_SCALE_EVERY]) == 0:
            for a in range(n_a):
                if axis_input[a, AI_SCALE_VALID] != 0.0:
                    axis_state[a, AS_POS_MEAS] = scale_sample(axis_state[a, AS_POS], config[CF_SIG_X],
                                                              noise[k, 4 * n_m + a])
        dv = extra = 0.0
        bridge_sides = planar and n_a > 1 and sides[0, br.SD_RAIL] == 0.0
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
            control_axis(a, head, read, axis_nominal[a, AP_K] * v_ref, axis_input[a, AI_ACCEL_REF],
                         motor_state, motor_input, motor_params, motor_nominal, axis_state, axis_nominal, scratch,
                         delay_line, config, extra_mass)
        if bridge_sides and config[CF_SYNC] == SYNC_MASTER_SLAVE:
            scratch[1, SC_IQ_REF] = scratch[0, SC_IQ_REF]  # torque following: the right truck takes the left's
        if bridge_sides and config[CF_SYNC] == SYNC_CROSS_COUPLED:
            skew_torque(axis_state, axis_nominal, motor_nominal, scratch, config)
        for a in range(n_a):
            axis_diag[a, AD_ID_REF] = scratch[a, SC_ID_REF]
            axis_diag[a, AD_IQ_REF] = scratch[a, SC_IQ_REF]
            if axis_input[a, AI_SCALE_VALID] == 0.0:  # a lost scale: odometry from the axis's encoders
                axis_state[a, AS_POS_MEAS] += axis_state[a, AS_OMEGA_FILT] / axis_nominal[a, AP_K] * config[
                    CF_DRIVE_PERIOD_S]
        for m in range(n_m):
            if motor_input[m, MI_ENABLE] == 0.0:
                disable_motor(m, motor_state, motor_diag)
                continue
            a = int(motor_params[m, MP_AXIS])
            u_alpha, u_beta, motor_diag[m, MD_UD_REF], motor_diag[m, MD_UQ_REF] = control_motor(
                m, read, axis_state[a, AS_OMEGA_FILT], scratch[a, SC_ID_REF], scratch[a, SC_IQ_REF],
                complex(scratch[a, SC_COS_TURN_FILT], -scratch[a, SC_SIN_TURN_FILT]),
                complex(scratch[a, SC_COS_ADVANCE], scratch[a, SC_SIN_ADVANCE]), motor_state, motor_params,
                motor_nominal, delay_line, config)
            rot0 = complex(motor_scratch[m, MC_COS_THETA_E], motor_scratch[m, MC_SIN_THETA_E])
            turn = complex(motor_scratch[m, MC_COS_TURN], -motor_scratch[m, MC_SIN_TURN])
            omega_m = wheels[m, br.WH_OMEGA] if planar else axis_state[a, AS_OMEGA]
            scratch[a, SC_TORQUE] += advance_motor(m, u_alpha, u_beta, rot0, turn, omega_m,
                                                   motor_input[m, MI_TORQUE_SCALE], motor_state, motor_diag,
                                                   motor_params, config)
        for a in range(n_a):
            if axis_params[a, AP_BUS_COUNT] > 0.0:
                bus_duty(a, motor_diag, motor_params, axis_diag, axis_params, config[CF_DRIVE_PERIOD_S])
        if planar:
            advance_wheels(motor_diag, axis_state, axis_diag, axis_input, axis_params, wheels, sides, bridge,
                           bridge_state, config[CF_DRIVE_PERIOD_S])
        else:
            for a in range(n_a):
                advance_axis(a, scratch[a, SC_TORQUE], axis_input[a, AI_LOAD_TORQUE], axis_state, axis_diag,
                             axis_params, config)
        global_state[GS_TICK] += 1.0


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


NOISE_BLOCK_TICKS = 64  # ticks whose noise :func:`drive_chunk` draws before running them


@kernel(error_model="numpy")
def drive_chunk(motor_state, axis_state, delay_line, global_state, motor_diag, axis_diag, motor_input, axis_input,
                scratch, motor_params, axis_params, motor_nominal, axis_nominal, config, motor_scratch, wheels, sides,
                bridge, bridge_state, v_cmd_mps, rng, logs, log_every):
    """Run ``v_cmd_mps.shape[0]`` ticks; ``v_cmd_mps[k]`` feeds tick k, whose noise row is drawn from ``rng``.

    ``rng`` is a ``numpy.random.Generator`` (numba draws the same numbers as NumPy, and advances its
    state in place, so consecutive chunks continue one stream). After every ``log_every`` ticks the motor
    state, motor diagnostics, axis state and axis diagnostics are copied into row r (r = 0, 1, ...) of the
    four arrays ``logs`` (rows beyond their length are not written).
    """
    motor_state_log, motor_diag_log, axis_state_log, axis_diag_log = logs
    n = v_cmd_mps.shape[0]
    noise = np.empty((min(log_every, NOISE_BLOCK_TICKS), 4 * motor_state.shape[0] + axis_state.shape[0]))
    to_log, r, k = log_every, 0, 0
    while k < n:
        count = min(noise.shape[0], to_log, n - k)
        for i in range(count):
            for j in range(noise.shape[1]):
                noise[i, j] = rng.standard_normal()
        run_ticks(motor_state, axis_state, delay_line, global_state, motor_diag, axis_diag, motor_input, axis_input,
                  scratch, motor_params, axis_params, motor_nominal, axis_nominal, config, motor_scratch, wheels,
                  sides, bridge, bridge_state, v_cmd_mps[k:k + count], noise[:count])
        k += count
        to_log -= count
        if to_log == 0:
            to_log = log_every
            if r < motor_state_log.shape[0]:
                motor_state_log[r] = motor_state
                motor_diag_log[r] = motor_diag
                axis_state_log[r] = axis_state
                axis_diag_log[r] = axis_diag
            r += 1


_F1, _F2, _F3 = (types.Array(types.float64, n, "C") for n in (1, 2, 3))
# positions of the arrays in DriveArrays.kernel_args()
(D_MOTOR_STATE, D_AXIS_STATE, D_DELAY_LINE, D_GLOBAL_STATE, D_MOTOR_DIAG, D_AXIS_DIAG, D_MOTOR_INPUT, D_AXIS_INPUT,
 D_SCRATCH, D_MOTOR_PARAMS, D_AXIS_PARAMS, D_MOTOR_NOMINAL, D_AXIS_NOMINAL, D_CONFIG, D_MOTOR_SCRATCH, D_WHEELS,
 D_SIDES, D_BRIDGE, D_BRIDGE_STATE) = range(19)
DRIVE_ARRAYS_TYPE = types.Tuple((_F2, _F2, _F3, _F1, _F2, _F2, _F2, _F2, _F2, _F2, _F2, _F2, _F2, _F1, _F2, _F2, _F2,
                                 _F1, _F1))


@dataclass
class DriveArrays:
    """The kernel's arrays for one set of axes (layouts in the module docstring), in kernel order."""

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
        """The arrays in kernel order (positions ``D_*``), of numba type :data:`DRIVE_ARRAYS_TYPE`."""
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
        cable_kg = params.bridge.cable_force_n / params.gravity_mps2 if params.bridge.planar else 0.0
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
    bridge[br.BR_CABLE] = b.cable_force_n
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
    s, d = params.sensors, params.drive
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
    dl = np.zeros((n_m, s.drive_delay_samples + 1, DL_N))
    dl[:, :, DL_OMEGA] = axs[mp[:, MP_AXIS].astype(int), AS_OMEGA][:, None]
    return DriveArrays(np.zeros((n_m, MS_N)), axs, dl, np.zeros(GS_N), np.zeros((n_m, MD_N)), np.zeros((n_g, AD_N)),
                       mi, ai, np.zeros((n_g, SC_N)), mp, ap, mp_nom, ap_nom, cfg, np.zeros((n_m, MC_N)), wheels, sides,
                       bridge, bridge_state, axes)
