"""SVPWM inverter: volt-second balance, Eq. 7 limit, overmodulation, dead time, average vs switching."""

import math

import numpy as np
import pytest

from lgcf.drive.foc import limit_voltage
from lgcf.frames import inverse_clarke
from lgcf.plant.inverter import average_period, average_voltage, high_interval, svpwm_duties, switching_period

UDC = 380.0
T = 1e-4


def alphabeta(va, vb, vc):
    """Independent Clarke transform of phase-to-negative-rail voltages."""
    return (2 * va - vb - vc) / 3, (vb - vc) / math.sqrt(3)


def test_duties_reproduce_the_reference_in_the_linear_range():
    rng = np.random.default_rng(0)
    for _ in range(200):
        mag = rng.uniform(0, UDC / math.sqrt(3))
        ang = rng.uniform(-math.pi, math.pi)
        ua, ub = mag * math.cos(ang), mag * math.sin(ang)
        d = svpwm_duties(ua, ub, UDC)
        assert all(0.0 <= x <= 1.0 for x in d)
        np.testing.assert_allclose(alphabeta(*(x * UDC for x in d)), (ua, ub), atol=1e-9)


def test_linear_range_ends_at_udc_over_sqrt3():
    """Just beyond Udc/sqrt(3) at the hexagon's inscribed-circle touch points a duty leaves [0, 1]."""
    ang = math.pi / 6  # direction of an edge midpoint of the hexagon
    inside = svpwm_duties(*(UDC / math.sqrt(3) * np.array([math.cos(ang), math.sin(ang)])), UDC)
    assert max(inside) == pytest.approx(1.0) and min(inside) == pytest.approx(0.0)


def test_overmodulation_scales_onto_the_hexagon_keeping_the_angle():
    ua, ub = 300.0 * math.cos(0.4), 300.0 * math.sin(0.4)
    d = svpwm_duties(ua, ub, UDC)
    assert max(d) == pytest.approx(1.0) and min(d) == pytest.approx(0.0)
    ga, gb = alphabeta(*(x * UDC for x in d))
    assert math.atan2(gb, ga) == pytest.approx(0.4, abs=1e-12)
    assert math.hypot(ga, gb) < 300.0


def test_voltage_limit_of_eq7_with_d_priority():
    rng = np.random.default_rng(1)
    umax = UDC / math.sqrt(3)
    for ud, uq in rng.uniform(-600, 600, (500, 2)):
        ld, lq = limit_voltage(ud, uq, umax)
        assert math.hypot(ld, lq) <= umax * (1 + 1e-12)
        if abs(ud) <= umax:
            assert ld == ud
        if math.hypot(ud, uq) <= umax:
            assert (ld, lq) == (ud, uq)


@pytest.mark.parametrize("current", [12.0, -12.0])
def test_dead_time_error_is_sign_of_current_times_td_over_t(current):
    """Average model: each phase loses (i > 0) or gains (i < 0) t_d / T of U_dc."""
    td = 2e-6
    for duty in (0.2, 0.5, 0.9):
        on, off = high_interval(duty, current, td, T)
        assert (off - on) / T == pytest.approx(duty - math.copysign(td / T, current))


@pytest.mark.slow
def test_switching_and_average_period_agree_on_one_period():
    """Both integrate the same motor over one period from the same state; the volt-seconds agree exactly
    and the end currents to within the ripple of one period."""
    r, l, psi = 0.376, 0.0083, 0.972
    rng = np.random.default_rng(2)
    for _ in range(20):
        mag, ang, theta, omega = rng.uniform(0, 200), rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-250, 250)
        i_dq = complex(*rng.uniform(-40, 40, 2))
        d = svpwm_duties(mag * math.cos(ang), mag * math.sin(ang), UDC)
        rot0 = complex(math.cos(theta), math.sin(theta))
        i_s = i_dq * rot0
        iabc = inverse_clarke(i_s.real, i_s.imag)
        turn = complex(math.cos(omega * T), -math.sin(omega * T))
        u_mean = average_voltage(*d, *iabc, 1e-6, T, UDC)
        avg = average_period(i_dq, u_mean, rot0, turn, math.exp(-r * T / l), omega, r, l, psi)
        sw = switching_period(i_dq, rot0, omega, *d, *iabc, 1e-6, T, UDC, r, l, psi)
        assert sw[1] == pytest.approx(u_mean, abs=1e-9)
        assert abs(sw[0] - avg[0]) < 0.02 * 200 * T / l  # a fraction of the volt-seconds / L of one period


def test_sorted6_orders_like_sorted_with_ties():
    """The switching period's edges are ordered without allocating: the sorting network against sorted()."""
    from lgcf.plant.inverter import sorted6

    rng = np.random.default_rng(3)
    for _ in range(2000):
        v = rng.choice([0.0, 0.25, 0.5, 1.0, *rng.random(3)], size=6)  # ties among them often
        assert sorted6(*v) == tuple(sorted(v))
