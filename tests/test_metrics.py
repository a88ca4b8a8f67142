"""Error measures against Eq. 35-40 by hand, and the constraint counter on constructed signals."""

import math

import numpy as np
import pytest

from lgcf.analysis.metrics import constraint_violations, eps_h, eps_v, error_stats
from lgcf.params import FacilityParams, RoverParams


def test_eps_h_eq39_at_paper_point():
    # Eq. 35-39 by hand: dF_h = (5/6 G) dP / 10, F_DP = 0.8 * G / 6
    r = RoverParams()
    G = 1.0
    expected = (5 / 6 * G * 0.2 / 10) / (0.8 * G / 6)
    assert eps_h(0.2, r) == pytest.approx(expected)
    assert eps_h(0.2, r) == pytest.approx(0.125)
    assert eps_h(-0.2, r) == pytest.approx(0.125)


def test_eps_v_eq40_and_paper_inconsistency():
    r = RoverParams()
    assert eps_v(0.2, r) == pytest.approx(1 - 1 / math.sqrt(1 + 0.02**2))
    assert eps_v(0.2, r) < 0.00045 / 2  # the paper's Eq. 42 bound is loose by about 2.2x
    assert eps_v(0.0, r) == 0.0


def test_cable_height_is_a_parameter():
    r = RoverParams(cable_height_m=5.0)
    assert eps_h(0.2, r) == pytest.approx(0.25)


def test_error_stats():
    s = error_stats(np.array([3.0, -4.0, 0.0, 0.0]))
    assert s["max_m"] == 4.0 and s["rms_m"] == pytest.approx(2.5)


def test_constraint_violations_counts_each_kind():
    axis = FacilityParams().trolley  # travel 10 m, 3.5 m/s, 2.608 m/s^2
    Ts = 0.005
    x = np.array([0.0, 9.0, 10.0, 10.5, -11.0])
    v = np.array([0.0, 0.01, 3.6, 3.6, -3.7])
    cmd = np.array([0.01, 0.02, 0.02, 0.05, 0.0])  # steps of 2, 2, 0, 6, 10 m/s^2 from rest
    c = constraint_violations(x, v, cmd, Ts, axis)
    assert c == {"position": 2, "speed": 3, "accel": 2}
    z = np.zeros(3)
    assert constraint_violations(z, z, z, Ts, axis) == {"position": 0, "speed": 0, "accel": 0}


def test_eq7_limits_counted_per_motor():
    from lgcf.analysis.metrics import drive_limits_summary

    p = FacilityParams()
    limit_i, limit_u = p.crane.motor.current_limit_a, p.crane.motor.voltage_limit_v
    s = drive_limits_summary([limit_i, limit_i * 1.01, 10.0], [limit_u, 100.0, limit_u * 1.1], ["crane"] * 3, p)
    assert s["eq7_violations"] == 2 and s["peak_motor_current_a"] == limit_i * 1.01
