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

Either trips the supervisor's controlled stop with a ``trip`` event saying which and when. The tests are
the kernel :func:`watch_step` on one step's ages and deviations; :func:`first_trip` runs it over a run's
arrays (the estimate is computed before the loop, :func:`lgcf.sim.api.reference`), and the supervisor trips
at that step (:func:`lgcf.safety.supervisor.supervise`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..choices import SENSORS
from ..jit import kernel

# the limits vector of watch_step: the position standard deviation's limit (m), then each stream's age limit (s)
WL_SIGMA = 0
WL_STALE = 1


class StreamWatch(NamedTuple):
    """What the watchdog reads of a run's rover estimate at each position step: ``streams`` the rover sensors
    in use; ``age_s`` (n, n_streams, 2) per stream and axis the age (s) of its newest accepted sample (NaN: not
    watched, e.g. excluded); ``sigma_m`` (n, 2) per axis the estimate's position standard deviation (m; NaN:
    no covariance, the held reference)."""

    streams: tuple
    age_s: np.ndarray
    sigma_m: np.ndarray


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
def first_trip(age_s, sigma_m, limits):
    """The first step k at which :func:`watch_step` trips over a run's arrays ((n, n_streams, 2), (n, 2)):
    (k, what, axis, value), k = -1 if it never does."""
    for k in range(age_s.shape[0]):
        what, axis, value = watch_step(age_s[k], sigma_m[k], limits)
        if what >= 0:
            return k, what, axis, value
    return -1, -1, -1, 0.0


def scheduled_trip(watch: StreamWatch | None, params) -> tuple:
    """(step, stream, axis, value, limit, newest) of the watchdog's first trip over ``watch`` (step -1: none;
    stream the index in :data:`lgcf.choices.SENSORS`, -1 for the estimate's uncertainty; newest the age (s)
    of the axis's newest accepted sample of any stream then, NaN if none is watched)."""
    if watch is None:
        return -1, -1, -1, 0.0, 0.0, np.nan
    limits = watch_limits(params, watch.streams)
    k, what, axis, value = first_trip(np.ascontiguousarray(watch.age_s, dtype=float),
                                      np.ascontiguousarray(watch.sigma_m, dtype=float), limits)
    if k < 0:
        return -1, -1, -1, 0.0, 0.0, np.nan
    ages = watch.age_s[k, :, axis]
    newest = float(np.min(ages[np.isfinite(ages)])) if np.isfinite(ages).any() else np.nan
    if what == len(watch.streams):
        return k, -1, axis, value, limits[WL_SIGMA], newest
    return k, SENSORS.index(watch.streams[what]), axis, value, limits[WL_STALE + what], newest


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
