"""The one interface every rover estimator of the controller unit implements, and the two that estimate
nothing: the held frame (the paper's controllers, Sec. 4.1) and a table of references given in advance.

An estimator runs both axes at the position-loop rate. Each step t_k it gets the packets that arrived since
the last step (rows of :mod:`lgcf.controller.intake`'s PK_* columns), the vision's frame slots the intake
decided then (frozen frames as missing) and the held frame with its age; it writes the reference rows
[position (m), speed (m/s), acceleration (m/s^2)] per axis, per stream it watches and axis the age (s) of the
newest sample it used (NaN: not watched) and per axis its position's standard deviation (m; NaN: none), what
the supervisor's rover watchdog reads (:mod:`lgcf.safety.watchdog`). Like a position controller it is a
step kernel of one signature, :data:`ESTIMATOR_SIGNATURE`, with a ``parameters`` and a ``state`` array::

    step(parameters, state, packets, slots, n_slots, t_s, held, reference, age_s, sigma_m)

What an estimator is, is its record (:class:`EstimatorSpec`) in :mod:`.registry`; the controller unit takes it
by name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import types

from ..jit import kernel

_F1, _F2 = types.Array(types.float64, 1, "C"), types.Array(types.float64, 2, "C")
ESTIMATOR_SIGNATURE = types.none(_F1, _F1, _F2, _F2, types.int64, types.float64, _F2, _F2, _F2, _F1)
ESTIMATOR_KERNEL_TYPE = types.FunctionType(ESTIMATOR_SIGNATURE)
HD_VALUE, HD_AGE = range(2)  # the held frame's columns: its value (m), the newest accepted frame's age (s)


@dataclass(frozen=True)
class EstimatorSpec:
    """A registered estimator: ``name``; ``build(params, start_m, table)`` returns its (step kernel, parameters,
    initial state) from the nominal ``params``, the rover's start (m) and, for the table, its rows;
    ``rejected(parameters, state)`` the vision frames it rejected as outliers (None: it gates none itself)."""

    name: str
    build: Callable
    rejected: Callable | None = None


@kernel
def hold_step(parameters, state, packets, slots, n_slots, t_s, held, reference, age_s, sigma_m):
    """The held frame as the reference (zero speed and acceleration), the vision watched by its newest
    accepted frame, no covariance."""
    for a in range(2):
        reference[a, 0] = held[a, HD_VALUE]
        reference[a, 1] = 0.0
        reference[a, 2] = 0.0
        age_s[0, a] = held[a, HD_AGE]
        sigma_m[a] = np.nan


# a table's parameters: its streams, then per step TB_ROW numbers: reference (2 x 3), sigma (2), ages (streams x 2)
TB_STREAMS = 0
TB_ROW_FIXED = 8


@kernel
def table_step(parameters, state, packets, slots, n_slots, t_s, held, reference, age_s, sigma_m):
    """Row state[0] of the table in ``parameters`` (then the next): a reference computed before the run."""
    n_streams = int(parameters[TB_STREAMS])
    width = TB_ROW_FIXED + 2 * n_streams
    o = 1 + int(state[0]) * width
    for a in range(2):
        for i in range(3):
            reference[a, i] = parameters[o + 3 * a + i]
        sigma_m[a] = parameters[o + 6 + a]
        for s in range(n_streams):
            age_s[s, a] = parameters[o + TB_ROW_FIXED + 2 * s + a]
    state[0] += 1.0


def table_parameters(reference: np.ndarray, sigma_m: np.ndarray, age_s: np.ndarray) -> np.ndarray:
    """The table estimator's parameters from per-step references (n, 2, 3), deviations (n, 2) and ages
    (n, n_streams, 2)."""
    n, n_streams = reference.shape[0], age_s.shape[1]
    rows = np.concatenate([reference.reshape(n, 6), sigma_m, age_s.reshape(n, 2 * n_streams)], axis=1)
    return np.concatenate([[n_streams], rows.ravel()])

