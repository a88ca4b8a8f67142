"""Two-level voltage-source inverter with SVPWM, at two fidelity levels (Sec. 2, Fig. 3).

* Modulation: min-max zero-sequence injection (equivalent to symmetric SVPWM). Its linear range is the
  circle |u| <= U_dc/sqrt(3) of Eq. 7. **Overmodulation** is handled explicitly: a reference outside the
  hexagon (phase spread max - min > U_dc) is scaled back onto the hexagon keeping its angle; the controller
  never asks for it because it limits |u| to U_dc/sqrt(3) first (Eq. 7), so this is a guard for direct use.
* Carrier: symmetric triangle with the period of the drive loop (10 kHz), peak at the period start and end,
  so phase x is high for t in [(1 - d_x) T/2, (1 + d_x) T/2]; currents are sampled at the period start,
  where the ripple crosses its mean.
* Dead time t_d: the upper switch turns on t_d late; during the gap the phase follows the current's
  diode: i_x > 0 -> low (the high interval starts t_d late), i_x < 0 -> high (it ends t_d late). The
  current sign is taken at the period start.
* Average model (default): the period-mean voltage (including the dead-time error) held over the period.
* Switching model: the exact switching states; the currents are integrated exactly between switching
  instants (:func:`lgcf.plant.motor.current_step`), up to 7 segments per period.
"""

from __future__ import annotations

import math

from ..frames import clarke, inverse_clarke
from ..jit import kernel
from .motor import current_step


@kernel(error_model="numpy", inline="always")
def svpwm_duties(u_alpha_v, u_beta_v, u_dc_v):
    """Duty cycles (d_a, d_b, d_c) in [0, 1] of min-max SVPWM; beyond the hexagon scaled back onto it."""
    va, vb, vc = inverse_clarke(u_alpha_v, u_beta_v)
    hi = max(va, max(vb, vc))
    lo = min(va, min(vb, vc))
    spread = hi - lo
    if spread > u_dc_v:
        k = u_dc_v / spread
        va, vb, vc, hi, lo = k * va, k * vb, k * vc, k * hi, k * lo
    offset = -0.5 * (hi + lo)
    return (0.5 + (va + offset) / u_dc_v, 0.5 + (vb + offset) / u_dc_v, 0.5 + (vc + offset) / u_dc_v)


@kernel(error_model="numpy", inline="always")
def high_interval(duty, current_a, dead_time_s, period_s):
    """Interval [on, off] (s, within the period) in which the phase output is at +U_dc."""
    if duty <= 0.0:
        return period_s, period_s
    if duty >= 1.0:
        return 0.0, period_s
    on = 0.5 * (1.0 - duty) * period_s
    off = 0.5 * (1.0 + duty) * period_s
    if current_a >= 0.0:
        on = min(on + dead_time_s, off)
    else:
        off = min(off + dead_time_s, period_s)
    return on, off


@kernel(error_model="numpy", inline="always")
def high_fraction(duty, current_a, dead_time_s, period_s):
    """Fraction of the period at +U_dc (the period-mean duty after dead time)."""
    on, off = high_interval(duty, current_a, dead_time_s, period_s)
    return (off - on) / period_s


@kernel(error_model="numpy", inline="always")
def average_voltage(d_a, d_b, d_c, i_a, i_b, i_c, dead_time_s, period_s, u_dc_v):
    """Period-mean stationary voltage u_alpha + j u_beta (V) of the duties, dead-time error included."""
    u_alpha, u_beta = clarke(high_fraction(d_a, i_a, dead_time_s, period_s) * u_dc_v,
                             high_fraction(d_b, i_b, dead_time_s, period_s) * u_dc_v,
                             high_fraction(d_c, i_c, dead_time_s, period_s) * u_dc_v)
    return complex(u_alpha, u_beta)


@kernel(error_model="numpy", inline="always")
def average_period(i_dq, u_s, rot0, turn, decay, omega_e_radps, r_ohm, l_h, psi_wb):
    """Integrate one period with the period-mean stationary voltage ``u_s`` held.

    ``rot0`` = e^{j theta_e} at the start, ``turn`` = e^{-j omega_e T}, ``decay`` = e^{-R T / L}. Returns
    ``(i_dq, i_q_mean, p_elec_mean)`` as :func:`switching_period` (trapezoidal mean q current and power).
    """
    u_dq0 = u_s * rot0.conjugate()
    i1 = current_step(i_dq, u_dq0, turn, decay, omega_e_radps, r_ohm, l_h, psi_wb)
    p_mean = 0.75 * ((u_dq0 * i_dq.conjugate()).real + (u_dq0 * turn * i1.conjugate()).real)
    return i1, 0.5 * (i_dq.imag + i1.imag), p_mean


@kernel(error_model="numpy", inline="always")
def sorted6(v0, v1, v2, v3, v4, v5):
    """The six values in ascending order, by a 12-comparator sorting network (no allocation: the drive kernel
    runs without numba's reference-counted memory)."""
    v0, v5 = min(v0, v5), max(v0, v5)
    v1, v3 = min(v1, v3), max(v1, v3)
    v2, v4 = min(v2, v4), max(v2, v4)
    v1, v2 = min(v1, v2), max(v1, v2)
    v3, v4 = min(v3, v4), max(v3, v4)
    v0, v3 = min(v0, v3), max(v0, v3)
    v2, v5 = min(v2, v5), max(v2, v5)
    v0, v1 = min(v0, v1), max(v0, v1)
    v2, v3 = min(v2, v3), max(v2, v3)
    v4, v5 = min(v4, v5), max(v4, v5)
    v1, v2 = min(v1, v2), max(v1, v2)
    v3, v4 = min(v3, v4), max(v3, v4)
    return v0, v1, v2, v3, v4, v5


@kernel(error_model="numpy", inline="always")
def switching_period(i_dq, rot0, omega_e_radps, d_a, d_b, d_c, i_a, i_b, i_c,
                     dead_time_s, period_s, u_dc_v, r_ohm, l_h, psi_wb):
    """Integrate one carrier period through the exact switching states.

    ``i_dq`` = i_d + j i_q at the period start (A), ``rot0`` = e^{j theta_e} at the start, duties d_x and
    phase currents i_x (for the dead-time sign). Returns ``(i_dq, u_s, i_q_mean, p_elec_mean)``: end
    currents, the period-mean stationary voltage u_alpha + j u_beta (V), the period-mean q current (A,
    trapezoidal per segment) and the period-mean input power 1.5 Re(u conj(i)) (W, trapezoidal per segment).
    """
    a_on, a_off = high_interval(d_a, i_a, dead_time_s, period_s)
    b_on, b_off = high_interval(d_b, i_b, dead_time_s, period_s)
    c_on, c_off = high_interval(d_c, i_c, dead_time_s, period_s)
    edges = (*sorted6(a_on, a_off, b_on, b_off, c_on, c_off), period_s)
    t0 = 0.0
    frame = rot0.conjugate()
    u_sum = complex(0.0, 0.0)
    iq_sum = p_sum = 0.0
    for t1 in edges:
        h = t1 - t0
        if h <= 0.0:
            continue
        tm = 0.5 * (t0 + t1)
        sa = u_dc_v if tm >= a_on and tm < a_off else 0.0
        sb = u_dc_v if tm >= b_on and tm < b_off else 0.0
        sc = u_dc_v if tm >= c_on and tm < c_off else 0.0
        u_alpha, u_beta = clarke(sa, sb, sc)
        u_s = complex(u_alpha, u_beta)
        turn = complex(math.cos(omega_e_radps * h), -math.sin(omega_e_radps * h))
        u_dq0 = u_s * frame
        i1 = current_step(i_dq, u_dq0, turn, math.exp(-r_ohm * h / l_h), omega_e_radps, r_ohm, l_h, psi_wb)
        p_sum += h * 0.75 * ((u_dq0 * i_dq.conjugate()).real + (u_dq0 * turn * i1.conjugate()).real)
        iq_sum += h * 0.5 * (i_dq.imag + i1.imag)
        u_sum += h * u_s
        i_dq = i1
        frame = frame * turn
        t0 = t1
    return i_dq, u_sum / period_s, iq_sum / period_s, p_sum / period_s
