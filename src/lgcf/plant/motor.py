"""Surface-mounted PMSM (L_d = L_q = L) in rotor coordinates, Table 1 parameters per motor.

Electrical equations (rotor frame, electrical speed omega_e = P_n omega_m, all SI):

    L di_d/dt = u_d - R i_d + omega_e L i_q
    L di_q/dt = u_q - R i_q - omega_e L i_d - omega_e psi_f
    T_e = 1.5 P_n psi_f i_q                                  (torque of a surface PMSM, amplitude-invariant dq)

In complex form i = i_d + j i_q: L di/dt = u - R i - j omega_e (L i + psi_f). The inverter holds the
*stationary-frame* voltage u_s constant between switching instants, so in rotor coordinates it turns as
u(t) = u_s e^{-j(theta_0 + omega_e t)}. With omega_e constant over the interval the solution is exact:

    i(h) = e^{a h} i_0 + (U_0 / R)(e^{-j omega_e h} - e^{a h}) - j omega_e psi_f (e^{a h} - 1) / (a L),
    a = -R/L - j omega_e,  U_0 = u_s e^{-j theta_0}.

The mechanical side (rotor inertia J, viscous damping B_u) is integrated with the drive train
(:mod:`lgcf.plant.drivetrain`) because the shafts of one axis are rigidly coupled.
"""

from __future__ import annotations

from ..jit import kernel


@kernel(error_model="numpy", inline="always")
def current_step(i_dq, u_dq0, turn, decay, omega_e_radps, r_ohm, l_h, psi_wb):
    """Exact complex dq current (A) after an interval h with a constant stationary voltage (see module).

    ``i_dq`` = i_d + j i_q at the start, ``u_dq0`` the stationary voltage seen in rotor coordinates at the
    start (V), ``turn`` = e^{-j omega_e h}, ``decay`` = e^{-R h / L}; omega_e is constant over h.
    """
    eah = decay * turn
    a_l = complex(-r_ohm, -omega_e_radps * l_h)
    inv_a_l = a_l.conjugate() * (1.0 / (r_ohm * r_ohm + (omega_e_radps * l_h) ** 2))
    back_emf = complex(0.0, omega_e_radps * psi_wb)
    return eah * i_dq + u_dq0 * (turn - eah) * (1.0 / r_ohm) - back_emf * (eah - 1.0) * inv_a_l
