"""The compiled Kalman filter of the fusion estimator, one axis (its model, latency handling and exclusions:
:mod:`lgcf.estimation.fusion`): the prediction and update of the state s = [p, v, a, b_angle, b_accel, b_speed,
y, y'], the committed filter's pass over the samples that can no longer change, and the replay of the newest
ones up to each control instant.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel

N_STATE = 8
EPS_S = 1e-9  # two instants closer than this (s) are one


@kernel
def _predict(s, P, dt, q, qb, mode):
    """s, P over dt: constant-acceleration block with jerk PSD q, biases as random walks of PSDs qb (3,),
    the cable mode [y, y'] driven by a (held over dt; ``mode`` = [omega, zeta] of the cable's first mode)."""
    if dt <= 0.0:
        return
    w, z = mode[0], mode[1]
    wd = w * math.sqrt(1.0 - z * z)
    e, c, sn = math.exp(-z * w * dt), math.cos(wd * dt), math.sin(wd * dt)
    f11, f12 = e * (c + z * w / wd * sn), e * sn / wd
    f21, f22 = -e * w * w / wd * sn, e * (c - z * w / wd * sn)
    g1, g2 = 1.0 - f11, -f21
    h2 = dt * dt / 2
    y = f11 * s[6] + f12 * s[7] + g1 * s[2]
    s[7] = f21 * s[6] + f22 * s[7] + g2 * s[2]
    s[6] = y
    s[0] += dt * s[1] + h2 * s[2]
    s[1] += dt * s[2]
    for j in range(N_STATE):  # rows: F P
        y = f11 * P[6, j] + f12 * P[7, j] + g1 * P[2, j]
        P[7, j] = f21 * P[6, j] + f22 * P[7, j] + g2 * P[2, j]
        P[6, j] = y
        P[0, j] += dt * P[1, j] + h2 * P[2, j]
        P[1, j] += dt * P[2, j]
    for i in range(N_STATE):  # columns: (F P) F'
        y = f11 * P[i, 6] + f12 * P[i, 7] + g1 * P[i, 2]
        P[i, 7] = f21 * P[i, 6] + f22 * P[i, 7] + g2 * P[i, 2]
        P[i, 6] = y
        P[i, 0] += dt * P[i, 1] + h2 * P[i, 2]
        P[i, 1] += dt * P[i, 2]
    P[0, 0] += q * dt**5 / 20
    P[0, 1] += q * dt**4 / 8
    P[1, 0] += q * dt**4 / 8
    P[0, 2] += q * dt**3 / 6
    P[2, 0] += q * dt**3 / 6
    P[1, 1] += q * dt**3 / 3
    P[1, 2] += q * dt**2 / 2
    P[2, 1] += q * dt**2 / 2
    P[2, 2] += q * dt
    for b in range(3):
        P[3 + b, 3 + b] += qb[b] * dt


@kernel
def _innovation(s, P, h, z, R):
    """(r, S) of a scalar measurement z = h s + n, var(n) = R."""
    r = z
    for i in range(N_STATE):
        r -= h[i] * s[i]
    S = R
    for i in range(N_STATE):
        if h[i] != 0.0:
            for j in range(N_STATE):
                S += h[i] * P[i, j] * h[j]
    return r, S


@kernel
def _update(s, P, h, r, S):
    """Kalman update with innovation r of variance S."""
    Ph = np.zeros(N_STATE)
    for j in range(N_STATE):
        if h[j] != 0.0:
            for i in range(N_STATE):
                Ph[i] += P[i, j] * h[j]
    K = Ph / S
    for i in range(N_STATE):
        s[i] += K[i] * r
    for i in range(N_STATE):
        for j in range(N_STATE):
            P[i, j] -= K[i] * Ph[j]


@kernel(inline="always")
def _commit(tk, ic, tc, s, P, mt, marr, mch, mz, mraw, H, R, sensor_of, stuck, position, active, q, qb, mode, max_age,
            gate, reject_n, stuck_n, gate_var, excluded_t, reason, counts, used, streak, last_raw):
    """The committed filter (s, P at ``tc``) through the samples sampled ``max_age`` or more before ``tk``,
    from sample ``ic`` on: the updates (each sample it updates with marked in ``used``), the rejections and the
    exclusions of :func:`fusion_kernel` (``streak``: per channel the rejections in a row and the repeated raw
    readings; 30 arguments are as many as numba inlines). Returns (ic, tc, restart): the next sample, the
    filter's time and whether it made a decision the replay did not."""
    m, n_sensors = len(mt), len(active)
    restart = False
    while ic < m and mt[ic] <= tk - max_age + EPS_S:
        ch = mch[ic]
        sen = sensor_of[ch]
        j = ic
        ic += 1
        if not active[sen] or not np.isfinite(mz[j]):
            continue
        if marr[j] - mt[j] > max_age + EPS_S:
            counts[sen, 2 if np.isfinite(marr[j]) else 3] += 1
            continue
        if stuck[ch]:
            streak[1, ch] = streak[1, ch] + 1 if mraw[j] == last_raw[ch] else 0
            last_raw[ch] = mraw[j]
            if streak[1, ch] >= stuck_n - 1:
                active[sen] = False
                excluded_t[sen], reason[sen] = marr[j], 2
                restart = True
                continue
        _predict(s, P, mt[j] - tc, q, qb, mode)
        tc = mt[j]
        r, S = _innovation(s, P, H[ch], mz[j], R[ch])
        if r * r > gate * gate * (S + gate_var[ch]):
            streak[0, ch] += 1
            counts[sen, 1] += 1
            if streak[0, ch] < reject_n[ch]:
                continue
            other = False
            for o in range(n_sensors):
                other = other or (o != sen and position[o] and active[o])
            restart = True
            if position[sen] and not other:  # the only position sensor: the rover is not where predicted
                P[0, 0] += r * r
                S += r * r
            else:
                active[sen] = False
                excluded_t[sen], reason[sen] = marr[j], 1
                continue
        streak[0, ch] = 0
        counts[sen, 0] += 1
        used[j] = True
        _update(s, P, H[ch], r, S)
    return ic, tc, restart


@kernel(inline="always")
def _replay(tk, t_prev, ic, ic_old, jc, base, top, restart, s, P, tc, mt, marr, mch, mz, H, R, sensor_of, active,
            q, qb, mode, max_age, gate, gate_var, ck_j, ck_s, ck_P):
    """The replay of :func:`fusion_kernel` at ``tk``: its chain of checkpoints ``ck_*`` (entries [base, top),
    samples before ``jc`` scanned) rewound before a sample that has arrived since ``t_prev`` or restarted from
    the committed filter (s, P at ``tc``, next sample ``ic``, ``ic_old`` at the last instant), extended by the
    samples arrived by ``tk`` and predicted to it. Returns (state, covariance, base, top, jc)."""
    m, capacity = len(mt), len(ck_j)
    for j in range(ic_old, jc):  # a sample scanned before that has arrived since: restart before it
        if (marr[j] > t_prev and marr[j] <= tk + EPS_S and marr[j] - mt[j] <= max_age + EPS_S and np.isfinite(mz[j])
                and active[sensor_of[mch[j]]]):
            if j < ic:
                restart = True
            while base < top and ck_j[(top - 1) % capacity] >= j:
                top -= 1
            jc = j
            break
    if restart or jc < ic:
        base, top, jc = 0, 0, ic
    while base < top and ck_j[base % capacity] < ic:  # entries the committed filter has passed
        base += 1
    if base < top:
        e = (top - 1) % capacity
        st, Pt, tt = ck_s[e].copy(), ck_P[e].copy(), mt[ck_j[e]]
    else:
        st, Pt, tt = s.copy(), P.copy(), tc
    while jc < m and mt[jc] <= tk + EPS_S:
        j = jc
        jc += 1
        sen = sensor_of[mch[j]]
        if not active[sen] or not np.isfinite(mz[j]) or marr[j] > tk + EPS_S:
            continue
        _predict(st, Pt, mt[j] - tt, q, qb, mode)
        tt = mt[j]
        r, S = _innovation(st, Pt, H[mch[j]], mz[j], R[mch[j]])
        if r * r <= gate * gate * (S + gate_var[mch[j]]):
            _update(st, Pt, H[mch[j]], r, S)
        e = top % capacity
        ck_j[e] = j
        ck_s[e, :] = st
        ck_P[e, :, :] = Pt
        top += 1
    _predict(st, Pt, tk - tt, q, qb, mode)
    return st, Pt, base, top, jc


@kernel
def fusion_kernel(t_ctrl, mt, marr, mch, mz, mraw, H, R, sensor_of, stuck, position, use, s0, P0, q, qb, mode,
                  max_age, gate, reject_n, stuck_n, replay, gate_var, capacity):
    """The filter of :mod:`lgcf.estimation.fusion` for one axis. Samples (sorted by sampling time ``mt``) arrive at
    ``marr``, on channel ``mch`` (H[ch] s + noise of variance R[ch]) of sensor ``sensor_of[ch]``, value ``mz``
    (NaN: none), raw reading ``mraw`` (compared where ``stuck[ch]``); ``position`` the position sensors,
    ``use`` the sensors on; ``gate_var`` the variance each channel's gate admits beyond the innovation's (the
    telemetry acceleration may jump by the rover's largest change). Returns the
    state [p, v, a] at the control instants (n, 3) and its variances (n, 3) (with ``replay`` False: the
    committed filter's), the committed filter's predicted to them (n, 3) and its variances (n, 3), per sensor
    the time of exclusion (inf: none) and the reason (1 rejected, 2 stuck), per sensor the samples used,
    rejected, discarded as too old and lost (3, 4), and per sample whether the committed filter used it (m,).

    The replay is kept between control instants as a chain of checkpoints (the state after each replayed
    sample, at most ``capacity`` of them): a sample arriving out of sequence restarts it from the checkpoint
    before that sample, a decision of the committed filter (an exclusion, a re-acquisition) from the committed
    state; every other instant only extends it. The arithmetic is the same as replaying from the committed
    state at every instant."""
    n, n_sensors, n_channels = len(t_ctrl), len(use), len(R)
    ck_j = np.zeros(capacity, dtype=np.int64)  # checkpoint ring: sample index, state, covariance
    ck_s, ck_P = np.zeros((capacity, N_STATE)), np.zeros((capacity, N_STATE, N_STATE))
    base, top, jc = 0, 0, 0  # chain entries [base, top); samples before jc scanned
    t_prev = -np.inf
    out, var, cout, cvar = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    s, P = s0.copy(), P0.copy()
    tc = 0.0
    active = use.copy()
    excluded_t = np.full(n_sensors, np.inf)
    reason = np.zeros(n_sensors, dtype=np.int64)
    counts = np.zeros((n_sensors, 4), dtype=np.int64)
    used = np.zeros(len(mt), dtype=np.bool_)
    streak = np.zeros((2, n_channels), dtype=np.int64)  # per channel: rejections in a row, repeated raw readings
    last_raw = np.full(n_channels, np.nan)
    ic = 0
    for k in range(n):
        tk = t_ctrl[k]
        ic_old = ic
        ic, tc, restart = _commit(tk, ic, tc, s, P, mt, marr, mch, mz, mraw, H, R, sensor_of, stuck, position, active,
                                  q, qb, mode, max_age, gate, reject_n, stuck_n, gate_var, excluded_t, reason, counts,
                                  used, streak, last_raw)
        st, Pt = s.copy(), P.copy()
        _predict(st, Pt, tk - tc, q, qb, mode)
        for i in range(3):
            cout[k, i] = st[i]
            cvar[k, i] = Pt[i, i]
        if not replay:
            continue
        st, Pt, base, top, jc = _replay(tk, t_prev, ic, ic_old, jc, base, top, restart, s, P, tc, mt, marr, mch, mz, H,
                                        R, sensor_of, active, q, qb, mode, max_age, gate, gate_var, ck_j, ck_s, ck_P)
        t_prev = tk
        for i in range(3):
            out[k, i] = st[i]
            var[k, i] = Pt[i, i]
    if not replay:
        out, var = cout, cvar
    return out, var, cout, cvar, excluded_t, reason, counts, used
