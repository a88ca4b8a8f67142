"""Samples on a time grid: how many a duration holds and which one a time falls in, with the one tolerance
for times that are multiples of a period only up to rounding (0.15 s / 0.05 s = 2.9999999999999996)."""

from __future__ import annotations

import math

import numpy as np

# a time within this fraction of a period of a grid instant counts as on it
TIME_GRID_REL = 1e-9


def samples_in(duration_s: float, period_s: float) -> int:
    """The number of samples at 0, T, 2T, ... up to and including ``duration_s`` (s) on a period ``period_s`` (s)."""
    return math.floor(duration_s / period_s + TIME_GRID_REL) + 1


def sample_index(t_s, period_s: float) -> np.ndarray:
    """The index of the newest grid instant at or before each time ``t_s`` (s), as int64."""
    return np.floor(np.asarray(t_s) / period_s + TIME_GRID_REL).astype(np.int64)


def first_index_at_or_after(t_s: float, period_s: float) -> int:
    """The index of the first grid instant at or after ``t_s`` (s)."""
    return int(np.ceil(t_s / period_s - TIME_GRID_REL))


def newest_age(t_s: np.ndarray, sample_t_s: np.ndarray, known_t_s: np.ndarray) -> np.ndarray:
    """The age (s) at each instant of ``t_s`` of the newest sample known by then: sample j, taken at
    ``sample_t_s[j]``, is known from ``known_t_s[j]`` on (its arrival, or the instant it was accepted), up to
    the grid's rounding. Before any sample is known the age counts from t = 0 (the run's start)."""
    t = np.asarray(t_s, dtype=float)
    order = np.argsort(known_t_s, kind="stable")
    known = np.asarray(known_t_s, dtype=float)[order]
    newest = np.concatenate([[0.0], np.maximum.accumulate(np.asarray(sample_t_s, dtype=float)[order])])
    tol = TIME_GRID_REL * (t[1] - t[0] if len(t) > 1 else 1.0)
    return t - newest[np.searchsorted(known, t + tol, side="right")]  # index 0: none known yet
