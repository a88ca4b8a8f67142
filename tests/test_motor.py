"""PMSM dq model (Table 1): the exact interval solution against an independent ODE solve of the dq equations."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lgcf.params import crane_motor, trolley_motor
from lgcf.plant.motor import current_step


def dq_rhs(t, i, u_alpha, u_beta, theta0, omega_e, r, l, psi):
    """dq equations with a stationary voltage held constant, rotor angle theta0 + omega_e t."""
    theta = theta0 + omega_e * t
    u_d = math.cos(theta) * u_alpha + math.sin(theta) * u_beta
    u_q = -math.sin(theta) * u_alpha + math.cos(theta) * u_beta
    i_d, i_q = i
    return [(u_d - r * i_d + omega_e * l * i_q) / l, (u_q - r * i_q - omega_e * l * i_d - omega_e * psi) / l]


def current_step_exact(i_d_a, i_q_a, u_alpha_v, u_beta_v, theta_e_rad, omega_e_radps, h_s, r_ohm, l_h, psi_wb):
    """:func:`current_step` from plain angles and times; returns ``(i_d, i_q)`` in A."""
    u_dq0 = complex(u_alpha_v, u_beta_v) * complex(math.cos(theta_e_rad), -math.sin(theta_e_rad))
    turn = complex(math.cos(omega_e_radps * h_s), -math.sin(omega_e_radps * h_s))
    i1 = current_step(complex(i_d_a, i_q_a), u_dq0, turn, math.exp(-r_ohm * h_s / l_h), omega_e_radps,
                      r_ohm, l_h, psi_wb)
    return i1.real, i1.imag


@pytest.mark.parametrize("motor", [crane_motor(), trolley_motor()], ids=["crane", "trolley"])
@pytest.mark.parametrize("h_s", [1e-4, 3.7e-5, 2e-3])
def test_exact_step_matches_ode_solution(motor, h_s):
    rng = np.random.default_rng(3)
    for _ in range(5):
        i0 = rng.uniform(-60, 60, 2)
        u_alpha, u_beta = rng.uniform(-200, 200, 2)
        theta0 = rng.uniform(-math.pi, math.pi)
        omega_e = rng.uniform(-260, 260)
        args = (u_alpha, u_beta, theta0, omega_e, motor.resistance_ohm, motor.inductance_h, motor.flux_wb)
        ref = solve_ivp(dq_rhs, (0, h_s), i0, args=args, rtol=1e-11, atol=1e-11, method="DOP853").y[:, -1]
        got = current_step_exact(i0[0], i0[1], u_alpha, u_beta, theta0, omega_e, h_s, *args[-3:])
        np.testing.assert_allclose(got, ref, rtol=1e-8, atol=1e-8)
