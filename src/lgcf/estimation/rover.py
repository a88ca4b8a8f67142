"""Delay-compensating predictor of the rover's position, speed and acceleration (per axis), beyond the paper.

Vision (Sec. 4.1): one position per axis every T = 50 ms with white Gaussian noise sigma (0.01 m), reaching
the position loop one frame (50 ms) late. The rover (Sec. 4.1) drives piecewise-constant acceleration
profiles (|a| <= 1 m/s^2, turns of constant speed) with 20 dB acceleration noise, so its acceleration is
nearly constant between segment boundaries and jumps at them (by up to 2 m/s^2 on path 2).

Model: the time-varying Kalman filter of a constant-acceleration rover driven by white jerk of power
spectral density q (m^2/s^5): ``jerk_psd`` at the noise ``jerk_psd_noise_m`` (0.01 m), scaled with 1/sigma^2
for another noise sigma, so the filter is slower the noisier the vision (q/sigma^2 ~ 1/sigma^4: the scaling
measured best in docs/estimation.md),

    s = [p, v, a],  s(j+1) = F s(j) + w,  F = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]],
    Q = q [[T^5/20, T^4/8, T^3/6], [T^4/8, T^3/3, T^2/2], [T^3/6, T^2/2, T]],  z = p + n, n ~ N(0, sigma^2),

started from the known start (at rest at p0: p and v exact, a ~ N(0, start_accel_sigma^2): every path moves
at once). A low q keeps the noise out; the jumps are handled by a bank of hypotheses "the acceleration
jumped by nu ~ N(0, jump_sigma^2) in the frame interval before frame theta", one per frame of the last
``window_frames`` (the generalised likelihood ratio of Willsky and Jones, 1976, with a Gaussian prior on
the jump, so each hypothesis has a closed-form marginal likelihood). Under hypothesis theta the innovations
r(j) of the filter carry the signature g(j) nu, g = H d-, with the error signature recursion

    d-(theta) = [T^2/8, T/2, 1] (jump half a frame before theta),  d+ = d- - K g,  d-(j+1) = F d+(j),

so A = sum g^2/S and B = sum g r/S give the posterior jump nu = B / (A + 1/jump_sigma^2) and the
likelihood ratio  L = exp(B^2 / (2 (A + 1/jump_sigma^2))) / sqrt(1 + A jump_sigma^2). The frame estimate
is the posterior mean over "no jump" and the hypotheses (prior odds jump_prob / (1 - jump_prob) each);
once one hypothesis of at least two frames' age reaches ``commit_prob`` its jump is added to the state and
its uncertainty d+ d+' / (A + 1/jump_sigma^2) to the covariance, and the bank restarts.

A frame whose innovation (against the posterior-mean prediction) exceeds ``gate_sigma`` sqrt(S) is rejected
as an outlier and counted, unless ``max_rejected`` frames in a row have already been rejected: then the rover
is not where predicted, and the frame is used with its squared innovation added to the position variance
(re-acquisition). A missed frame (NaN) and a rejected one are only predicted over. The rover state at a
control instant t is the prediction F(t - t_j) s(j) from the newest frame j available then, which removes
the vision delay and the hold. The estimate depends on the vision samples alone, not on the closed loop, so
:func:`estimate_at` computes it for all control instants before a run.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from ..errors import LgcfError
from ..jit import kernel, kernel_array, kernel_number
from ..params.schema import EstimatorParams, FacilityParams
from ..sampling import newest_age, sample_index


class FrameEstimate(NamedTuple):
    """Filtered rover states [p, v, a] (n, 3) at each frame's sampling time; frames rejected as outliers; the
    filter's covariance of [p, v, a] (n, 3, 3) at each frame (jumps committed included)."""

    states: np.ndarray
    rejected: np.ndarray
    covariance: np.ndarray


class RoverEstimate(NamedTuple):
    """Both axes at the control instants: [p, v, a] (n, 2, 3) for X, Y; outliers rejected per axis (2,); the
    predicted position's standard deviation (n, 2) (m) and the age (n, 2) (s) of the newest frame the filter
    used (:func:`frame_ages`): what the supervisor's watchdog reads (:mod:`lgcf.safety.watchdog`)."""

    state: np.ndarray
    rejected: np.ndarray
    sigma_m: np.ndarray
    age_s: np.ndarray


def ca_model(T: float, jerk_psd: float) -> tuple[np.ndarray, np.ndarray]:
    """(F, Q) of the constant-acceleration model over T seconds."""
    F = np.array([[1.0, T, T * T / 2], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    Q = jerk_psd * np.array([
        [T**5 / 20, T**4 / 8, T**3 / 6],
        [T**4 / 8, T**3 / 3, T**2 / 2],
        [T**3 / 6, T**2 / 2, T],
    ])
    return F, Q


@kernel
def jump_log_odds(A: float, B: float, jump_sigma: float, log_prior_odds: float) -> float:
    """Log posterior odds "jump at theta" : "no jump" from the hypothesis sums A = sum g^2/S, B = sum g r/S."""
    return log_prior_odds - 0.5 * math.log1p(A * jump_sigma**2) + 0.5 * B * B / (A + 1.0 / jump_sigma**2)


# the filter's parameters: F and Q (row-major), R, start variance, jump sigma and probability, the bank's window,
# commit probability, gate, most rejected in a row, least age to commit (frames), the jerk PSD q, start (m) per axis
VP_F, VP_Q = 0, 9
VP_R, VP_START_VAR, VP_JUMP_SIGMA, VP_JUMP_PROB, VP_WINDOW, VP_COMMIT, VP_GATE, VP_MAX_REJECTED, VP_MIN_AGE, VP_PSD = \
    range(18, 28)
VP_START = 28
VP_N = 30
# one axis's filter state: s, P (row-major), rejected in a row, frames seen, rejected, the newest frame's estimate
# and covariance, its sampling time (s), the newest used frame's (s), then the bank (VB_* blocks of ``window``)
VS_S, VS_P, VS_RUN, VS_FRAMES, VS_REJECTED, VS_OUT, VS_COV, VS_T, VS_USED = 0, 3, 12, 13, 14, 15, 18, 27, 28
VS_BANK = 29
VB_D, VB_A, VB_B, VB_AGE, VB_W, VB_NU = range(6)  # the bank's blocks: D (window x 3), then one number each


@kernel
def axis_state_size(window):
    """Numbers in one axis's filter state with a bank of ``window`` hypotheses."""
    return VS_BANK + 8 * window


@kernel
def frame_update(par, st, z):
    """One frame of the filter of the module docstring on one axis's state ``st`` (its layout VS_*), ``z``
    the frame (NaN: missed or frozen); returns whether it was rejected as an outlier."""
    nh = int(par[VP_WINDOW]) if par[VP_JUMP_PROB] > 0 else 0
    F, Q, R = par[VP_F:VP_F + 9].reshape((3, 3)), par[VP_Q:VP_Q + 9].reshape((3, 3)), par[VP_R]
    jump_sigma, jump_prob, gate_sigma = par[VP_JUMP_SIGMA], par[VP_JUMP_PROB], par[VP_GATE]
    s, P = st[VS_S:VS_S + 3], st[VS_P:VS_P + 9].reshape((3, 3))
    bank = VS_BANK
    D = st[bank:bank + 3 * nh].reshape((nh, 3))
    A, B = st[bank + 3 * nh:bank + 4 * nh], st[bank + 4 * nh:bank + 5 * nh]
    age, w, nu = st[bank + 5 * nh:bank + 6 * nh], st[bank + 6 * nh:bank + 7 * nh], st[bank + 7 * nh:bank + 8 * nh]
    T = F[0, 1]
    inv_var = 1.0 / jump_sigma**2
    log_prior = math.log(jump_prob / (1.0 - jump_prob)) if jump_prob > 0 else -np.inf
    j = int(st[VS_FRAMES])
    rejected = False
    if j > 0:
        s[:] = F @ s
        P[:, :] = F @ P @ F.T + Q
        for h in range(nh):
            if age[h] >= 0:
                D[h] = F @ D[h]
                age[h] += 1
    if nh > 0:  # the new hypothesis replaces the oldest one
        h = j % nh
        D[h, 0], D[h, 1], D[h, 2] = T * T / 8, T / 2, 1.0
        A[h], B[h], age[h], w[h], nu[h] = 0.0, 0.0, 0, 0.0, 0.0
    if np.isfinite(z):
        S = P[0, 0] + R
        r = z - s[0]
        r_mix = r
        for h in range(nh):
            r_mix -= w[h] * nu[h] * D[h, 0]
        beyond = r_mix * r_mix > gate_sigma**2 * S
        if beyond and st[VS_RUN] < par[VP_MAX_REJECTED]:
            rejected = True
            st[VS_RUN] += 1
        else:
            if beyond:  # the rover is not where predicted: re-acquire its position from this frame
                P[0, 0] += r * r
                S += r * r
            st[VS_RUN] = 0
            K = P[:, 0] / S
            s[:] = s + K * r
            P[:, :] = P - np.outer(K, P[0])
            for h in range(nh):
                if age[h] >= 0:
                    g = D[h, 0]
                    A[h] += g * g / S
                    B[h] += g * r / S
                    D[h] = D[h] - g * K
    top, best, k = 0.0, 0.0, -1
    for h in range(nh):
        if age[h] >= 0:
            w[h] = jump_log_odds(A[h], B[h], jump_sigma, log_prior)
            nu[h] = B[h] / (A[h] + inv_var)
            top = max(top, w[h])
    total = math.exp(-top)
    for h in range(nh):
        if age[h] >= 0:
            w[h] = math.exp(w[h] - top)
            total += w[h]
    for h in range(nh):
        w[h] /= total
        if age[h] >= par[VP_MIN_AGE] and w[h] > max(best, par[VP_COMMIT]):
            best, k = w[h], h
    if k >= 0:
        s[:] = s + D[k] * nu[k]
        P[:, :] = P + np.outer(D[k], D[k]) / (A[k] + inv_var)
        age[:] = -1
        w[:] = 0.0
    out = st[VS_OUT:VS_OUT + 3]
    out[:] = s
    st[VS_COV:VS_COV + 9] = P.ravel()
    for h in range(nh):
        if age[h] >= par[VP_MIN_AGE]:
            out[:] += w[h] * nu[h] * D[h]
    st[VS_REJECTED] += rejected
    st[VS_FRAMES] = j + 1
    return rejected


def filter_parameters(T: float, noise_m: float, start_m, est: EstimatorParams) -> np.ndarray:
    """The filter's parameters (VP_*) for frames every ``T`` s of noise ``noise_m`` (m), the rover starting at
    rest at ``start_m`` (m, per axis)."""
    q, sigma = jerk_psd_for(noise_m, est)
    F, Q = ca_model(T, q)
    return np.array([*F.ravel(), *Q.ravel(), sigma**2, est.start_accel_sigma_mps2**2, est.jump_sigma_mps2,
                     est.jump_prob, est.window_frames, est.commit_prob, est.gate_sigma, est.max_rejected,
                     est.min_age_frames, q, *start_m])


def filter_state(par: np.ndarray) -> np.ndarray:
    """Both axes' filter states before the first frame: at rest at the start, the bank empty."""
    size = axis_state_size(int(par[VP_WINDOW]))
    st = np.zeros(2 * size)
    for a in range(2):
        st[a * size + VS_S] = par[VP_START + a]
        st[a * size + VS_P + 8] = par[VP_START_VAR]
        st[a * size + VS_BANK + 5 * int(par[VP_WINDOW]):a * size + VS_BANK + 6 * int(par[VP_WINDOW])] = -1.0
    return st


@kernel
def _filter_kernel(z, par, st):
    """:func:`frame_update` over all frames ``z`` of one axis from its state ``st``: states (n, 3), rejected
    flags (n,) and covariances (n, 3, 3)."""
    n = len(z)
    out, rejected, cov = np.empty((n, 3)), np.zeros(n, dtype=np.bool_), np.empty((n, 3, 3))
    for j in range(n):
        rejected[j] = frame_update(par, st, z[j])
        out[j] = st[VS_OUT:VS_OUT + 3]
        cov[j] = st[VS_COV:VS_COV + 9].reshape((3, 3))
    return out, rejected, cov


@kernel
def predicted_row(st, t_s, start_m, start_var, q, row):
    """Write [p, v, a] predicted to ``t_s`` (s) from the newest frame of one axis's state ``st`` into ``row``
    (at rest at ``start_m`` before any frame); returns the position's standard deviation (m): the frame's
    covariance P over the time ahead dt, (F P F')[0, 0] + Q[0, 0] (:func:`ca_model`, q in m^2/s^5), before any
    frame the start's (acceleration variance ``start_var``) from t = 0."""
    f = np.empty(3)
    P = np.zeros((3, 3))
    if st[VS_FRAMES] > 0:
        ahead = t_s - st[VS_T]
        p, v, a = st[VS_OUT], st[VS_OUT + 1], st[VS_OUT + 2]
        row[0], row[1], row[2] = p + v * ahead + 0.5 * a * ahead**2, v + a * ahead, a
        P[:, :] = st[VS_COV:VS_COV + 9].reshape((3, 3))
    else:
        ahead = t_s
        row[0], row[1], row[2] = start_m, 0.0, 0.0
        P[2, 2] = start_var
    f[0], f[1], f[2] = 1.0, ahead, ahead**2 / 2
    var = 0.0
    for i in range(3):
        for k in range(3):
            var += f[i] * P[i, k] * f[k]
    return math.sqrt(var + q * ahead**5 / 20)


@kernel
def vision_step(parameters, state, packets, slots, n_slots, t_s, held, reference, age_s, sigma_m):
    """The rover estimator of the module docstring as the controller unit steps it: the frame slots decided
    at t_s (s) through :func:`frame_update`, then each axis predicted to t_s from its newest frame."""
    size = axis_state_size(int(parameters[VP_WINDOW]))
    for a in range(2):
        st = state[a * size:(a + 1) * size]
        for i in range(n_slots):
            rejected = frame_update(parameters, st, slots[i, 1 + a])
            st[VS_T] = slots[i, 0]
            if np.isfinite(slots[i, 1 + a]) and not rejected:
                st[VS_USED] = max(st[VS_USED], slots[i, 0])
        sigma_m[a] = predicted_row(st, t_s, parameters[VP_START + a], parameters[VP_START_VAR], parameters[VP_PSD],
                                   reference[a])
        age_s[0, a] = t_s - st[VS_USED]


def jerk_psd_for(noise_m: float, est: EstimatorParams) -> tuple[float, float]:
    """(q, sigma) the filter uses at vision noise ``noise_m``: sigma floored at ``noise_floor_m`` and
    q = jerk_psd (jerk_psd_noise_m / sigma)^2 (a faster filter for less noisy vision)."""
    sigma = max(noise_m, est.noise_floor_m)
    return est.jerk_psd * (est.jerk_psd_noise_m / sigma) ** 2, sigma


def filter_frames(z_m: np.ndarray, T: float, noise_m: float, p0_m: float,
                  est: EstimatorParams) -> FrameEstimate:
    """Filtered [p, v, a] at each frame time (posterior mean over the jump hypotheses), rejected frames.
    ``z_m``: one or more frames (NaN: missed), ``T`` > 0, ``noise_m`` >= 0 and ``p0_m`` finite, else an
    LgcfError (a ValueError)."""
    z_m = kernel_array("z_m", z_m, (None,), "nan")
    T, noise_m = kernel_number("T", T, 1e-300), kernel_number("noise_m", noise_m, 0.0)
    p0_m = kernel_number("p0_m", p0_m)
    par = filter_parameters(T, noise_m, (p0_m, p0_m), est)
    states, rejected, covariance = _filter_kernel(z_m, par, filter_state(par)[:axis_state_size(est.window_frames)])
    return FrameEstimate(states, rejected, covariance)


def predict_to(t_s: np.ndarray, frame_t_s: np.ndarray, states: np.ndarray, delay_frames: int,
               p0_m: float) -> np.ndarray:
    """[p, v, a] (n, 3) at each instant of ``t_s`` from the newest frame state available then.

    Frame j (taken at frame_t_s[j]) is available from frame_t_s[j] + delay_frames T on. Before the first
    frame arrives the rover is at rest at ``p0_m``.
    """
    T = float(frame_t_s[1] - frame_t_s[0])
    t = np.asarray(t_s, dtype=float)
    j = sample_index(t, T) - delay_frames
    jc = np.clip(j, 0, len(states) - 1)
    ahead = t - frame_t_s[jc]
    s = states[jc]
    out = np.column_stack([s[:, 0] + s[:, 1] * ahead + 0.5 * s[:, 2] * ahead**2, s[:, 1] + s[:, 2] * ahead,
                           s[:, 2]])
    out[j < 0] = (p0_m, 0.0, 0.0)
    return out


def predict_sigma(t_s: np.ndarray, frame_t_s: np.ndarray, covariance: np.ndarray, delay_frames: int,
                  jerk_psd: float, start_var: float) -> np.ndarray:
    """Standard deviation (m) of the position :func:`predict_to` gives at each instant of ``t_s``: the newest
    available frame's covariance P predicted over the time ahead dt, (F P F')[0, 0] + Q[0, 0] (:func:`ca_model`,
    ``jerk_psd`` q in m^2/s^5); before the first frame arrives, the start's (acceleration variance
    ``start_var``) predicted from t = 0."""
    T = float(frame_t_s[1] - frame_t_s[0])
    t = np.asarray(t_s, dtype=float)
    j = sample_index(t, T) - delay_frames
    jc = np.clip(j, 0, len(covariance) - 1)
    ahead = np.where(j >= 0, t - frame_t_s[jc], t)
    f = np.stack([np.ones_like(ahead), ahead, ahead**2 / 2], axis=1)
    P = np.where((j >= 0)[:, None, None], covariance[jc], np.diag([0.0, 0.0, start_var]))
    return np.sqrt(np.einsum("ni,nij,nj->n", f, P, f) + jerk_psd * ahead**5 / 20)


def frame_ages(t_s: np.ndarray, frame_t_s: np.ndarray, used: np.ndarray, delay_frames: int) -> np.ndarray:
    """Age (s) at each instant of ``t_s`` of the newest frame ``used`` (a mask) that has arrived (taken at
    frame_t_s, available delay_frames T later; :func:`lgcf.sampling.newest_age`)."""
    T = float(frame_t_s[1] - frame_t_s[0])
    return newest_age(t_s, frame_t_s[used], frame_t_s[used] + delay_frames * T)


def estimate_at(t_s: np.ndarray, frame_t_s: np.ndarray, z_m: np.ndarray, delay_frames: int,
                jerk_psd: float | None = None, noise_m: float = 0.01, p0_m: float = 0.0,
                est: EstimatorParams | None = None) -> np.ndarray:
    """Rover [p, v, a] of one axis predicted to each instant of ``t_s`` from the frames available then (n, 3).

    ``z_m`` are the vision positions (NaN: missed frame) taken at ``frame_t_s`` (uniform, period T), each
    available ``delay_frames`` T after it was taken; ``noise_m`` is their standard deviation; the rover
    starts at rest at ``p0_m``; ``est`` tunes the filter (defaults: :class:`EstimatorParams`). A given
    ``jerk_psd`` (m^2/s^5) is used as it is at this noise, instead of ``est``'s noise-scaled one.
    """
    est = est or EstimatorParams()
    t_s, frame_t_s = kernel_array("t_s", t_s, (None,)), kernel_array("frame_t_s", frame_t_s, (None,))
    if len(frame_t_s) < 2:
        raise LgcfError(f"frame_t_s: {len(frame_t_s)} frame times, must be 2 or more (they give the period)")
    z_m = kernel_array("z_m", z_m, frame_t_s.shape, "nan")
    if jerk_psd is not None:
        est = replace(est, jerk_psd=jerk_psd, jerk_psd_noise_m=max(noise_m, est.noise_floor_m))
    T = float(frame_t_s[1] - frame_t_s[0])
    states = filter_frames(np.asarray(z_m, dtype=float), T, noise_m, p0_m, est).states
    return predict_to(t_s, frame_t_s, states, delay_frames, p0_m)


def estimate_vision(t_s: np.ndarray, vision, start_m: tuple[float, float],
                    params: FacilityParams) -> RoverEstimate:
    """Both axes from a :class:`lgcf.sensors.vision.VisionStream` with ``params.sensors`` noise and
    ``params.estimator`` tuning; the rover starts at rest at ``start_m`` = (X0, Y0). The instants ``t_s``, the
    frame times and ``start_m`` must be finite and the frames one per frame time (NaN: missed), else an
    LgcfError (a ValueError)."""
    t_s, start_m = kernel_array("t_s", t_s, (None,)), kernel_array("start_m", start_m, (2,))
    frame_t = kernel_array("vision.t_s", vision.t_s, (None,))
    for name in ("x_m", "y_m"):
        kernel_array(f"vision.{name}", getattr(vision, name), frame_t.shape, "nan")
    state, rejected = np.empty((len(t_s), 2, 3)), np.zeros(2, dtype=np.int64)
    sigma, age = np.empty((len(t_s), 2)), np.empty((len(t_s), 2))
    noise, est = params.sensors.vision_noise_m, params.estimator
    q = jerk_psd_for(noise, est)[0]
    for axis, (z, p0) in enumerate(zip((vision.x_m, vision.y_m), start_m, strict=True)):
        z = np.asarray(z, dtype=float)
        frames = filter_frames(z, vision.period_s, noise, p0, est)
        state[:, axis] = predict_to(t_s, vision.t_s, frames.states, vision.delay_samples, p0)
        sigma[:, axis] = predict_sigma(t_s, vision.t_s, frames.covariance, vision.delay_samples, q,
                                       est.start_accel_sigma_mps2**2)
        age[:, axis] = frame_ages(t_s, vision.t_s, np.isfinite(z) & ~frames.rejected, vision.delay_samples)
        rejected[axis] = int(frames.rejected.sum())
    return RoverEstimate(state, rejected, sigma, age)


def vision_estimator(params: FacilityParams, start_m, table=None):
    """The vision estimator's (step kernel, parameters, state) from the nominal ``params`` (the vision's
    period and noise, the estimator's tuning) for a rover starting at rest at ``start_m`` (m)."""
    par = filter_parameters(params.sensors.vision_period_s, params.sensors.vision_noise_m, start_m, params.estimator)
    return vision_step, par, filter_state(par)


def frames_rejected(parameters: np.ndarray, state: np.ndarray) -> int:
    """The frames the vision estimator rejected as outliers, both axes."""
    size = axis_state_size(int(parameters[VP_WINDOW]))
    return int(state[VS_REJECTED] + state[size + VS_REJECTED])

