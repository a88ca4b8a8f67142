"""The project's stress paths: figure-eight, slalom, emergency stop, acceleration step.

Checked from the arrays, not from the generator; the clean profile is the path with the noise 300 dB down.
"""

import json
import math
import warnings

import numpy as np
import pytest

from lgcf.cli import main
from lgcf.errors import LgcfError
from lgcf.params import FacilityParams, with_values
from lgcf.paths import STRESS_PATHS, builtin_path, load_path

P = FacilityParams()
CLEAN = with_values(P, {"rover.accel_snr_db": 300.0})
SEEDS = (0, 1, 2, 3, 4, 5)
MARGIN = 0.5
NOISE_SPEED_DRIFT = 0.05  # m/s: the 20 dB acceleration noise integrated over a path, measured <= 0.03


def second_difference(p, dt):
    return np.diff(p, 2) / dt**2


def speed(path):
    return np.hypot(path.vx_mps, path.vy_mps)


def clean_accel(path):
    """(tangential, normal) clean acceleration per sample interval and the speed at its start."""
    v = np.stack([path.vx_mps, path.vy_mps], axis=1)
    a = np.stack([path.ax_mps2, path.ay_mps2], axis=1)[:-1]
    s = np.linalg.norm(v[:-1], axis=1)
    moving = s > 1e-9
    u = np.where(moving[:, None], v[:-1] / np.where(moving, s, 1.0)[:, None], 0.0)
    tangential = np.sum(a * u, axis=1)
    normal = u[:, 0] * a[:, 1] - u[:, 1] * a[:, 0]
    return tangential, normal, s


def runs(signs):
    """Signs of the runs of consecutive equal nonzero signs."""
    signs = signs[signs != 0]
    return signs[np.r_[True, signs[1:] != signs[:-1]]]


def test_stress_paths_exported():
    assert STRESS_PATHS == ("figure8", "slalom", "estop", "accel-step")


@pytest.mark.parametrize("name", STRESS_PATHS)
def test_starts_at_rest_inside_the_field(name):
    path = builtin_path(name, seed=3)
    assert path.name == f"path {name}"
    assert path.vx_mps[0] == 0.0 and path.vy_mps[0] == 0.0
    assert abs(path.x_m[0]) <= 40.0 - 1.5 and abs(path.y_m[0]) <= 10.0 - 1.5
    assert path.t_s[0] == 0.0 and path.dt_s == pytest.approx(1e-3)
    assert 15.0 <= path.duration_s <= 60.0
    assert speed(path)[100] > 0  # moves at once


@pytest.mark.parametrize("name", STRESS_PATHS)
@pytest.mark.parametrize("seed", SEEDS)
def test_inside_field_limits_and_end_at_rest_with_noise(name, seed):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no PathWarning: the facility can follow every stress path
        path = builtin_path(name, seed=seed)
    assert np.max(np.abs(path.x_m)) <= P.crane.travel_m - MARGIN
    assert np.max(np.abs(path.y_m)) <= P.trolley.travel_m - MARGIN
    assert np.max(speed(path)) <= P.rover.max_speed_mps + NOISE_SPEED_DRIFT
    assert np.max(np.abs(path.vx_mps)) <= P.crane.speed_limit_mps
    assert np.max(np.abs(path.vy_mps)) <= P.trolley.speed_limit_mps
    for pos, arr, limit in ((path.x_m, path.ax_mps2, P.crane.accel_limit_mps2),
                            (path.y_m, path.ay_mps2, P.trolley.accel_limit_mps2)):
        assert np.max(np.abs(second_difference(pos, path.dt_s))) <= limit
        assert np.max(np.abs(arr)) <= limit
    last = path.t_s >= path.duration_s - 2.0
    assert np.max(speed(path)[last]) <= NOISE_SPEED_DRIFT
    assert np.ptp(path.x_m[last]) <= 0.1 and np.ptp(path.y_m[last]) <= 0.1


@pytest.mark.parametrize("name", STRESS_PATHS)
def test_clean_profile_within_rover_limits_and_ends_at_rest(name):
    path = builtin_path(name, params=CLEAN)
    a = np.hypot(second_difference(path.x_m, path.dt_s), second_difference(path.y_m, path.dt_s))
    assert np.max(a) <= P.rover.max_accel_mps2 + 1e-6
    assert np.max(a) >= 0.7
    assert np.max(speed(path)) <= P.rover.max_speed_mps + 1e-9
    last = path.t_s >= path.duration_s - 2.0
    assert np.max(speed(path)[last]) <= 1e-9


@pytest.mark.parametrize("name", STRESS_PATHS)
def test_seed_reproducible_and_seed_dependent(name):
    a, b, c = builtin_path(name, seed=7), builtin_path(name, seed=7), builtin_path(name, seed=8)
    for key in ("x_m", "y_m", "vx_mps", "vy_mps", "ax_mps2", "ay_mps2"):
        assert np.array_equal(getattr(a, key), getattr(b, key))
    assert not np.array_equal(a.ax_mps2, c.ax_mps2)


def test_figure8_two_loops_of_opposite_curvature():
    path = builtin_path("figure8", params=CLEAN)
    _, normal, s = clean_accel(path)
    curvature = np.where(s > 0.5, normal / np.maximum(s, 1e-9) ** 2, 0.0)
    turning = np.sign(np.where(np.abs(curvature) > 1e-3, curvature, 0.0))
    assert list(runs(turning)) == [-1.0, 1.0]  # a right loop, then a left loop
    assert 1 / np.max(np.abs(curvature)) == pytest.approx(8.5, rel=1e-3)
    assert np.max(np.abs(normal)) == pytest.approx(2.8**2 / 8.5, rel=1e-3)  # <= 1 m/s^2 centripetal
    # each loop turns the heading through 270 deg, and the eight closes where it started
    moving = speed(path) > 0.5
    heading = np.unwrap(np.arctan2(path.vy_mps[moving], path.vx_mps[moving]))
    assert np.ptp(heading) == pytest.approx(1.5 * math.pi, abs=1e-3)
    assert heading[-1] == pytest.approx(heading[0], abs=1e-6)
    assert (path.x_m[-1], path.y_m[-1]) == pytest.approx((path.x_m[0], path.y_m[0]), abs=1e-6)
    # one loop on each side of the crossing
    assert np.max(path.x_m) > 15 and np.min(path.x_m) < -15
    # and with noise the loops keep their sense
    noisy = builtin_path("figure8", seed=2)
    mid = len(noisy.t_s) // 2
    q = int(0.17 * len(noisy.t_s))  # a quarter into each loop
    for k, sign in ((mid - q, -1), (mid + q, 1)):
        cross = noisy.vx_mps[k] * noisy.vy_mps[k + 500] - noisy.vy_mps[k] * noisy.vx_mps[k + 500]
        assert np.sign(cross) == sign


def test_slalom_six_or_more_alternating_gates_along_x():
    path = builtin_path("slalom", params=CLEAN)
    _, normal, s = clean_accel(path)
    turning = np.sign(np.where(np.abs(normal) > 1e-3, normal, 0.0))
    turns = runs(turning)
    assert len(turns) >= 6 and np.all(turns[1:] != turns[:-1])
    assert np.max(np.abs(normal)) == pytest.approx(0.9, rel=1e-3)  # R 10 m at 3 m/s
    # gates: alternate extremes of Y, while X only increases
    vy = path.vy_mps
    crossing = np.flatnonzero((vy[:-1] > 0) & (vy[1:] <= 0) | (vy[:-1] < 0) & (vy[1:] >= 0))
    apex = crossing[np.abs(path.ay_mps2[crossing]) > 0.5]  # mid-turn, not the rounding on the straights
    gates = path.y_m[apex]
    assert len(gates) >= 6
    assert np.all(np.sign(gates[1:]) != np.sign(gates[:-1]))
    assert np.all(np.abs(gates) > 0.9)
    assert np.all(np.diff(path.x_m) >= 0)
    cruise = speed(path)[apex]
    assert cruise == pytest.approx(np.full(len(apex), 3.0), abs=1e-6)


def test_estop_from_4mps_at_the_rovers_maximum_deceleration():
    path = builtin_path("estop", params=CLEAN)
    tangential, _, s = clean_accel(path)
    assert np.max(speed(path)) == pytest.approx(P.rover.max_speed_mps, abs=1e-9)
    assert np.all(path.y_m == 0.0) and np.all(np.diff(path.x_m) >= 0)
    braking = tangential < -1e-6
    k = np.flatnonzero(braking)
    assert s[k[0]] == pytest.approx(4.0, abs=1e-2)  # the stop starts at full speed ...
    assert np.all(np.abs(tangential[k[0] + 1:k[-1]] + P.rover.max_accel_mps2) < 1e-6)  # ... at -1 m/s^2
    assert (k[-1] - k[0] + 1) * path.dt_s == pytest.approx(4.0, abs=2e-3)
    assert np.max(tangential[: k[0]]) < 0.9  # the run-up is gentler: the stop is the stress
    # with noise the deceleration stays close to 1 m/s^2 on average
    noisy = builtin_path("estop", seed=1)
    mean = np.mean(noisy.ax_mps2[k[0] + 1:k[-1]])
    assert mean == pytest.approx(-1.0, abs=0.02)


def test_accel_step_steps_of_the_rovers_maximum_acceleration_at_full_speed():
    path = builtin_path("accel-step", params=CLEAN)
    tangential, _, s = clean_accel(path)
    assert np.all(path.y_m == 0.0)
    a_max = P.rover.max_accel_mps2
    jump = np.diff(tangential)
    steps = np.flatnonzero(np.abs(jump) >= 0.9 * a_max)  # sample where the step lands is steps + 1
    at = s[steps + 1]
    # a step 0 -> +1 m/s^2 from 3 m/s, a reversal +1 -> -1 m/s^2 at the rover's 4 m/s, and a step
    # 0 -> -1 m/s^2 down from 4 m/s
    assert any(abs(jump[k] - a_max) < 1e-6 and abs(at[i] - 3.0) < 0.01 for i, k in enumerate(steps))
    reversal = [i for i, k in enumerate(steps) if abs(jump[k] + 2 * a_max) < 1e-6]
    assert reversal and all(abs(at[i] - P.rover.max_speed_mps) < 0.01 for i in reversal)
    assert any(abs(jump[k] + a_max) < 1e-6 and abs(at[i] - 4.0) < 0.01 for i, k in enumerate(steps))
    assert np.max(np.abs(tangential)) == pytest.approx(a_max, abs=1e-6)


@pytest.mark.parametrize("spec", [*STRESS_PATHS, " Figure8 ", "ESTOP"])
def test_load_path_accepts_the_names(spec):
    path = load_path(spec, seed=2)
    name = spec.strip().lower()
    assert path.name == f"path {name}"
    assert np.array_equal(path.x_m, builtin_path(name, seed=2).x_m)


@pytest.mark.parametrize("bad", ["figure9", "eight", "", "5"])
def test_unknown_name_lists_every_allowed_path(bad):
    allowed = "1, 2, 3, 4, figure8, slalom, estop, accel-step"
    with pytest.raises(LgcfError, match=rf"path = .*must be one of {allowed} or a \.csv file"):
        load_path(bad)
    with pytest.raises(LgcfError, match=rf"must be one of {allowed}$"):
        builtin_path(bad)
    with pytest.raises(LgcfError, match="must be one of"):
        builtin_path("FIGURE8")  # builtin_path takes the exact name; load_path normalises


def test_cli_simulate_figure8(tmp_path, capsys):
    code = main(["simulate", "--path", "figure8", "--controller", "lqi", "--json", "--out", str(tmp_path)])
    out, err = capsys.readouterr()
    assert code == 0, err
    summary = json.loads(out)
    assert summary["path"] == "path figure8" and summary["controller"] == "lqi"
    assert summary["constraint_violations"] == 0
    assert math.isfinite(summary["max_error_m"]) and summary["max_error_m"] < 1.0
    for file in summary["files"].values():
        assert (tmp_path / file.split("/")[-1]).exists()
