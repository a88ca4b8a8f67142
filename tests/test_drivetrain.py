"""Drive train: reflected inertia, smooth rolling friction, Eq. 8-9 adhesion with stick/slip."""

import math

import numpy as np
import pytest

from lgcf.params import adhesion_coefficient, crane_axis, trolley_axis
from lgcf.plant.drivetrain import adhesion_limit_n, mechanics_step, rolling_friction_n

G = 9.81


def step_args(ax, torque, h=1e-4, adhesion_scale=1.0, load=0.0):
    k = ax.gear_ratio / ax.wheel_radius_m
    return (torque, load, ax.n_motors * ax.motor.inertia_kgm2, ax.n_motors * ax.motor.damping_nms, k,
            ax.mass_kg, ax.rolling_friction, G, 0.01, adhesion_scale, h)


@pytest.mark.parametrize("ax", [crane_axis(), trolley_axis()], ids=["crane", "trolley"])
def test_rolling_acceleration_uses_the_mass_reflected_to_the_shafts(ax):
    """While rolling: (m + J_tot k^2) a = k T - F_r, the textbook reflected-inertia result."""
    k = ax.gear_ratio / ax.wheel_radius_m
    v0 = 1.0
    torque = 0.8 * ax.n_motors * ax.motor.rated_torque_nm
    w, v, slip, f_t = mechanics_step(k * v0, v0, 0.0, *step_args(ax, torque))
    f_r = ax.rolling_friction * ax.mass_kg * G * math.tanh(v0 / 0.01)
    b_term = ax.n_motors * ax.motor.damping_nms * k * k * v0
    a_ref = (k * torque - b_term - f_r) / (ax.mass_kg + ax.n_motors * ax.motor.inertia_kgm2 * k * k)
    assert slip == 0.0 and w == pytest.approx(k * v)
    assert (v - v0) / 1e-4 == pytest.approx(a_ref, rel=1e-9)
    assert f_t == pytest.approx(ax.mass_kg * a_ref + f_r)


def test_rolling_friction_is_smooth_odd_and_saturates():
    v = np.linspace(-0.05, 0.05, 1001)
    f = np.array([rolling_friction_n(x, 0.05, 12000.0, G, 0.01) for x in v])
    assert np.allclose(f, -f[::-1])
    assert np.max(np.abs(np.diff(f))) < 0.05 * 12000 * G * 1e-4 / 0.01 * 1.01  # Lipschitz: no jump at 0
    assert rolling_friction_n(1.0, 0.05, 12000.0, G, 0.01) == pytest.approx(0.05 * 12000 * G)


def test_adhesion_limit_is_eq8_times_weight():
    for v in (0.0, 1.0, 5.0):
        assert adhesion_limit_n(v, 12000.0, G, 1.0) == pytest.approx(
            (0.24 + 12 / (100 + 8 * 3.6 * v)) * 12000 * G)
        assert adhesion_limit_n(v, 12000.0, G, 1.0) == pytest.approx(adhesion_coefficient(v) * 12000 * G)


def test_torque_beyond_adhesion_slips_and_caps_the_force_then_relocks():
    ax = trolley_axis()
    k = ax.gear_ratio / ax.wheel_radius_m
    scale = 0.1
    f_max0 = adhesion_limit_n(0.0, ax.mass_kg, G, scale)
    torque = 2.0 * f_max0 / k  # twice what the rail can pass
    w, v, slip = 0.0, 0.0, 0.0
    for _ in range(200):
        w, v, slip, f_t = mechanics_step(w, v, slip, *step_args(ax, torque, adhesion_scale=scale))
        assert abs(f_t) <= adhesion_limit_n(0.0, ax.mass_kg, G, scale) * (1 + 1e-12)
    assert slip == 1.0 and w / k > 2 * v
    for _ in range(5000):  # torque removed: the wheel slows until it rolls again, momentum kept
        w, v, slip, f_t = mechanics_step(w, v, slip, *step_args(ax, 0.0, adhesion_scale=scale))
        if slip == 0.0:
            break
    assert slip == 0.0 and w == pytest.approx(k * v)
