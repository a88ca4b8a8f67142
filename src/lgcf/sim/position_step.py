"""The position step both engines share (Eq. 12-18), compiled once: the command limiter with its band, the
command delay register, the controlled stop's requests, and the chunk signature's parts.

One position step k (t = k Ts) of either engine: the supervisor reads the scale readings, each axis's
controller (or the controlled stop) requests a speed, :func:`command_step` turns the requests into the speed
commands v(k) and returns the speeds the axes follow over the step; :mod:`.closed_loop` runs the drive ticks
towards them, :mod:`.kinematic` the ideal or lagged speed loop.
"""

from __future__ import annotations

import numpy as np
from numba import types

from ..jit import kernel
from ..mpqp.law import LAW_ARRAYS_TYPE
from ..params import AXES, FacilityParams
from ..position.base import STEP_KERNEL_TYPE
from ..position.model import command_travel_m, limit_speed
from ..safety.supervisor import note_standstill, stop_speed

# command limits per axis: acceleration (m/s^2), speed (m/s), commanded travel (m), command band (m/s)
LIM_ACCEL, LIM_SPEED, LIM_TRAVEL, LIM_BAND = range(4)
# commanded state per axis: commanded position (m), last speed command v(k-1) (m/s), then (with a command
# delay of d position steps, position_loop.command_delay_steps) v(k-2) .. v(k-1-d)
CMD_POSITION, CMD_SPEED = range(2)

_I8, _F8 = types.int64, types.float64
F1, F2, F3 = (types.Array(types.float64, n, "C") for n in (1, 2, 3))
# one axis's controller in a compiled chunk: its step kernel, parameters, state and law arrays
CONTROLLER_TYPES = (STEP_KERNEL_TYPE, F1, F1, LAW_ARRAYS_TYPE)


def command_limits(params: FacilityParams) -> np.ndarray:
    """(n_axes, 4) limits of the command limiter (columns LIM_*), from the nominal parameters."""
    return np.array([[params.axis(n).accel_limit_mps2, params.axis(n).speed_limit_mps,
                      command_travel_m(params.axis(n)), params.position_loop.command_band_mps] for n in AXES])


def new_command_state(params: FacilityParams, x0: np.ndarray) -> np.ndarray:
    """(n_axes, 2 + d) commanded state (columns CMD_*) at rest at the positions ``x0`` (m)."""
    state = np.zeros((len(AXES), 2 + params.position_loop.command_delay_steps))
    state[:, CMD_POSITION] = x0
    return state


@kernel(error_model="numpy")
def stop_requests(v_request, cmd_state, stop_decel, Ts):
    """Speed requests of the controlled stop (the supervisor has tripped)."""
    for a in range(v_request.shape[0]):
        v_request[a] = stop_speed(cmd_state[a, CMD_SPEED], stop_decel[a], Ts)


@kernel(error_model="numpy")
def limit_command(a, v_request, v_meas, cmd_limits, cmd_state, Ts):
    """Speed command (m/s) of axis a from its request: within LIM_BAND (> 0) of the axis's measured speed
    ``v_meas`` (position-loop anti-windup: a saturated drive does not let the command run away), then clipped
    with the axis's limits on the commanded position (Eq. 17-18, the braking bound); advances the commanded
    state."""
    v = v_request
    band = cmd_limits[a, LIM_BAND]
    if band > 0.0:
        v = min(max(v, v_meas - band), v_meas + band)
    v = limit_speed(v, cmd_state[a, CMD_SPEED], cmd_state[a, CMD_POSITION], cmd_limits[a, LIM_ACCEL],
                    cmd_limits[a, LIM_SPEED], cmd_limits[a, LIM_TRAVEL], Ts)
    cmd_state[a, CMD_POSITION] += v * Ts
    cmd_state[a, CMD_SPEED] = v
    return v


@kernel(error_model="numpy")
def command_step(k, v_request, v_meas, cmd_limits, cmd_state, Ts, sup_state, log_cmd):
    """The speed commands v(k) of step k from the requests (logged in ``log_cmd[k]``; a standstill noted):
    returns (v(k - 1 - d), v(k - d)), the speeds the axes follow from and to over the step, d = the command
    delay (the columns of ``cmd_state`` beyond CMD_SPEED; Eq. 12)."""
    n_a = cmd_state.shape[0]
    d = cmd_state.shape[1] - 2
    v_from = cmd_state[:, CMD_SPEED + d].copy()
    v_cmd = np.empty(n_a)
    for a in range(n_a):
        for j in range(d, 0, -1):
            cmd_state[a, CMD_SPEED + j] = cmd_state[a, CMD_SPEED + j - 1]
        v_cmd[a] = limit_command(a, v_request[a], v_meas[a], cmd_limits, cmd_state, Ts)
        log_cmd[k, a] = v_cmd[a]
    note_standstill(k, sup_state, v_cmd)
    return v_from, cmd_state[:, CMD_SPEED + d].copy()
