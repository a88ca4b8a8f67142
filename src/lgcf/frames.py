"""Coordinate transforms between phase quantities and the stationary (alpha, beta) frame.

Amplitude-invariant: a phase amplitude I gives |x_alpha + j x_beta| = I, and the power is
1.5 (u_d i_d + u_q i_q). The Park transform and its inverse are the complex rotations
x_dq = x_alphabeta e^{-j theta_e} and x_alphabeta = x_dq e^{j theta_e} (:func:`lgcf.drive.tick.control_motor`).
Used by the plant (inverter, SVPWM) and the controller (vector control) alike.
"""

from __future__ import annotations

import math

from .jit import kernel

SQRT3 = math.sqrt(3.0)


@kernel(error_model="numpy", inline="always")
def clarke(a, b, c):
    """Amplitude-invariant Clarke transform of phase quantities: (alpha, beta)."""
    return (2.0 * a - b - c) / 3.0, (b - c) / SQRT3


@kernel(error_model="numpy", inline="always")
def inverse_clarke(alpha, beta):
    """Phase quantities (a, b, c) from (alpha, beta), zero-sequence free."""
    return alpha, -0.5 * alpha + 0.5 * SQRT3 * beta, -0.5 * alpha - 0.5 * SQRT3 * beta
