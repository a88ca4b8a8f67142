"""Safety supervisor: vision gating, loss-of-tracking detection and the controlled stop.

* Vision gating and coasting: the controller unit's intake (:mod:`lgcf.controller.intake`).
* Loss of tracking (:func:`supervise`, every position step): the tracking error e = X_u - reference of an
  axis beyond ``tracking_error_limit_m``, or its rate beyond ``error_rate_limit_mps`` over two consecutive
  windows of ``rate_window_s`` while |e| exceeds a quarter of the limit, trips the supervisor.
* Lost rover (:mod:`.watchdog`): a rover sensor's stream gone stale or the rover estimate too uncertain trips
  the supervisor (:func:`trip_watch`) at the step the watchdog names.
* Bridge skew (:func:`supervise_skew`, every position step with the planar bridge): the skew x_left -
  x_right the two scales measure beyond ``skew_warning_m`` is a time-stamped warning (once), beyond
  ``skew_stop_m`` it trips the supervisor; a lost scale trips it too (the skew then rests on the lost
  truck's encoder odometry, which drifts with its wheels' true diameter: good for a stop, not for a run).
* Controlled stop (:func:`stop_speed`): once tripped, every axis ramps its speed command to zero at
  ``stop_accel_mps2`` (within the axis's limits) and then holds it; the command limiter's braking bound keeps
  the field limits on the way. The trip and the standstill are time-stamped in the run's events.
"""

from __future__ import annotations

import numpy as np

from ..events import Event, EventKind
from ..jit import kernel
from ..params import AXES, drive_accel_limit_mps2
from .watchdog import watch_reason

MODE_TRACK, MODE_STOPPING, MODE_HOLD = 0.0, 1.0, 2.0
REASON_ERROR, REASON_RATE, REASON_SKEW, REASON_SCALE, REASON_WATCH = 1.0, 2.0, 3.0, 4.0, 5.0
REASONS = {REASON_ERROR: "tracking error beyond its limit", REASON_RATE: "tracking-error rate beyond its limit",
           REASON_SKEW: "bridge skew beyond its limit", REASON_SCALE: "a bridge scale lost"}
# supervisor state: mode, trip step, reason, axis, standstill step, first skew-warning step, a watchdog trip's
# stream (index in lgcf.choices.SENSORS; -1: the estimate's uncertainty), value, limit and newest sample's age
# (:func:`.watchdog.scheduled_trip`), then per axis a ring of 2 windows of errors
SV_MODE, SV_TRIP, SV_REASON, SV_AXIS, SV_STILL, SV_WARN, SV_STREAM, SV_VALUE, SV_LIMIT, SV_NEWEST = range(10)
SV_N = 10
# supervisor limits: enabled, error limit (m), rate limit (m/s), window (steps), position period Ts (s), skew
# warning and stop limits (m)
SP_ON, SP_ELIM, SP_RLIM, SP_WIN, SP_TS, SP_SKEW_WARN, SP_SKEW_STOP = range(7)


def supervisor_state(n_axes: int, window_steps: int) -> np.ndarray:
    """Fresh supervisor state (tracking, nothing recorded)."""
    state = np.zeros(SV_N + n_axes * 2 * window_steps)
    state[SV_TRIP] = state[SV_STILL] = state[SV_WARN] = -1.0
    return state


@kernel
def supervise(k, state, limits, errors):
    """Update the supervisor at position step k with the axes' tracking errors (m); returns its mode.

    The rate test needs |e| to grow over two consecutive windows: a
    runaway does; a single step of the reference (a frame after a frozen camera) does not, nor does the
    recovery after it.
    """
    if limits[SP_ON] == 0.0 or state[SV_MODE] != MODE_TRACK:
        return state[SV_MODE]
    win = int(limits[SP_WIN])
    span = win * limits[SP_TS]
    for a in range(errors.shape[0]):
        ring = SV_N + a * 2 * win
        e_win = state[ring + (k - win) % (2 * win)]
        e_2win = state[ring + k % (2 * win)]
        state[ring + k % (2 * win)] = errors[a]
        reason = 0.0
        if abs(errors[a]) > limits[SP_ELIM]:
            reason = REASON_ERROR
        elif k >= 2 * win and abs(errors[a]) > 0.25 * limits[SP_ELIM]:
            r1, r2 = (errors[a] - e_win) / span, (e_win - e_2win) / span
            if r1 * r2 > 0.0 and r1 * errors[a] > 0.0 and min(abs(r1), abs(r2)) > limits[SP_RLIM]:
                reason = REASON_RATE
        if reason != 0.0:
            state[SV_MODE] = MODE_STOPPING
            state[SV_TRIP] = k
            state[SV_REASON] = reason
            state[SV_AXIS] = a
            return state[SV_MODE]
    return state[SV_MODE]


@kernel
def trip_watch(k, state, limits, stream, axis, value, limit, newest_s):
    """Trip at position step k on the rover watchdog's finding (:mod:`.watchdog`): ``stream`` the stale stream's
    index in :data:`lgcf.choices.SENSORS` (-1: the estimate too uncertain), its ``axis``, ``value`` and
    ``limit``, and the age (s) of the axis's newest accepted sample of any stream (NaN: none watched): from
    then on the errors are measured against a rover the sensors have lost."""
    if limits[SP_ON] == 0.0 or state[SV_MODE] != MODE_TRACK:
        return
    state[SV_MODE] = MODE_STOPPING
    state[SV_TRIP] = k
    state[SV_REASON] = REASON_WATCH
    state[SV_AXIS] = axis
    state[SV_STREAM] = stream
    state[SV_VALUE] = value
    state[SV_LIMIT] = limit
    state[SV_NEWEST] = newest_s


@kernel
def supervise_skew(k, state, limits, skew_m, scales_ok):
    """Check the measured bridge skew (m) at position step k: a warning past SP_SKEW_WARN (recorded once), a
    trip past SP_SKEW_STOP or when a scale is lost (not ``scales_ok``); returns the mode."""
    if limits[SP_ON] == 0.0 or state[SV_MODE] != MODE_TRACK:
        return state[SV_MODE]
    if state[SV_WARN] < 0.0 and abs(skew_m) > limits[SP_SKEW_WARN]:
        state[SV_WARN] = k
    reason = 0.0 if scales_ok else REASON_SCALE
    if abs(skew_m) > limits[SP_SKEW_STOP]:
        reason = REASON_SKEW
    if reason != 0.0:
        state[SV_MODE] = MODE_STOPPING
        state[SV_TRIP] = k
        state[SV_REASON] = reason
        state[SV_AXIS] = 0.0
    return state[SV_MODE]


@kernel
def stop_speed(v_prev, a_stop, Ts):
    """Speed command one step closer to standstill at deceleration a_stop (m/s^2)."""
    step = a_stop * Ts
    if v_prev > step:
        return v_prev - step
    if v_prev < -step:
        return v_prev + step
    return 0.0


@kernel
def note_standstill(k, state, v_cmd):
    """Switch from stopping to holding once every axis's command is zero; record the step."""
    if state[SV_MODE] == MODE_STOPPING:
        for a in range(v_cmd.shape[0]):
            if v_cmd[a] != 0.0:
                return
        state[SV_MODE] = MODE_HOLD
        state[SV_STILL] = k


def supervisor_limits(params, Ts: float) -> np.ndarray:
    """The limits vector of :func:`supervise` from ``params.supervisor``."""
    s = params.supervisor
    win = max(1, round(s.rate_window_s / Ts))
    return np.array([float(s.enabled), s.tracking_error_limit_m, s.error_rate_limit_mps, win, Ts, s.skew_warning_m,
                     s.skew_stop_m])


def supervisor_events(state: np.ndarray, Ts: float, axes) -> list[Event]:
    """The skew warning, trip and standstill of a run as time-stamped events."""
    events = []
    if state[SV_WARN] >= 0:
        events.append(Event(state[SV_WARN] * Ts, EventKind.SKEW_WARNING))
    if state[SV_TRIP] >= 0:
        t_s = state[SV_TRIP] * Ts
        reason = (watch_reason(int(state[SV_STREAM]), state[SV_VALUE], state[SV_LIMIT], state[SV_NEWEST], t_s)
                  if state[SV_REASON] == REASON_WATCH else REASONS[float(state[SV_REASON])])
        events.append(Event(t_s, EventKind.TRIP, axis=axes[int(state[SV_AXIS])], reason=reason))
    if state[SV_STILL] >= 0:
        events.append(Event(state[SV_STILL] * Ts, EventKind.STANDSTILL))
    return events


def stop_decelerations(params) -> np.ndarray:
    """Controlled-stop deceleration of each axis (m/s^2): within its limit and what its drives deliver (the
    nominal parameters: the supervisor is on the controller side)."""
    f, g = params.supervisor.stop_accel_fraction, params.gravity_mps2
    return np.array([min(params.axis(n).accel_limit_mps2, f * drive_accel_limit_mps2(params.axis(n), params.drive, g))
                     for n in AXES])


def new_supervisor(params, Ts: float, n_axes: int):
    """(limits, fresh state, stop decelerations in m/s^2) of a run's supervisor."""
    limits = supervisor_limits(params, Ts)
    return limits, supervisor_state(n_axes, int(limits[SP_WIN])), stop_decelerations(params)
