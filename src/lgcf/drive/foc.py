"""Field-oriented (vector) control at the drive period (Fig. 3): current and speed PI, limits.

* Clarke/Park transforms: :mod:`lgcf.frames` (amplitude-invariant), shared with the plant.
* Current PI per axis (d, q) with decoupling feed-forward u_d,ff = -omega_e L i_q,
  u_q,ff = omega_e (L i_d + psi_f), then the voltage limit of Eq. 7, |u| <= U_dc/sqrt(3), with d-axis
  priority (the d-axis keeps the voltage it asks for, the q-axis gets the rest). Anti-windup by
  conditional integration: an integrator holds while its output is limited and its error pushes further.
* Speed PI on omega_m with the current limit of Eq. 7 (|i| <= sqrt(2) I_N, times a margin so that the small
  transient overshoot of the actual current stays inside it) applied to i_q* = sqrt(I_max^2 - i_d*^2);
  anti-windup by conditional integration, the integrator also clamped to the current limit.
* Field weakening: i_d* = 0 below base speed; above it, i_d* < 0 from the steady-state voltage equations
  solved for the available voltage (see :func:`field_weakening_id`).
"""

from __future__ import annotations

import math

from ..jit import kernel


@kernel(error_model="numpy", inline="always")
def limit_voltage(u_d_v, u_q_v, u_max_v):
    """Eq. 7 voltage limit |u| <= u_max with d-axis priority; returns the limited (u_d, u_q) in V."""
    u_d = min(max(u_d_v, -u_max_v), u_max_v)
    u_q_max = math.sqrt(max(u_max_v * u_max_v - u_d * u_d, 0.0))
    return u_d, min(max(u_q_v, -u_q_max), u_q_max)


@kernel(error_model="numpy", inline="always")
def integrate_unless_winding(int_old, gain_ts, error, free, limited):
    """Conditional integration: hold the integrator while the output is limited and the error pushes further."""
    if free != limited and error * (free - limited) > 0.0:
        return int_old
    return int_old + gain_ts * error


@kernel(error_model="numpy", inline="always")
def current_pi(i_d_ref_a, i_q_ref_a, i_d_a, i_q_a, omega_e_radps, int_d_v, int_q_v,
               kp_v_per_a, ki_v_per_as, l_h, psi_wb, u_max_v, ts_s):
    """One step of the dq current PI with decoupling and conditional-integration anti-windup.

    Returns ``(u_d, u_q, int_d, int_q)`` (V): the limited voltage reference and the updated integrators.
    """
    e_d = i_d_ref_a - i_d_a
    e_q = i_q_ref_a - i_q_a
    u_d_free = kp_v_per_a * e_d + int_d_v - omega_e_radps * l_h * i_q_a
    u_q_free = kp_v_per_a * e_q + int_q_v + omega_e_radps * (l_h * i_d_a + psi_wb)
    u_d, u_q = limit_voltage(u_d_free, u_q_free, u_max_v)
    int_d = integrate_unless_winding(int_d_v, ki_v_per_as * ts_s, e_d, u_d_free, u_d)
    int_q = integrate_unless_winding(int_q_v, ki_v_per_as * ts_s, e_q, u_q_free, u_q)
    return u_d, u_q, int_d, int_q


@kernel(error_model="numpy", inline="always")
def speed_pi(omega_ref_radps, omega_radps, int_a, kp_a_per_radps, ki_a_per_rad, i_q_max_a, ts_s, i_ff_a=0.0):
    """One step of the speed PI plus the feed-forward current ``i_ff_a``; returns ``(i_q_ref, integrator)``
    in A, |i_q_ref| <= i_q_max."""
    e = omega_ref_radps - omega_radps
    free = kp_a_per_radps * e + int_a + i_ff_a
    i_q = min(max(free, -i_q_max_a), i_q_max_a)
    integ = integrate_unless_winding(int_a, ki_a_per_rad * ts_s, e, free, i_q)
    return i_q, min(max(integ, -i_q_max_a), i_q_max_a)


@kernel(error_model="numpy", inline="always")
def q_current_limit(i_d_ref_a, i_max_a):
    """Largest |i_q*| with sqrt(i_d*^2 + i_q*^2) <= i_max (Eq. 7), A."""
    return math.sqrt(max(i_max_a * i_max_a - i_d_ref_a * i_d_ref_a, 0.0))


@kernel(error_model="numpy", inline="always")
def field_weakening_id(omega_e_radps, i_q_a, r_ohm, l_h, psi_wb, u_avail_v, i_max_a):
    """Field-weakening d current (A, <= 0) that puts the steady-state voltage on the circle u_avail.

    Steady state of the dq equations: u_d = R i_d - omega_e L i_q, u_q = R i_q + omega_e (L i_d + psi_f).
    |u|^2 = u_avail^2 is a quadratic in i_d (the R omega_e L i_q cross terms cancel):
    (R^2 + w^2 L^2) i_d^2 + 2 w^2 L psi_f i_d + (w L i_q)^2 + (R i_q + w psi_f)^2 - u_avail^2 = 0.
    Returns 0 where i_d = 0 already fits (below base speed), the larger root where one exists, and the
    voltage-minimising i_d = -w^2 L psi_f / (R^2 + w^2 L^2) where none does; clamped to [-i_max, 0].
    """
    w = omega_e_radps
    a = r_ohm * r_ohm + w * w * l_h * l_h
    b = w * w * l_h * psi_wb
    c = (w * l_h * i_q_a) ** 2 + (r_ohm * i_q_a + w * psi_wb) ** 2 - u_avail_v * u_avail_v
    if c <= 0.0:
        return 0.0
    disc = b * b - a * c
    i_d = (-b + math.sqrt(disc)) / a if disc >= 0.0 else -b / a
    return max(min(i_d, 0.0), -i_max_a)
