"""Rover predictor: time-varying Kalman filter against an independent recursion, the jump-hypothesis bank
(exact on a noise-free acceleration step), delay removal, missed frames, outliers, seeding."""

from dataclasses import replace

import numpy as np
import pytest

from lgcf.estimation.rover import ca_model, estimate_at, estimate_vision, filter_frames, jerk_psd_for
from lgcf.params import FacilityParams, ParameterError, with_values
from lgcf.params.schema import EstimatorParams
from lgcf.paths import builtin_path
from lgcf.sensors.vision import measure

T = 0.05
PLAIN = EstimatorParams(jump_prob=0.0, gate_sigma=1e6)  # the time-varying CA filter alone


def reference_kf(z, q, sigma, p0, start_var):
    """Textbook time-varying Kalman filter in matrix form (independent of the kernel's loops)."""
    F, Q = ca_model(T, q)
    H = np.array([[1.0, 0.0, 0.0]])
    x, P, out = np.array([p0, 0.0, 0.0]), np.diag([0.0, 0.0, start_var]), []
    for j, zj in enumerate(z):
        if j > 0:
            x, P = F @ x, F @ P @ F.T + Q
        if np.isfinite(zj):
            K = P @ H.T @ np.linalg.inv(H @ P @ H.T + sigma**2)
            x, P = x + (K @ (zj - H @ x)).ravel(), (np.eye(3) - K @ H) @ P
        out.append(x)
    return np.array(out), P


@pytest.mark.slow
def test_plain_filter_equals_the_textbook_recursion_with_a_missed_frame():
    rng = np.random.default_rng(1)
    t = np.arange(300) * T
    z = 0.4 * t**2 + rng.normal(0, 0.01, 300)
    z[50:53] = np.nan
    got = filter_frames(z, T, 0.01, 0.0, PLAIN).states
    want, _ = reference_kf(z, PLAIN.jerk_psd, 0.01, 0.0, PLAIN.start_accel_sigma_mps2**2)
    assert np.allclose(got, want, rtol=0, atol=1e-10)


@pytest.mark.parametrize("sigma", [0.01, 0.0033])
def test_error_spread_matches_the_filters_own_covariance(sigma):
    """A rover moving as the model says (white jerk): the error spread equals the filter's a-posteriori sigma."""
    n = 20000
    est = EstimatorParams(jerk_psd=0.3, jump_prob=0.0, gate_sigma=1e6, start_accel_sigma_mps2=0.0)
    q = jerk_psd_for(sigma, est)[0]
    assert q == pytest.approx(0.3 * (0.01 / sigma) ** 2)
    F, Q = ca_model(T, q)
    rng = np.random.default_rng(0)
    w = rng.multivariate_normal(np.zeros(3), Q, size=n)
    truth = np.zeros((n, 3))
    for j in range(1, n):
        truth[j] = F @ truth[j - 1] + w[j]
    z = truth[:, 0] + rng.normal(0, sigma, n)
    _, P = reference_kf(z[:3000], q, sigma, 0.0, 0.0)
    states = filter_frames(z, T, sigma, 0.0, est).states
    assert np.std(states[100:, 0] - truth[100:, 0]) == pytest.approx(np.sqrt(P[0, 0]), rel=0.05)
    assert np.sqrt(P[0, 0]) < sigma


def test_constant_acceleration_rover_is_predicted_exactly_through_the_delay():
    frames = np.arange(400) * T
    a, p0 = 0.3, -5.0
    t = np.arange(0, 19.9, 0.005)
    est = estimate_at(t, frames, p0 + 0.5 * a * frames**2, 1, noise_m=0.01, p0_m=p0)
    late = t > 10
    assert np.max(np.abs(est[late, 0] - (p0 + 0.5 * a * t[late] ** 2))) < 1e-6
    assert np.max(np.abs(est[late, 1] - a * t[late])) < 1e-6
    # a held, delayed sample would lag by about v (delay + hold)
    held = p0 + 0.5 * a * (np.floor(t / T - 1) * T) ** 2
    assert np.max(np.abs(held[late] - (p0 + 0.5 * a * t[late] ** 2))) > 0.2


def test_acceleration_step_is_found_exactly_by_the_jump_bank():
    """Noise-free step of 1.5 m/s^2 half a frame before frame 200: the hypothesis signature is exact, so once
    committed the state equals the truth; the plain filter is still lagging then."""
    frames = np.arange(300) * T
    t0, da = 199.5 * T, 1.5
    lag = np.clip(frames - t0, 0, None)
    p = 0.2 * frames**2 / 2 + da * lag**2 / 2
    v, a = 0.2 * frames + da * lag, 0.2 + da * (frames > t0)
    est = EstimatorParams(jump_sigma_mps2=1e3, jerk_psd_noise_m=0.001)
    got = filter_frames(p, T, 0.001, 0.0, est).states
    plain = filter_frames(p, T, 0.001, 0.0, replace(PLAIN, jerk_psd_noise_m=0.001)).states
    after = slice(206, None)
    truth = np.column_stack([p, v, a])
    assert np.max(np.abs(got[after] - truth[after])) < 1e-7
    assert np.max(np.abs(plain[after][:10, 0] - p[after][:10])) > 1e-3
    assert np.max(np.abs(got[100:199] - truth[100:199])) < 1e-9  # no false jump before


def test_missed_frames_are_bridged():
    frames = np.arange(200) * T
    z = 0.1 * frames**2
    z[100:110] = np.nan  # 0.5 s dropout
    t = np.arange(0, 9.9, 0.005)
    est = estimate_at(t, frames, z, 1, noise_m=0.01)
    assert np.all(np.isfinite(est))
    assert np.max(np.abs(est[t > 6, 0] - 0.1 * t[t > 6] ** 2)) < 1e-3


def test_outlier_is_rejected_counted_and_equals_a_missed_frame():
    rng = np.random.default_rng(2)
    frames = np.arange(300) * T
    z = 0.3 * frames**2 + rng.normal(0, 0.01, 300)
    spiked, missing = z.copy(), z.copy()
    spiked[150] += 0.5
    missing[150] = np.nan
    got = filter_frames(spiked, T, 0.01, 0.0, EstimatorParams())
    assert np.flatnonzero(got.rejected).tolist() == [150]
    assert np.array_equal(got.states, filter_frames(missing, T, 0.01, 0.0, EstimatorParams()).states)
    assert not filter_frames(z, T, 0.01, 0.0, EstimatorParams()).rejected.any()


def test_a_real_displacement_is_accepted_after_max_rejected_frames():
    frames = np.arange(200) * T
    z = np.where(frames >= 5.0, 0.5, 0.0)  # the rover (or the camera) really moved by 0.5 m
    got = filter_frames(z, T, 0.01, 0.0, EstimatorParams(max_rejected=3))
    assert np.flatnonzero(got.rejected).tolist() == [100, 101, 102]
    assert abs(got.states[-1, 0] - 0.5) < 0.01


def test_before_the_first_frame_the_rover_is_at_its_start():
    frames = np.arange(10) * T
    est = estimate_at(np.array([0.0, 0.02, 0.049]), frames, np.ones(10), 1, 1.0, 0.01, 3.0)
    assert np.array_equal(est, np.tile([3.0, 0.0, 0.0], (3, 1)))


def test_a_given_jerk_psd_is_used_unscaled():
    """estimate_at(..., jerk_psd, noise_m, p0_m): q = jerk_psd at any noise; None: the params' scaled q."""
    rng = np.random.default_rng(6)
    frames = np.arange(200) * T
    z = 0.2 * frames**2 + rng.normal(0, 0.0033, 200)
    t = np.arange(0, 9.9, 0.005)
    fixed = estimate_at(t, frames, z, 1, 1.0, 0.0033, 0.0)
    same = EstimatorParams(jerk_psd=1.0, jerk_psd_noise_m=0.0033)
    assert np.array_equal(fixed, estimate_at(t, frames, z, 1, noise_m=0.0033, est=same))
    assert not np.array_equal(fixed, estimate_at(t, frames, z, 1, noise_m=0.0033, est=EstimatorParams(jerk_psd=1.0)))


def seeded_run(seed, params):
    path = builtin_path(2, seed=seed, params=params)
    t = np.arange(0, path.duration_s, 0.005)
    x, y, vx, vy = path.at(t)
    return estimate_vision(t, measure(path, params.sensors, seed), (x[0], y[0]), params), (x, y)


def test_seeded_runs_repeat_and_differ_between_seeds():
    p = FacilityParams()
    a, _ = seeded_run(4, p)
    b, _ = seeded_run(4, p)
    c, _ = seeded_run(5, p)
    assert np.array_equal(a.state, b.state) and not np.array_equal(a.state, c.state)
    assert a.state.shape[1:] == (2, 3) and a.rejected.tolist() == [0, 0]


def test_jump_bank_beats_the_plain_filter_on_path_two():
    """Path 2 (Sec. 4.1, Fig. 5): acceleration jumps of up to 2 m/s^2; same seed and jerk PSD."""
    p = FacilityParams()
    plain = with_values(p, {"estimator.jump_prob": 0.0})
    (est, (x, y)), (ref, _) = seeded_run(0, p), seeded_run(0, plain)
    rms = [np.sqrt(np.mean((e.state[:, 0, 0] - x) ** 2 + (e.state[:, 1, 0] - y) ** 2)) for e in (est, ref)]
    assert rms[0] < 0.95 * rms[1]
    assert rms[0] < 0.02


def test_estimator_parameters_are_range_checked():
    with pytest.raises(ParameterError, match="estimator.jump_prob"):
        with_values(FacilityParams(), {"estimator.jump_prob": 0.7})
