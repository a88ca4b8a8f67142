"""The rover watchdog: the supervisor notices that it has lost its view of the rover.

The tracking error the supervisor watches (:func:`lgcf.safety.supervisor.supervise`) is measured against the
rover estimate, so it cannot see a rover the sensors have lost: without frames the estimate dead-reckons
and the held reference freezes while the rover drives on. Two tests, each at every position step t_k, on
what the estimate rests on:

* a stale stream: the newest sample of a rover sensor in use that its estimator accepted is older than the
  sensor's ``supervisor.<sensor>_stale_s`` (the age of the newest accepted sample at t_k, counted from the
  run's start before any; a sensor the fusion has excluded is no longer watched: the estimate goes on
  without it);
* an estimate too uncertain: the estimate's own predicted position standard deviation (the rover estimator's
  or the fusion filter's covariance, :mod:`lgcf.estimation`) beyond ``supervisor.estimate_sigma_limit_m``,
  which bounds how long dead reckoning may carry the estimate (the held reference of the paper's controllers
  has no covariance: only its stream is watched).

Either trips the supervisor's controlled stop with a ``trip`` event saying which and when. The test is the
kernel :func:`watch_step` on one step's ages and deviations, which the controller unit runs every step on
what its estimator reports (:mod:`lgcf.controller.unit`), and the supervisor trips at that step
(:func:`lgcf.safety.supervisor.trip_watch`).
"""

from __future__ import annotations

import numpy as np

from ..choices import SENSORS
from ..jit import kernel

# the limits vector of watch_step: the position standard deviation's limit (m), then each stream's age limit (s)
WL_SIGMA = 0
WL_STALE = 1


def stale_field(sensor: str) -> str:
    """The supervisor field of a rover sensor's staleness limit (``cable-angle`` -> ``cable_angle_stale_s``)."""
    return f"{sensor.replace('-', '_')}_stale_s"


def watch_limits(params, streams: tuple) -> np.ndarray:
    """The limits vector of :func:`watch_step` (WL_*) from ``params.supervisor``; a stream without a staleness
    limit of its own (a sensor registered beyond the built-in ones) is not watched (inf)."""
    s = params.supervisor
    return np.array([s.estimate_sigma_limit_m, *(getattr(s, stale_field(n), np.inf) for n in streams)])


@kernel
def watch_step(age_s, sigma_m, limits):
    """One position step's test: ``age_s`` (n_streams, 2) s, ``sigma_m`` (2,) m. Returns (what, axis, value):
    what = -1 all well, s < n_streams stream s stale (value its age, s), n_streams the estimate too uncertain
    (value its standard deviation, m); the first stream, then axis, beyond its limit is named."""
    n_streams = age_s.shape[0]
    for s in range(n_streams):
        for a in range(age_s.shape[1]):
            if age_s[s, a] > limits[WL_STALE + s]:
                return s, a, age_s[s, a]
    for a in range(sigma_m.shape[0]):
        if sigma_m[a] > limits[WL_SIGMA]:
            return n_streams, a, sigma_m[a]
    return -1, -1, 0.0


@kernel
def newest_accepted_age(age_s, axis):
    """The age (s) of axis ``axis``'s newest accepted sample of any stream in ``age_s`` (NaN: none watched)."""
    newest = np.nan
    for s in range(age_s.shape[0]):
        if np.isfinite(age_s[s, axis]) and not age_s[s, axis] >= newest:
            newest = age_s[s, axis]
    return newest


def watch_reason(stream: int, value: float, limit: float, newest_s: float, t_s: float) -> str:
    """The text of a watchdog trip at ``t_s`` (s): the stale stream (index in SENSORS, its age ``value`` in s)
    or, for stream -1, the estimate's standard deviation ``value`` (m), dead-reckoned since its newest accepted
    sample of any stream ``newest_s`` old (s; NaN: none watched); with the limit it passed."""
    if stream < 0:
        since = f", dead-reckoned since {t_s - newest_s:.3f} s" if np.isfinite(newest_s) else ""
        return (f"rover estimate too uncertain: position standard deviation {value:.3f} m "
                f"(supervisor.estimate_sigma_limit_m = {limit:g} m){since}")
    name = SENSORS[stream]
    return (f"{name} stale: its newest accepted sample is {value:.3f} s old, taken at {t_s - value:.3f} s "
            f"(supervisor.{stale_field(name)} = {limit:g} s)")
