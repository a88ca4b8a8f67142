"""Built-in desired paths 1-4 (Sec. 4.1, Fig. 4-7): checked from the arrays, not from the generator."""

import math
import warnings

import numpy as np
import pytest

from lgcf.errors import LgcfError
from lgcf.params import FacilityParams, with_values
from lgcf.paths import DesiredPath, PathWarning, builtin_path

P = FacilityParams()
CLEAN = with_values(P, {"rover.accel_snr_db": 300.0})  # noise power 1e-30 of the signal: the clean profile
STARTS = {1: (-40.0, 0.0), 2: (-40.0, 0.0), 3: (0.0, -9.0), 4: (-40.0, 0.0)}
SEEDS = (0, 1, 2, 3, 4)


def second_difference(p, dt):
    return np.diff(p, 2) / dt**2


@pytest.mark.parametrize("number", STARTS)
def test_starts_at_rest_at_the_papers_initial_position(number):
    path = builtin_path(number, seed=3)
    assert (path.x_m[0], path.y_m[0]) == STARTS[number]
    assert path.vx_mps[0] == 0.0 and path.vy_mps[0] == 0.0
    assert path.t_s[0] == 0.0 and path.dt_s == pytest.approx(1e-3)
    assert 15.0 <= path.duration_s <= 60.0


@pytest.mark.parametrize("number", STARTS)
@pytest.mark.parametrize("seed", SEEDS)
def test_speed_and_acceleration_bounds_with_noise(number, seed):
    path = builtin_path(number, seed=seed)
    assert np.max(np.hypot(path.vx_mps, path.vy_mps)) <= P.rover.max_speed_mps
    assert np.max(np.abs(path.vx_mps)) <= P.crane.speed_limit_mps
    assert np.max(np.abs(path.vy_mps)) <= P.trolley.speed_limit_mps
    ax = second_difference(path.x_m, path.dt_s)
    ay = second_difference(path.y_m, path.dt_s)
    assert np.max(np.abs(ax)) <= P.crane.accel_limit_mps2
    assert np.max(np.abs(ay)) <= P.trolley.accel_limit_mps2


@pytest.mark.parametrize("number", STARTS)
def test_clean_acceleration_within_rover_limit(number):
    path = builtin_path(number, params=CLEAN)
    a = np.hypot(second_difference(path.x_m, path.dt_s), second_difference(path.y_m, path.dt_s))
    assert np.max(a) <= P.rover.max_accel_mps2 + 1e-6
    assert np.max(a) >= 0.7  # the profiles do use the rover's acceleration


@pytest.mark.parametrize("number", STARTS)
@pytest.mark.parametrize("seed", SEEDS)
def test_inside_the_field_with_margin(number, seed):
    path = builtin_path(number, seed=seed)
    margin = 0.5
    x0 = STARTS[number][0]
    # paths that start on the field edge X = -40 must only move inwards from it
    assert np.min(path.x_m) >= x0 - 1e-12 if x0 == -40.0 else np.min(path.x_m) >= -40.0 + margin
    assert np.max(path.x_m) <= 40.0 - margin
    assert np.max(np.abs(path.y_m)) <= 10.0 - margin
    late = path.t_s >= 2.0
    if np.ptp(path.x_m) > 0:
        assert np.min(path.x_m[late]) >= -40.0 + margin


@pytest.mark.parametrize("number", STARTS)
def test_position_integrates_velocity_integrates_acceleration(number):
    path = builtin_path(number, seed=5)
    dt = path.dt_s
    for p, v, a in ((path.x_m, path.vx_mps, path.ax_mps2), (path.y_m, path.vy_mps, path.ay_mps2)):
        np.testing.assert_allclose(np.diff(p), (v[:-1] + v[1:]) / 2 * dt, atol=1e-12)
        np.testing.assert_allclose(np.diff(v), a[:-1] * dt, atol=1e-12)


@pytest.mark.parametrize("number", STARTS)
def test_seed_reproducible_and_seed_dependent(number):
    a, b, c = builtin_path(number, seed=7), builtin_path(number, seed=7), builtin_path(number, seed=8)
    for key in ("x_m", "y_m", "vx_mps", "vy_mps", "ax_mps2", "ay_mps2"):
        assert np.array_equal(getattr(a, key), getattr(b, key))
    assert not np.array_equal(a.ax_mps2 + a.ay_mps2, c.ax_mps2 + c.ay_mps2)


@pytest.mark.parametrize("number", STARTS)
def test_noise_snr_is_20_db_and_white(number):
    clean = builtin_path(number, params=CLEAN)
    noisy = builtin_path(number, seed=11)
    for axis in ("ax_mps2", "ay_mps2"):
        signal, noise = getattr(clean, axis)[:-1], (getattr(noisy, axis) - getattr(clean, axis))[:-1]
        if not np.any(signal):
            assert not np.any(noise)  # no clean motion on this axis -> no error on it (Sec. 5)
            continue
        snr_db = 10 * math.log10(np.mean(signal**2) / np.mean(noise**2))
        assert snr_db == pytest.approx(20.0, abs=0.15)
        assert abs(np.mean(noise)) < 4 * np.std(noise) / math.sqrt(noise.size)
        lag1 = np.corrcoef(noise[:-1], noise[1:])[0, 1]
        assert abs(lag1) < 0.03


def test_single_axis_paths_move_only_their_axis():
    p1, p2 = builtin_path(1, seed=2), builtin_path(2, seed=2)
    assert np.all(p1.y_m == 0.0) and np.all(p1.vy_mps == 0.0)
    assert np.all(p2.x_m == -40.0) and np.all(p2.vx_mps == 0.0)


def test_path1_uphill_then_downhill_speed_changes():
    v = builtin_path(1, params=CLEAN).vx_mps
    assert np.all(v >= -1e-9)
    first_peak = int(np.argmax(v > 3.4))
    dip = first_peak + int(np.argmax(v[first_peak:] < 2.1))
    rise = dip + int(np.argmax(v[dip:] > 3.7))
    assert first_peak < dip < rise
    plateau = v[dip + 100:rise - 2000]
    assert plateau.size > 2000 and np.ptp(plateau) < 1e-6  # speed stabilises on the slope
    assert abs(v[-1]) < 1e-9  # stops
    # hand-summed segment distances: 7 + 17.5 + 4.125 + 12 + 5.22 + 11.4 + 9.5 m from -40
    assert builtin_path(1, params=CLEAN).x_m[-1] == pytest.approx(-40 + 66.745, abs=1e-6)


def test_path2_reverses_several_times_in_y():
    path = builtin_path(2, seed=1)
    v = path.vy_mps
    signs = np.sign(v[np.abs(v) > 0.5])
    assert np.count_nonzero(np.diff(signs)) >= 5
    assert np.min(path.y_m) < -4 and np.max(path.y_m) > 4
    assert np.max(np.abs(v)) == pytest.approx(3.0, abs=0.1)


def curvature_radius(path):
    dt = path.dt_s
    vx, vy = np.gradient(path.x_m, dt), np.gradient(path.y_m, dt)
    ax, ay = np.gradient(vx, dt), np.gradient(vy, dt)
    speed = np.hypot(vx, vy)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = (vx * ay - vy * ax) / speed**3
    return speed, kappa


@pytest.mark.parametrize("params, tol", [(CLEAN, 0.01), (P, 0.3)])
def test_path3_turn_radius_10m_at_3mps(params, tol):
    path = builtin_path(3, seed=4, params=params)
    speed, kappa = curvature_radius(path)
    turning = (np.abs(kappa) > 0.05) & (speed > 2.5)
    assert np.count_nonzero(turning) * path.dt_s == pytest.approx(math.pi * 10 / 3, abs=0.3)
    assert np.median(1 / np.abs(kappa[turning])) == pytest.approx(10.0, abs=tol)
    assert np.median(speed[turning]) == pytest.approx(3.0, abs=0.05)
    heading = np.arctan2(path.vy_mps, path.vx_mps)
    assert heading[100] == pytest.approx(math.pi / 2, abs=0.05)
    i_last_moving = np.flatnonzero(speed > 0.5)[-1]
    assert heading[i_last_moving] == pytest.approx(-math.pi / 2, abs=0.05)  # a U-turn


def test_path4_two_opposite_turns_make_a_lane_change():
    path = builtin_path(4, params=CLEAN)
    speed, kappa = curvature_radius(path)
    signs = np.sign(kappa[(np.abs(kappa) > 0.05) & (speed > 2.5)])
    assert signs[0] > 0 and signs[-1] < 0 and np.count_nonzero(np.diff(signs)) == 1
    heading = np.arctan2(path.vy_mps, path.vx_mps)[speed > 0.5]
    assert np.max(heading) == pytest.approx(math.pi / 4, abs=0.01)
    assert path.y_m[-1] == pytest.approx(2 * 10 * (1 - math.cos(math.pi / 4)), abs=0.01)
    cruise = np.hypot(path.vx_mps, path.vy_mps)
    assert np.mean(np.abs(cruise[cruise > 0.1] - 3.0) < 0.01) > 0.6  # mostly about 3 m/s


def test_at_interpolates_and_holds_after_the_end():
    path = builtin_path(3, seed=0)
    x, y, vx, vy = path.at(0.0105)
    assert x == pytest.approx((path.x_m[10] + path.x_m[11]) / 2, abs=1e-12)
    assert vy == pytest.approx((path.vy_mps[10] + path.vy_mps[11]) / 2, abs=1e-12)
    assert isinstance(x, float)
    t = np.arange(0, 30, 0.05)
    xs, ys, vxs, vys = path.at(t)
    assert xs.shape == t.shape
    after = t > path.duration_s
    assert np.all(xs[after] == path.x_m[-1]) and np.all(vys[after] == path.vy_mps[-1])
    assert path.at(1e6)[:2] == (path.x_m[-1], path.y_m[-1])


def test_coarser_sampling_keeps_duration_and_shape():
    fine, coarse = builtin_path(4, params=CLEAN), builtin_path(4, params=CLEAN, dt_s=5e-3)
    assert coarse.dt_s == pytest.approx(5e-3)
    assert coarse.duration_s == pytest.approx(fine.duration_s, abs=5e-3)
    np.testing.assert_allclose(coarse.x_m, fine.at(coarse.t_s)[0], atol=1e-3)


def test_arrays_are_read_only():
    path = builtin_path(1)
    with pytest.raises(ValueError):
        path.x_m[0] = 1.0


@pytest.mark.parametrize("bad", [0, 5, -1, True, 2.5, "1"])
def test_bad_path_number_names_allowed_set(bad):
    with pytest.raises(LgcfError, match=r"path = .*must be one of 1, 2, 3, 4"):
        builtin_path(bad)


@pytest.mark.parametrize("bad", [0.0, -1e-3, 1.0, float("nan")])
def test_bad_dt_names_range(bad):
    with pytest.raises(LgcfError, match=r"dt_s = .*\[1e-05, 0.05\] s"):
        builtin_path(1, dt_s=bad)


def test_smaller_field_is_an_error_naming_axis_and_range():
    small = with_values(P, {"trolley.travel_m": 5.0})
    with pytest.raises(LgcfError, match=r"path 2: y = .* outside the field, allowed \[-5, 5\] m"):
        builtin_path(2, params=small)


def test_lower_axis_limits_warn_with_peak_and_limit():
    slow = with_values(P, {"crane.speed_limit_mps": 2.0, "crane.accel_limit_mps2": 0.5})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        builtin_path(1, params=slow)
    texts = [str(w.message) for w in caught if issubclass(w.category, PathWarning)]
    assert any("peak |vx| = 3.8" in t and "crane speed limit 2 m/s" in t for t in texts)
    assert any("peak |ax|" in t and "crane acceleration limit 0.5 m/s^2" in t for t in texts)
    assert issubclass(PathWarning, UserWarning)


def test_default_paths_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error", PathWarning)
        for n in STARTS:
            builtin_path(n, seed=9)


def test_desired_path_rejects_mismatched_arrays():
    t = np.arange(5) * 1e-3
    z = np.zeros(5)
    with pytest.raises(LgcfError, match="x_m"):
        DesiredPath("p", t, np.zeros(4), z, z, z, z, z)
    with pytest.raises(LgcfError, match="start at 0"):
        DesiredPath("p", t + 1, z, z, z, z, z, z)
