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
