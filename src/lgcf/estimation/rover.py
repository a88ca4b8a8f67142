"""Delay-compensating Kalman predictor of the rover's position, speed and acceleration (per axis).

Model: constant acceleration driven by white jerk of power spectral density ``jerk_psd`` (m^2/s^5), sampled
at the vision period T (Sec. 4.1: 20 Hz, sigma 0.01 m):

    s = [p, v, a],  s(j+1) = F s(j) + w,  F = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]],
    Q = q [[T^5/20, T^4/8, T^3/6], [T^4/8, T^3/3, T^2/2], [T^3/6, T^2/2, T]],  z = p + n, n ~ N(0, sigma^2).

The filter runs in its steady state (gain from the discrete Riccati equation): at a fixed frame rate it is
the optimal time-varying filter after its transient, and the rover starts at rest at a known place, so the
transient is not needed. A frame that arrives (``delay`` frames after it was taken) updates the state at
its sampling time; the rover state at any later instant t is the prediction F(t - t_j) s(j), which removes
the vision delay and the hold. A missing frame (NaN) is skipped: the state is only predicted.

The estimate depends on the vision samples alone, not on the closed loop, so :func:`estimate_at` computes
it for all control instants before a run.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg


def ca_model(T: float, jerk_psd: float) -> tuple[np.ndarray, np.ndarray]:
    """(F, Q) of the constant-acceleration model over T seconds."""
    F = np.array([[1.0, T, T * T / 2], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    Q = jerk_psd * np.array([
        [T**5 / 20, T**4 / 8, T**3 / 6],
        [T**4 / 8, T**3 / 3, T**2 / 2],
        [T**3 / 6, T**2 / 2, T],
    ])
    return F, Q


def steady_state_gain(T: float, jerk_psd: float, noise_m: float) -> np.ndarray:
    """Steady-state Kalman gain (3,) of the position measurement (measurement-update form)."""
    F, Q = ca_model(T, jerk_psd)
    H = np.array([[1.0, 0.0, 0.0]])
    R = np.array([[max(noise_m, 1e-9) ** 2]])
    P = scipy.linalg.solve_discrete_are(F.T, H.T, Q, R)  # a-priori covariance
    return (P @ H.T / (H @ P @ H.T + R)).ravel()


def filter_frames(z_m: np.ndarray, T: float, gain: np.ndarray, s0: np.ndarray) -> np.ndarray:
    """Filtered states (n, 3) at each frame's sampling time; NaN frames are predicted over, not used."""
    F, _ = ca_model(T, 0.0)
    s = np.asarray(s0, dtype=float).copy()
    out = np.empty((len(z_m), 3))
    for j, z in enumerate(z_m):
        if j > 0:
            s = F @ s
        if np.isfinite(z):
            s = s + gain * (z - s[0])
        out[j] = s
    return out


def estimate_at(t_s: np.ndarray, frame_t_s: np.ndarray, z_m: np.ndarray, delay_frames: int,
                jerk_psd: float, noise_m: float, p0_m: float) -> np.ndarray:
    """Rover [p, v, a] predicted to each instant of ``t_s`` from the frames available then (n, 3).

    Frame j (taken at frame_t_s[j]) is available from frame_t_s[j] + delay_frames T on. Before the first
    frame arrives the rover is at rest at ``p0_m``.
    """
    T = float(frame_t_s[1] - frame_t_s[0])
    states = filter_frames(z_m, T, steady_state_gain(T, jerk_psd, noise_m), np.array([p0_m, 0.0, 0.0]))
    j = np.floor(np.asarray(t_s) / T + 1e-9).astype(np.int64) - delay_frames
    ahead = np.asarray(t_s) - frame_t_s[np.clip(j, 0, None)]
    s = states[np.clip(j, 0, len(states) - 1)]
    p = s[:, 0] + s[:, 1] * ahead + 0.5 * s[:, 2] * ahead**2
    v = s[:, 1] + s[:, 2] * ahead
    out = np.column_stack([p, v, s[:, 2]])
    out[j < 0] = (p0_m, 0.0, 0.0)
    return out
