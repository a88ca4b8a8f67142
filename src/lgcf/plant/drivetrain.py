"""Drive train of one axis: q motors -> gearbox r_g -> wheels r_w -> axis mass m (Sec. 2, Eq. 5-6, 8-9).

Shafts are rigidly coupled (one motor-shaft speed omega_m per axis). With k = r_g / r_w (rad/m) the motor
side carries J_tot = sum J_i and B_tot = sum B_u,i; the axis mass sees the wheel/rail traction force F_t
and rolling friction F_r = mu m g tanh(v / v_s), smooth through zero speed (v_s = friction_smoothing_mps).

    J_tot d omega_m/dt = T_m - T_load - B_tot omega_m - F_t / k
    m dv/dt            = F_t - F_r(v)

Adhesion (Eq. 8-9): |F_t| <= F_adh = s_adh mu_j(v) m g, mu_j from :func:`lgcf.params.adhesion_coefficient`
(v in km/h). Stick/slip in the Karnopp manner: while rolling (omega_m = k v) the traction force needed to
keep rolling is

    a = (k (T_m - T_load - B_tot k v) - F_r) / (m + J_tot k^2),  F_t = m a + F_r;

if it exceeds F_adh the wheels slip, F_t = F_adh sign(slip) and the two speeds separate; they lock again
(momentum conserved) when the slip speed omega_m / k - v changes sign. Explicit Euler at the drive period
(the fastest mechanical time constant, friction smoothing, is about 20 ms).
"""

from __future__ import annotations

import math

from ..jit import kernel
from ..params.derived import adhesion_coefficient

adhesion_coefficient_jit = kernel(adhesion_coefficient)


@kernel(error_model="numpy", inline="always")
def rolling_friction_n(speed_mps, mu, mass_kg, gravity_mps2, smoothing_mps):
    """Smooth rolling resistance mu m g tanh(v / v_s) (N), opposing v."""
    return mu * mass_kg * gravity_mps2 * math.tanh(speed_mps / smoothing_mps)


@kernel(error_model="numpy", inline="always")
def adhesion_limit_n(speed_mps, mass_kg, gravity_mps2, scale):
    """Largest wheel/rail traction force s mu_j(v) m g (N), Eq. 8-9 summed over the driven wheels."""
    return scale * adhesion_coefficient_jit(speed_mps) * mass_kg * gravity_mps2


@kernel(error_model="numpy", inline="always")
def mechanics_step(omega_m, speed_mps, slipping, torque_nm, load_torque_nm, j_tot, b_tot, k_rad_per_m,
                   mass_kg, mu, gravity_mps2, smoothing_mps, adhesion_scale, h_s):
    """Advance the axis by ``h_s``; returns ``(omega_m, speed, slipping, traction_force_n)``.

    ``torque_nm`` is the summed motor torque, ``load_torque_nm`` the summed external load torque at the
    motor shafts; ``slipping`` is 1.0 while the wheels slip, else 0.0.
    """
    k = k_rad_per_m
    f_r = rolling_friction_n(speed_mps, mu, mass_kg, gravity_mps2, smoothing_mps)
    f_max = adhesion_limit_n(speed_mps, mass_kg, gravity_mps2, adhesion_scale)
    t_net = torque_nm - load_torque_nm
    if slipping == 0.0:
        a = (k * (t_net - b_tot * k * speed_mps) - f_r) / (mass_kg + j_tot * k * k)
        f_t = mass_kg * a + f_r
        if abs(f_t) <= f_max:
            v = speed_mps + h_s * a
            return k * v, v, 0.0, f_t
        direction = 1.0 if f_t > 0.0 else -1.0
    else:
        direction = 1.0 if omega_m / k - speed_mps > 0.0 else -1.0
    f_t = direction * f_max
    w = omega_m + h_s * (t_net - b_tot * omega_m - f_t / k) / j_tot
    v = speed_mps + h_s * (f_t - f_r) / mass_kg
    if (w / k - v) * direction <= 0.0:
        v = (mass_kg * v + j_tot * k * w) / (mass_kg + j_tot * k * k)
        return k * v, v, 0.0, f_t
    return w, v, 1.0, f_t
