"""The vision intake of the controller unit: frames as packets arrive, frozen-frame detection, gating,
coasting and the held frame (Sec. 4.1), one frame slot at a time.

The camera takes frame j at j T (T the nominal ``sensors.vision_period_s``); its packet carries that
sampling time and the position per axis (NaN: no value). The intake keeps the packets that have arrived in
a queue of :data:`QUEUE_SLOTS` frame slots and decides slot j at the first position step t_k at which the
latency says it is due, floor(t_k / T) - d >= j, d the latency in frames the newest packet had (its arrival
less its sampling time; before any packet the nominal ``sensors.vision_delay_samples``): its frame is used if
its packet has arrived by then, else the slot is a dropout. A packet that arrives after
its slot was decided is discarded as late, one whose slot lies beyond the queue as an overflow; both are
counted (:data:`IS_LATE`, :data:`IS_OVERFLOW`), never undefined.

Per axis a decided frame is unusable when missing, bit-identical to the previous slot's frame (a frozen
camera: real frames always differ by their noise) or farther than ``outlier_gate_m`` from the constant-speed
prediction fitted to the last ``fit_frames`` accepted frames (an outlier; at most ``max_rejected`` in a row,
then the track is re-acquired, starting a new fit). An unusable frame is replaced by that prediction for up
to ``coast_limit_s`` after the last accepted one (coasting), then by the last accepted value: the held frame
the paper's controllers follow (before any usable frame, the rover's start). The decided slots, frozen
frames as missing, go on to the rover estimator (:mod:`lgcf.estimation.base`).
"""

from __future__ import annotations

import math

import numpy as np

from ..estimation.base import HD_AGE, HD_VALUE
from ..jit import kernel
from ..sampling import TIME_GRID_REL

QUEUE_SLOTS = 64  # frame slots the packet queue holds ahead of the newest decided one
SLOTS_PER_STEP = 8  # frame slots one position step may decide (at most Ts / T + 1 are due)
# configuration: nominal frame period T (s) and latency d (frames), gate (m), most rejected in a row, frames
# fitted, coasting limit (frames), the rover's start (m) per axis
IC_T, IC_DELAY, IC_GATE, IC_MAX_REJECTED, IC_FIT, IC_COAST, IC_START = range(7)
IC_N = IC_START + 2
# state: next slot to decide, late and overflowing packets, the latency d (frames), the queue (QUEUE_SLOTS rows
# of slot, x, y), then per axis AX_N numbers followed by the fit's ring (fit_frames slots, then their values)
IS_NEXT, IS_LATE, IS_OVERFLOW, IS_LATENCY, IS_QUEUE = range(5)
# per axis: the previous slot's raw frame, accepted frames in the ring, rejected in a row, the last accepted
# slot (-1: none) and its value, the held frame, the newest accepted frame's sampling time (s), outliers
AX_PREV, AX_COUNT, AX_RUN, AX_LAST, AX_LAST_VALUE, AX_HELD, AX_NEWEST, AX_REJECTED = range(8)
AX_N = 8
# a decided slot as the estimator takes it: sampling time (s), then the frame per axis (NaN: none)
SL_T, SL_X = range(2)
SL_N = 3
# a packet's columns: arrival time (s), stream, sampling time (s), then its values (a vision frame's X and Y)
PK_ARRIVAL, PK_STREAM, PK_SAMPLE, PK_VALUES = range(4)
PK_N = PK_VALUES + 2
STREAM_VISION = 0.0


def intake_config(params, start_m) -> np.ndarray:
    """The intake's configuration from the nominal ``params`` (sensors, supervisor) and the rover's start (m)."""
    s, sup = params.sensors, params.supervisor
    return np.array([s.vision_period_s, s.vision_delay_samples, sup.outlier_gate_m, sup.max_rejected,
                     sup.fit_frames, round(sup.coast_limit_s / s.vision_period_s), start_m[0], start_m[1]])


@kernel
def axis_offset(config, a):
    """Where axis a's part of the intake state starts."""
    return IS_QUEUE + 3 * QUEUE_SLOTS + a * (AX_N + 2 * int(config[IC_FIT]))


def intake_state(config: np.ndarray) -> np.ndarray:
    """The intake's state before the first packet: nothing queued, no frame accepted, the start held."""
    state = np.zeros(axis_offset(config, 2))
    state[IS_QUEUE:IS_QUEUE + 3 * QUEUE_SLOTS:3] = -1.0
    state[IS_LATENCY] = config[IC_DELAY]
    for a in range(2):
        o = axis_offset(config, a)
        state[o + AX_PREV] = np.nan
        state[o + AX_LAST] = -1.0
        state[o + AX_HELD] = config[IC_START + a]
    return state


@kernel
def queue_packets(config, state, packets):
    """Queue the vision packets among ``packets`` (rows of PK_* columns) by their frame slot; the latency
    becomes the newest packet's (a late one's too: the camera is later than thought; not an overflowing one's)."""
    T = config[IC_T]
    for i in range(packets.shape[0]):
        if packets[i, PK_STREAM] != STREAM_VISION:
            continue
        j = round(packets[i, PK_SAMPLE] / T)
        if j >= state[IS_NEXT] + QUEUE_SLOTS:
            state[IS_OVERFLOW] += 1.0
            continue
        state[IS_LATENCY] = max(0.0, round((packets[i, PK_ARRIVAL] - packets[i, PK_SAMPLE]) / T))
        if j < state[IS_NEXT]:
            state[IS_LATE] += 1.0
            continue
        q = IS_QUEUE + 3 * (j % QUEUE_SLOTS)
        state[q] = j
        state[q + 1] = packets[i, PK_VALUES]
        state[q + 2] = packets[i, PK_VALUES + 1]


@kernel
def cv_prediction(state, o, fit, j):
    """The constant-speed least-squares fit to the accepted frames in axis ring ``o`` at slot j (NaN with
    fewer than two)."""
    n = int(state[o + AX_COUNT])
    m = min(n, fit)
    if m < 2:
        return np.nan
    x_mean, y_mean = 0.0, 0.0
    for i in range(n - m, n):
        x_mean += state[o + AX_N + i % fit]
        y_mean += state[o + AX_N + fit + i % fit]
    x_mean, y_mean = x_mean / m, y_mean / m
    sxy, sxx = 0.0, 0.0
    for i in range(n - m, n):
        dx = state[o + AX_N + i % fit] - x_mean
        sxy += dx * (state[o + AX_N + fit + i % fit] - y_mean)
        sxx += dx * dx
    return y_mean + sxy / sxx * (j - x_mean)


@kernel
def gate_frame(config, state, o, j, t_s, value):
    """Decide axis ring ``o``'s frame of slot j (sampled at ``t_s``): gating and coasting of the module
    docstring; updates the held frame."""
    fit, coast = int(config[IC_FIT]), config[IC_COAST]
    raw = np.nan if value == state[o + AX_PREV] else value
    state[o + AX_PREV] = value
    predicted = cv_prediction(state, o, fit, j)
    has_fit = math.isfinite(predicted)
    missing = not math.isfinite(raw)
    outlier = (not missing and has_fit and state[o + AX_RUN] < config[IC_MAX_REJECTED]
               and abs(raw - predicted) > config[IC_GATE])
    if missing or outlier:
        if outlier:
            state[o + AX_REJECTED] += 1.0
            state[o + AX_RUN] += 1.0
        last = state[o + AX_LAST]
        if last >= 0.0:
            state[o + AX_HELD] = predicted if has_fit and j - last <= coast else state[o + AX_LAST_VALUE]
        return raw
    if state[o + AX_RUN] >= config[IC_MAX_REJECTED] or (state[o + AX_COUNT] > 0 and j - state[o + AX_LAST] > coast):
        state[o + AX_COUNT] = 0.0  # re-acquired after a rejection streak or a long gap: forget the old track
    n = int(state[o + AX_COUNT])
    state[o + AX_N + n % fit] = j
    state[o + AX_N + fit + n % fit] = raw
    state[o + AX_COUNT] = n + 1
    state[o + AX_RUN] = 0.0
    state[o + AX_LAST], state[o + AX_LAST_VALUE], state[o + AX_HELD] = j, raw, raw
    state[o + AX_NEWEST] = max(state[o + AX_NEWEST], t_s)
    return raw


@kernel
def intake_step(config, state, packets, t_s, slots, held):
    """Take the packets arrived since the last step, decide the frame slots due at t_s (s): their frames
    (frozen ones as missing) into ``slots`` (rows of SL_* columns); the held frame and the newest accepted
    frame's age per axis into ``held`` (rows of HD_* columns). Returns the number of slots decided."""
    queue_packets(config, state, packets)
    T = config[IC_T]
    due = math.floor(t_s / T + TIME_GRID_REL) - state[IS_LATENCY]
    n = 0
    while state[IS_NEXT] <= due and n < slots.shape[0]:
        j = state[IS_NEXT]
        q = IS_QUEUE + 3 * (int(j) % QUEUE_SLOTS)
        arrived = state[q] == j
        slots[n, SL_T] = j * T
        for a in range(2):
            value = state[q + 1 + a] if arrived else np.nan
            slots[n, SL_X + a] = gate_frame(config, state, axis_offset(config, a), j, j * T, value)
        state[q] = -1.0
        state[IS_NEXT] = j + 1.0
        n += 1
    for a in range(2):
        o = axis_offset(config, a)
        held[a, HD_VALUE] = state[o + AX_HELD]
        held[a, HD_AGE] = t_s - state[o + AX_NEWEST]
    return n


def arrived(packets: np.ndarray, t_s, Ts: float) -> np.ndarray:
    """How many of ``packets`` (sorted by arrival) have arrived by each instant of ``t_s`` (s), up to the time
    grid's rounding of a position period Ts: :func:`lgcf.sim.loop.deliver`'s rule, for whole arrays."""
    return np.searchsorted(packets[:, PK_ARRIVAL], np.asarray(t_s) + TIME_GRID_REL * Ts, side="right")


def run_intake(params, start_m, packets: np.ndarray, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The intake of the nominal ``params`` alone over the increasing instants ``t_s`` (s), fed ``packets``
    (sorted by arrival) as they arrive: the held frame (n, 2) (m), the newest accepted frame's age (n, 2) (s)
    and the outliers rejected per axis."""
    config = intake_config(params, start_m)
    state = intake_state(config)
    slots, held = np.zeros((SLOTS_PER_STEP, SL_N)), np.zeros((2, 2))
    values, ages = np.empty((len(t_s), 2)), np.empty((len(t_s), 2))
    bounds = np.concatenate([[0], arrived(packets, t_s, params.position_loop.Ts)])
    for k, t in enumerate(t_s):
        intake_step(config, state, np.ascontiguousarray(packets[bounds[k]:bounds[k + 1]]), float(t), slots, held)
        values[k], ages[k] = held[:, HD_VALUE], held[:, HD_AGE]
    return values, ages, np.array([state[axis_offset(config, a) + AX_REJECTED] for a in range(2)])


def drop_frozen(z: np.ndarray) -> np.ndarray:
    """Frames with every frame bit-identical to its predecessor (a frozen camera) set to NaN (missing), as
    :func:`gate_frame` decides them: for the fusion estimate computed before the loop."""
    z = np.array(z, dtype=float)
    frozen = np.zeros(len(z), dtype=bool)
    frozen[1:] = z[1:] == z[:-1]
    z[frozen] = np.nan
    return z
