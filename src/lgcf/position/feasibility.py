"""The safe law of the optimisation-based controllers, one piece of code for every engine and fidelity.

An MPC's first move exists only inside the feasible set of its QP (the explicit law's regions). Each step
of such a controller ends in :func:`guarded_command`: inside, v(k) = v(k-1) + u0 Ts with u0 clipped to the
hard input limit (the law holds it to its rounding, ~1e-7 m/s^2 with soft constraints); outside, the safe
law brakes towards standstill at the acceleration limit, and the controller's state counts the step. The
count and the first such step become the run's time-stamped event (:func:`feasibility_events`).

State layout (the first four entries of such a controller's ``state``): FS_REGION (region of the last
step, -1 outside), FS_OUTSIDE (steps outside), FS_FIRST (first step outside, -1 none), FS_STEP (steps done).
"""

from __future__ import annotations

import numpy as np

from ..events import Event, EventKind
from ..jit import kernel
from .base import PositionController

FS_REGION, FS_OUTSIDE, FS_FIRST, FS_STEP = range(4)


def feasibility_state() -> np.ndarray:
    """A fresh state: no region yet, no step outside."""
    return np.array([-1.0, 0.0, -1.0, 0.0])


@kernel(error_model="numpy")
def guarded_command(state, move_mps2, region, speed_prev_mps, accel_limit_mps2, Ts):
    """Speed command (m/s) from the first move ``move_mps2`` of the region ``region`` (< 0: outside the
    feasible set, the safe law); updates the counts in ``state``."""
    state[FS_REGION] = region
    state[FS_STEP] += 1.0
    a = accel_limit_mps2
    if region < 0:
        if state[FS_OUTSIDE] == 0.0:
            state[FS_FIRST] = state[FS_STEP] - 1.0
        state[FS_OUTSIDE] += 1.0
        return speed_prev_mps - min(max(speed_prev_mps / Ts, -a), a) * Ts
    return speed_prev_mps + min(max(move_mps2, -a), a) * Ts


def outside_counts(state: np.ndarray) -> tuple[int, int]:
    """(steps outside the feasible set, first such step or -1) from a state of this layout."""
    return int(state[FS_OUTSIDE]), int(state[FS_FIRST])


def feasibility_events(controllers, Ts: float, axes) -> list[Event]:
    """One time-stamped event per axis whose controller left its feasible set during the run (the kind named
    by the controller's ``feasibility_label``: :attr:`EventKind.LAW_OUTSIDE`, :attr:`EventKind.QP_OUTSIDE`)."""
    events = []
    for name, ctrl in zip(axes, controllers, strict=True):
        steps, first = ctrl.outside_feasible()
        if steps:
            kind = EventKind(f"{ctrl.feasibility_label} outside its feasible set: safe law")
            events.append(Event(first * Ts, kind, axis=name, steps=steps))
    return events


class GuardedController(PositionController):
    """A controller whose state starts with the counts of this module and whose step ends in
    :func:`guarded_command`: a non-finite measurement or reference lies outside every region and takes the
    safe law."""

    takes_non_finite = True

    def outside_feasible(self) -> tuple[int, int]:
        return outside_counts(self.state)
