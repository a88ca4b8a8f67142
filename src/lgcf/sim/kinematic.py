"""Kinematic-fidelity closed loop of both axes at the position-loop rate (Sec. 2.2, Eq. 11-18).

Per step k (t = k Ts): the controller of each axis reads the axis position from the magnetic scale
(Gaussian noise ``scale_noise_m``) and the reference ``ref[k]`` (:func:`lgcf.sim.api.reference`), returns
v(k) (Eq. 13-14); :func:`.position_step.command_step` makes it the speed command (the command band around
the axis's speed, acceleration, speed and braking distance to the end of travel; Eq. 17-18) and the axis
advances through the speed loop (ideal, or a first-order lag ``speed_loop_tau_s``;
:func:`lgcf.position.model.lag_step`) towards v(k - d), d = ``command_delay_steps`` (0: v(k) acts over
[t_k, t_k+1), Eq. 15-16; 1: from t_k+1, Eq. 12's n_ref(k+1) read literally).
The safety supervisor (:mod:`lgcf.safety.supervisor`) watches the tracking errors and, once tripped,
replaces the controllers by the controlled stop.
The braking bound is evaluated on the commanded position (the running sum of v Ts from the start), not on
the noisy scale reading: near the end of travel the bound is steep (v ~ sqrt(2 a d)), so 10 um of noise
would otherwise demand speed jumps beyond the acceleration limit.

The position step is the full-fidelity engine's (:mod:`.position_step`), run by the same two drivers: a
compiled chunk calling each controller's step kernel, or a Python loop calling ``command`` for a controller
without one (online MPC).
"""

from __future__ import annotations

import numpy as np
from numba import types

from ..jit import kernel
from ..params import AXES, FacilityParams
from ..position.feasibility import feasibility_events
from ..position.model import lag_step
from ..safety.supervisor import MODE_TRACK, new_supervisor, supervise, supervisor_events
from .position_step import (
    CMD_SPEED,
    CONTROLLER_TYPES,
    F1,
    F2,
    F3,
    command_limits,
    command_step,
    new_command_state,
    stop_requests,
)

# the axes' state: position (m), speed (m/s)
AX_POS, AX_SPEED = range(2)


@kernel(error_model="numpy")
def begin_step(k, axis_state, scale_noise, ref, sup_state, sup_limits, logs, meas):
    """Log the axes' position and speed at step k, write their scale readings into ``meas`` and run the
    supervisor on them; returns True while the axes track."""
    errors = np.empty(meas.shape[0])
    for a in range(meas.shape[0]):
        logs[0][k, a] = axis_state[a, AX_POS]
        logs[1][k, a] = axis_state[a, AX_SPEED]
        meas[a] = axis_state[a, AX_POS] + scale_noise[a, k]
        errors[a] = meas[a] - ref[k, a, 0]
    return supervise(k, sup_state, sup_limits, errors) == MODE_TRACK


@kernel(error_model="numpy")
def end_step(k, v_request, axis_state, cmd_limits, cmd_state, Ts, tau_s, sup_state, logs):
    """Speed commands of step k (logged), then each axis through its speed loop towards v(k - d) over Ts."""
    v_meas = axis_state[:, AX_SPEED].copy()
    _, v_to = command_step(k, v_request, v_meas, cmd_limits, cmd_state, Ts, sup_state, logs[2])
    for a in range(axis_state.shape[0]):
        axis_state[a, AX_POS], axis_state[a, AX_SPEED] = lag_step(axis_state[a, AX_POS], axis_state[a, AX_SPEED],
                                                                  v_to[a], Ts, tau_s)


_CHUNK_SIGNATURE = types.none(
    types.int64, types.float64, types.float64, F2, F2, F3, *CONTROLLER_TYPES, *CONTROLLER_TYPES,
    F2, F2, F1, F1, F1, types.UniTuple(F2, 3), F1)


@kernel(_CHUNK_SIGNATURE, error_model="numpy")
def kinematic_chunk(n_steps, Ts, tau_s, axis_state, scale_noise, ref, step0, parameters0, state0, law0, step1,
                    parameters1, state1, law1, cmd_limits, cmd_state, sup_state, sup_limits, stop_decel, logs, meas):
    """Position steps 0 .. n_steps - 1 of the two axes; axis a's controller is the step kernel ``step<a>`` with
    its ``parameters<a>``, ``state<a>`` and ``law<a>``; ``logs`` = (position, speed, speed command)."""
    v_request = np.empty(2)
    for k in range(n_steps):
        if begin_step(k, axis_state, scale_noise, ref, sup_state, sup_limits, logs, meas):
            v_request[0] = step0(parameters0, state0, law0, meas[0], cmd_state[0, CMD_SPEED], ref[k, 0])
            v_request[1] = step1(parameters1, state1, law1, meas[1], cmd_state[1, CMD_SPEED], ref[k, 1])
        else:
            stop_requests(v_request, cmd_state, stop_decel, Ts)
        end_step(k, v_request, axis_state, cmd_limits, cmd_state, Ts, tau_s, sup_state, logs)


def run_kinematic(params: FacilityParams, controllers: dict, ref: np.ndarray, x0: np.ndarray, seed: int,
                  compiled: bool = True, watch=None) -> dict:
    """Simulate ``ref.shape[0]`` steps (``ref[k, a]`` = reference [position, speed, acceleration] of axis a);
    logs ``pos``, ``speed``, ``cmd`` (n_steps, n_axes) at t_k, the steps outside a controller's feasible
    set and the time-stamped events. ``compiled=False`` runs the Python driver even for controllers with a
    step kernel; ``watch`` is what the supervisor's rover watchdog reads (:class:`lgcf.safety.watchdog.StreamWatch`;
    None: not watched)."""
    Ts = params.position_loop.Ts
    tau = params.plant_params().position_loop.speed_loop_tau_s  # the plant's lag; the controllers are nominal
    ref = np.ascontiguousarray(ref, dtype=float)
    n = ref.shape[0]
    scale_noise = np.random.default_rng([seed, 0x5343]).normal(0.0, params.sensors.scale_noise_m, size=(2, n))
    logs = tuple(np.empty((n, len(AXES))) for _ in range(3))
    ctrl = [controllers[name] for name in AXES]
    for c in ctrl:
        c.reset()
    forms = [c.compiled_form() for c in ctrl]
    axis_state = np.zeros((len(AXES), 2))
    axis_state[:, AX_POS] = x0
    cmd_limits, cmd_state = command_limits(params), new_command_state(params, x0)
    sup_limits, sup_state, stop_decel = new_supervisor(params, Ts, len(AXES), watch)
    meas = np.zeros(len(AXES))
    if compiled and all(f is not None for f in forms):
        kinematic_chunk(n, Ts, tau, axis_state, scale_noise, ref, *forms[0], *forms[1], cmd_limits, cmd_state,
                        sup_state, sup_limits, stop_decel, logs, meas)
    else:
        v_request = np.zeros(len(AXES))
        for k in range(n):
            if begin_step(k, axis_state, scale_noise, ref, sup_state, sup_limits, logs, meas):
                for a, c in enumerate(ctrl):
                    v_request[a] = c.command(meas[a], cmd_state[a, CMD_SPEED], ref[k, a])
            else:
                stop_requests(v_request, cmd_state, stop_decel, Ts)
            end_step(k, v_request, axis_state, cmd_limits, cmd_state, Ts, tau, sup_state, logs)
    out = dict(zip(("pos", "speed", "cmd"), logs, strict=True))
    out["outside_feasible_steps"] = sum(c.outside_feasible()[0] for c in ctrl)
    events = feasibility_events(ctrl, Ts, AXES) + supervisor_events(sup_state, Ts, AXES)
    out["events"] = sorted(events, key=lambda e: e.t_s)
    return out
