"""Error measures against Eq. 35-40 by hand, and the constraint counter on constructed signals."""

import math

import numpy as np
import pytest

from lgcf.analysis.metrics import axis_violations, command_violations, eps_h, eps_v, error_stats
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


def test_command_violations_count_each_limit_on_the_command():
    axis = FacilityParams().trolley  # travel 10 m, 3.5 m/s, 2.608 m/s^2
    Ts = 0.005
    x = np.array([0.0, 9.0, 10.0, 9.99, -11.0])
    cmd = np.array([0.01, 0.02, 0.02, 3.6, -3.6])  # steps of 2, 2, 0, 716, 1440 m/s^2 from rest
    # planned positions 0.00005, 9.0001, 10.0001, 10.008, -11.018: three past the 10 m travel
    assert command_violations(x, cmd, Ts, axis) == {"position": 3, "speed": 2, "accel": 2}
    z = np.zeros(3)
    assert command_violations(z, z, Ts, axis) == {"position": 0, "speed": 0, "accel": 0}
    at_limit = np.full(3, axis.speed_limit_mps * (1 + 1e-12))  # a command held at its limit, up to rounding
    assert command_violations(z, at_limit, Ts, axis)["speed"] == 0


def test_axis_violations_count_past_the_documented_tolerances():
    axis = FacilityParams().trolley  # travel 10 m, 3.5 m/s, 2.608 m/s^2
    Ts = 0.005
    # 1.6 mm/s past the speed limit is inside a 2 % rated overshoot (70 mm/s); 0.1 m/s is not
    v = np.array([0.0, 3.5016, 3.5016, 3.6, 3.6, 3.6])
    x = np.array([0.0, 10.0 + 5e-6, 10.0 + 2e-5, -10.5, 0.0, 0.0])
    c = axis_violations(x, v, Ts, axis, position_tol_m=1e-5, overshoot=0.02)
    # accelerations 700, 0, 19.7, 0, 0 m/s^2: two past 2.608 x 1.02
    assert c == {"position": 2, "speed": 3, "accel": 2}
    assert axis_violations(x, v, Ts, axis, position_tol_m=1.0, overshoot=0.5)["speed"] == 0
    assert axis_violations(x, v, Ts, axis, position_tol_m=0.0, overshoot=0.0)["speed"] == 5


def test_eq7_limits_counted_per_motor():
    from lgcf.analysis.metrics import drive_limits_summary

    p = FacilityParams()
    limit_i, limit_u = p.crane.motor.current_limit_a, p.crane.motor.voltage_limit_v
    s = drive_limits_summary([limit_i, limit_i * 1.01, 10.0], [limit_u, 100.0, limit_u * 1.1], ["crane"] * 3, p)
    assert s["eq7_violations"] == 2 and s["peak_motor_current_a"] == limit_i * 1.01


def test_eq42s_printed_bound_is_eq40_at_0_30_m_and_the_consistent_one_at_0_2_m():
    """Eq. 42 prints eps_v < 0.00045; Eq. 36-40 give that at dP = 0.30 m, and 0.0002 at Eq. 41's 0.2 m, the
    bound the reproduction checks beside the printed one."""
    from lgcf.studies.report import PAPER_EPS_V, PAPER_EPS_V_CONSISTENT, PAPER_MAX_ERROR_M

    r = RoverParams()
    assert float(f"{float(eps_v(0.30, r)):.2g}") == PAPER_EPS_V
    assert float(f"{float(eps_v(PAPER_MAX_ERROR_M, r)):.2g}") == PAPER_EPS_V_CONSISTENT
    assert float(f"{float(eps_v(PAPER_MAX_ERROR_M, r)):.2g}") != PAPER_EPS_V
