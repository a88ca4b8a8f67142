"""Sensors of the axes and their drives (Sec. 2.1, 4.1), sampled by the drive kernel every tick.

* 17-bit incremental encoder on each motor shaft, at the drive period: the mechanical angle is quantised to
  2 pi / 2^bits; the electrical angle theta_e = P_n theta_m gets Gaussian noise (sigma 0.001 deg) and the
  speed omega_m Gaussian noise (sigma 0.2 rad/s), as in the paper.
* Phase-current sensors, at the drive period, Gaussian noise of sigma 0.2 A. The paper adds the noise to i_d
  and i_q; here it is added to (i_alpha, i_beta), isotropic and therefore the same 0.2 A on i_d and i_q at
  every rotor angle, while the controller still runs its own Park transform with the measured encoder angle.
* Magnetic scale on the axis position, every ``scale_period_s`` (1 ms), Gaussian noise sigma 10 um.

Noise arrives as pre-drawn standard normals (:func:`noise_width` per tick); the one-sample delay of the
encoder and current samples is the kernel's delay line (layouts in :mod:`lgcf.layout`).
"""

from __future__ import annotations

import math

from ..jit import kernel
from ..layout import (
    AI_SCALE_VALID,
    AS_POS,
    AS_POS_MEAS,
    CF_ENC_COUNT,
    CF_SCALE_EVERY,
    CF_SIG_I,
    CF_SIG_OMEGA,
    CF_SIG_THETA,
    CF_SIG_X,
    DL_I_ALPHA,
    DL_I_BETA,
    DL_OMEGA,
    DL_THETA_E,
    GS_HEAD,
    GS_TICK,
    MC_COS_THETA_E,
    MC_OMEGA,
    MC_SIN_THETA_E,
    MC_THETA,
    MI_ENABLE,
    MI_ENCODER_VALID,
    MP_AXIS,
    MP_PN,
    MS_ID,
    MS_IQ,
)


def count_angle_rad(bits: int) -> float:
    """Angle of one encoder count, 2 pi / 2^bits (rad)."""
    return 2.0 * math.pi / 2.0**bits


def noise_width(n_motors: int, n_axes: int) -> int:
    """Standard normals needed per tick: motor m uses columns 4m .. 4m + 3 (theta_e, omega_m, i_alpha,
    i_beta), kernel axis a column 4 n_motors + a (scale); ``n_axes`` counts the kernel's axes (with the planar
    bridge the crane's two end trucks are two)."""
    return 4 * n_motors + n_axes


@kernel(error_model="numpy", inline="always")
def quantise_angle(theta_m_rad, count_rad):
    """Mechanical angle truncated to whole encoder counts of ``count_rad`` (rad)."""
    return math.floor(theta_m_rad / count_rad) * count_rad


@kernel(error_model="numpy", inline="always")
def encoder_sample(theta_m_rad, omega_m_radps, pole_pairs, count_rad, sigma_theta_rad, sigma_omega_radps,
                   z_theta, z_omega):
    """Measured (theta_e, omega_m) from the true shaft angle and speed; z_* are standard normals."""
    theta_e = pole_pairs * quantise_angle(theta_m_rad, count_rad) + sigma_theta_rad * z_theta
    return theta_e, omega_m_radps + sigma_omega_radps * z_omega


@kernel(error_model="numpy", inline="always")
def current_sample(i_alpha_a, i_beta_a, sigma_a, z_alpha, z_beta):
    """Measured (i_alpha, i_beta) in A; z_* are standard normals."""
    return i_alpha_a + sigma_a * z_alpha, i_beta_a + sigma_a * z_beta


@kernel(error_model="numpy", inline="always")
def scale_sample(position_m, sigma_m, z):
    """Measured axis position (m); z is a standard normal."""
    return position_m + sigma_m * z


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
def sample_sensors(global_state, motor_state, motor_input, motor_params, axis_state, axis_input, motor_scratch,
                   delay_line, config, noise, k):
    """This tick's samples from the true state (standard normals ``noise[k]``); returns ``(head, read)``.

    Encoders and current sensors write slot ``head`` of the delay line, which then moves on: the controller
    reads slot ``read``, the sample taken CF_DELAY ticks ago. An encoder reads its motor's shaft
    (``motor_scratch``); a lost one (MI_ENCODER_VALID = 0) the first working encoder of its axis, and with
    none left the axis's drives trip (MI_ENABLE = 0). Every CF_SCALE_EVERY ticks each working scale is read.
    """
    head = int(global_state[GS_HEAD])
    n_m = motor_state.shape[0]
    for m in range(n_m):
        src = m
        if motor_input[m, MI_ENCODER_VALID] == 0.0:
            src = working_encoder(int(motor_params[m, MP_AXIS]), motor_input, motor_params)
            if src < 0:  # every encoder of the axis lost: its drives trip
                motor_input[m, MI_ENABLE] = 0.0
                src = m
        theta_e, omega = encoder_sample(motor_scratch[src, MC_THETA], motor_scratch[src, MC_OMEGA],
                                        motor_params[m, MP_PN], config[CF_ENC_COUNT], config[CF_SIG_THETA],
                                        config[CF_SIG_OMEGA], noise[k, 4 * src], noise[k, 4 * src + 1])
        i_s = stator_current(m, motor_state, motor_scratch)
        i_alpha, i_beta = current_sample(i_s.real, i_s.imag, config[CF_SIG_I], noise[k, 4 * m + 2],
                                         noise[k, 4 * m + 3])
        delay_line[m, head, DL_THETA_E] = theta_e
        delay_line[m, head, DL_OMEGA] = omega
        delay_line[m, head, DL_I_ALPHA] = i_alpha
        delay_line[m, head, DL_I_BETA] = i_beta
    read = (head + 1) % delay_line.shape[1]
    global_state[GS_HEAD] = read
    if int(global_state[GS_TICK]) % int(config[CF_SCALE_EVERY]) == 0:
        for a in range(axis_state.shape[0]):
            if axis_input[a, AI_SCALE_VALID] != 0.0:
                axis_state[a, AS_POS_MEAS] = scale_sample(axis_state[a, AS_POS], config[CF_SIG_X],
                                                          noise[k, 4 * n_m + a])
    return head, read
