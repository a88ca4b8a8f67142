"""Kinematic-fidelity closed loop of both axes at the position-loop rate (Sec. 2.2, Eq. 11-18).

Per step k (t = k Ts) the controller unit (:mod:`lgcf.controller.unit`) reads the axes' positions from the
magnetic scale (Gaussian noise ``scale_noise_m``), their speeds and the rover's packets that have arrived,
and commands v(k) (its estimator, supervisor, controllers and command limiter; Eq. 13-18); each axis
advances through the speed loop (ideal, or a first-order lag ``speed_loop_tau_s``;
:func:`lgcf.position.model.lag_step`) towards v(k - d) (:mod:`.loop`).

The unit runs compiled inside the loop when both axes' controllers have a step kernel, or from a Python loop
calling :meth:`~lgcf.controller.unit.ControllerUnit.step_inputs` (online MPC); the numbers are the same.
"""

from __future__ import annotations

import numpy as np
from numba import types

from ..controller.unit import (
    CONTROLLER_TYPES,
    F1,
    F2,
    IN_N,
    IN_POSITION,
    IN_SCALES_OK,
    IN_SKEW,
    IN_SPEED,
    U_INPUTS,
    UNIT_F1,
    UNIT_F2,
    unit_step,
)
from ..estimation.base import ESTIMATOR_KERNEL_TYPE
from ..jit import kernel
from ..params import AXES, FacilityParams
from ..position.model import lag_step
from .loop import carry_commands, deliver, new_delay_line

# the axes' state: position (m), speed (m/s)
AX_POS, AX_SPEED = range(2)


@kernel(error_model="numpy")
def begin_step(k, axis_state, scale_noise, inputs, logs):
    """Log the axes' position and speed at step k and write their readings (scale, speed) into the unit's
    ``inputs`` (logged too)."""
    for a in range(axis_state.shape[0]):
        logs[0][k, a] = axis_state[a, AX_POS]
        logs[1][k, a] = axis_state[a, AX_SPEED]
        inputs[IN_POSITION + a] = axis_state[a, AX_POS] + scale_noise[a, k]
        inputs[IN_SPEED + a] = axis_state[a, AX_SPEED]
    inputs[IN_SKEW] = np.nan
    inputs[IN_SCALES_OK] = 1.0
    logs[5][k] = inputs


@kernel(error_model="numpy")
def end_step(k, v_cmd, u2, axis_state, delay_line, Ts, tau_s, logs):
    """Log the unit's outputs of step k, then each axis through its speed loop towards v(k - d) over Ts."""
    _, v_to = carry_commands(k, v_cmd, u2, delay_line, logs[2:])
    for a in range(axis_state.shape[0]):
        axis_state[a, AX_POS], axis_state[a, AX_SPEED] = lag_step(axis_state[a, AX_POS], axis_state[a, AX_SPEED],
                                                                  v_to[a], Ts, tau_s)


_CHUNK_SIGNATURE = types.none(
    types.int64, types.float64, types.float64, F2, F2, F2, F1, UNIT_F1, UNIT_F2, ESTIMATOR_KERNEL_TYPE,
    *CONTROLLER_TYPES, *CONTROLLER_TYPES, F2, types.UniTuple(F2, 6))


@kernel(_CHUNK_SIGNATURE, error_model="numpy")
def kinematic_chunk(n_steps, Ts, tau_s, axis_state, scale_noise, packets, cursor, u1, u2, estimate, step0,
                    parameters0, state0, law0, step1, parameters1, state1, law1, delay_line, logs):
    """Position steps 0 .. n_steps - 1 of the two axes with the unit compiled in the loop (its arrays ``u1``,
    ``u2``, its estimator and each axis's controller); ``logs`` = (position, speed, speed command, reference,
    held frame, the unit's inputs)."""
    v_cmd = np.empty(2)
    for k in range(n_steps):
        begin_step(k, axis_state, scale_noise, u1[U_INPUTS], logs)
        t_s = k * Ts
        unit_step(k, t_s, deliver(packets, cursor, t_s, Ts), u1, u2, estimate, step0, parameters0, state0, law0,
                  step1, parameters1, state1, law1, v_cmd)
        end_step(k, v_cmd, u2, axis_state, delay_line, Ts, tau_s, logs)


def run_kinematic(params: FacilityParams, unit, packets: np.ndarray, n_steps: int, x0: np.ndarray, seed: int,
                  compiled: bool = True) -> dict:
    """Simulate ``n_steps`` position steps with the controller ``unit``
    (:class:`lgcf.controller.unit.ControllerUnit`) fed ``packets`` (rows of PK_* sorted by arrival) as they
    arrive, the axes starting at rest at ``x0`` (m); logs ``pos``, ``speed``, ``cmd``, ``ref``, ``held``
    (n_steps, n_axes) and the unit's ``inputs`` at t_k, the steps outside a controller's feasible set and the
    unit's events. ``compiled=False`` steps the unit from Python even for
    controllers with a step kernel."""
    Ts = params.position_loop.Ts
    tau = params.plant_params().position_loop.speed_loop_tau_s  # the plant's lag; the controllers are nominal
    n = n_steps
    scale_noise = np.random.default_rng([seed, 0x5343]).normal(0.0, params.sensors.scale_noise_m, size=(2, n))
    logs = (*(np.zeros((n, len(AXES))) for _ in range(5)), np.zeros((n, IN_N)))
    unit.reset()
    axis_state = np.zeros((len(AXES), 2))
    axis_state[:, AX_POS] = x0
    delay_line, cursor = new_delay_line(params, len(AXES)), np.zeros(1)
    packets = np.ascontiguousarray(packets, dtype=float)
    u1, u2, estimate = unit.kernel_args()
    forms = unit.compiled_forms()
    if compiled and forms is not None:
        kinematic_chunk(n, Ts, tau, axis_state, scale_noise, packets, cursor, u1, u2, estimate, *forms[0],
                        *forms[1], delay_line, logs)
    else:
        for k in range(n):
            begin_step(k, axis_state, scale_noise, u1[U_INPUTS], logs)
            v_cmd = unit.step_inputs(k, deliver(packets, cursor, k * Ts, Ts), compiled)
            end_step(k, v_cmd, u2, axis_state, delay_line, Ts, tau, logs)
    out = dict(zip(("pos", "speed", "cmd", "ref", "held", "inputs"), logs, strict=True))
    out["outside_feasible_steps"] = unit.outside_feasible_steps()
    out["events"] = sorted(unit.events(), key=lambda e: e.t_s)
    return out
