"""Rover predictor: steady-state gain vs a time-varying Kalman filter, delay removal, missed frames."""

import numpy as np
import pytest

from lgcf.estimation.rover import ca_model, estimate_at, steady_state_gain

T = 0.05


def test_gain_equals_converged_time_varying_filter():
    q, sigma = 0.5, 0.01
    F, Q = ca_model(T, q)
    H = np.array([[1.0, 0.0, 0.0]])
    P = np.eye(3)
    for _ in range(5000):  # independent reference: the covariance recursion of the time-varying filter
        P = F @ P @ F.T + Q
        K = P @ H.T / (H @ P @ H.T + sigma**2)
        P = (np.eye(3) - K @ H) @ P
    assert np.allclose(steady_state_gain(T, q, sigma), K.ravel(), rtol=1e-8)


def test_constant_acceleration_rover_is_predicted_exactly_through_the_delay():
    frames = np.arange(400) * T
    a, v0, p0 = 0.3, 1.0, -5.0
    truth = lambda t: p0 + v0 * t + 0.5 * a * t**2  # noqa: E731
    t = np.arange(0, 19.9, 0.005)
    est = estimate_at(t, frames, truth(frames), 1, 1.0, 0.01, p0)
    late = t > 10
    assert np.max(np.abs(est[late, 0] - truth(t[late]))) < 1e-6
    assert np.max(np.abs(est[late, 1] - (v0 + a * t[late]))) < 1e-6
    # a held, delayed sample would lag by about v (delay + hold): 0.25 m at 4 m/s
    held = truth(np.floor(t / T - 1) * T)
    assert np.max(np.abs(held[late] - truth(t[late]))) > 0.2


def test_missed_frames_are_bridged():
    frames = np.arange(200) * T
    z = 2.0 * frames
    z_missing = z.copy()
    z_missing[100:110] = np.nan  # 0.5 s dropout
    t = np.arange(0, 9.9, 0.005)
    est = estimate_at(t, frames, z_missing, 1, 1.0, 0.01, 0.0)
    assert np.all(np.isfinite(est))
    assert np.max(np.abs(est[t > 6, 0] - 2.0 * t[t > 6])) < 1e-3


def test_before_the_first_frame_the_rover_is_at_its_start():
    frames = np.arange(10) * T
    est = estimate_at(np.array([0.0, 0.02, 0.049]), frames, np.ones(10), 1, 1.0, 0.01, 3.0)
    assert np.array_equal(est, np.tile([3.0, 0.0, 0.0], (3, 1)))


@pytest.mark.parametrize("sigma", [0.01, 0.0033])
def test_error_matches_the_filters_own_covariance(sigma):
    """A rover moving as the model says (white jerk): the error spread equals the filter's a-posteriori sigma."""
    q = 0.3
    F, Q = ca_model(T, q)
    P = np.eye(3)
    for _ in range(5000):
        P = F @ P @ F.T + Q
        K = P[:, :1] / (P[0, 0] + sigma**2)
        P = P - K @ P[:1, :]
    rng = np.random.default_rng(0)
    n = 20000
    w = rng.multivariate_normal(np.zeros(3), Q, size=n)
    truth = np.zeros((n, 3))
    for j in range(1, n):
        truth[j] = F @ truth[j - 1] + w[j]
    frames = np.arange(n) * T
    est = estimate_at(frames, frames, truth[:, 0] + rng.normal(0, sigma, n), 0, q, sigma, 0.0)
    assert np.std(est[100:, 0] - truth[100:, 0]) == pytest.approx(np.sqrt(P[0, 0]), rel=0.05)
    assert np.sqrt(P[0, 0]) < sigma
