"""17-bit incremental encoder on each motor shaft (Sec. 2.1), sampled at the drive period.

The mechanical angle is quantised to 2 pi / 2^bits; the electrical angle theta_e = P_n theta_m gets
Gaussian noise (sigma 0.001 deg) and the speed omega_m Gaussian noise (sigma 0.2 rad/s), as in the paper.
Noise arrives as pre-drawn standard normals from a seeded generator (see :mod:`lgcf.sim.drive_kernel`);
the one-sample delay is applied by the kernel's delay line.
"""

from __future__ import annotations

import math

from ..jit import kernel


def count_angle_rad(bits: int) -> float:
    """Angle of one encoder count, 2 pi / 2^bits (rad)."""
    return 2.0 * math.pi / 2.0**bits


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
