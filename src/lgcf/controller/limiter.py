"""The controller unit's command limiter (Eq. 12-18): the command band, Eq. 17-18's limits and the braking
bound on the commanded position, and the controlled stop's requests.

Each position step the supervisor reads the scale readings, each axis's controller (or the controlled
stop) requests a speed, :func:`limit_commands` turns the requests into the speed commands v(k).
"""

from __future__ import annotations

import numpy as np

from ..jit import kernel
from ..params import AXES, FacilityParams
from ..position.model import command_travel_m, limit_speed
from ..safety.supervisor import note_standstill, stop_speed

# command limits per axis: acceleration (m/s^2), speed (m/s), commanded travel (m), command band (m/s)
LIM_ACCEL, LIM_SPEED, LIM_TRAVEL, LIM_BAND = range(4)
# commanded state per axis: commanded position (m), last speed command v(k-1) (m/s)
CMD_POSITION, CMD_SPEED = range(2)


def command_limits(params: FacilityParams) -> np.ndarray:
    """(n_axes, 4) limits of the command limiter (columns LIM_*), from the nominal parameters."""
    return np.array([[params.axis(n).accel_limit_mps2, params.axis(n).speed_limit_mps,
                      command_travel_m(params.axis(n)), params.position_loop.command_band_mps] for n in AXES])


def new_command_state(x0: np.ndarray) -> np.ndarray:
    """(n_axes, 2) commanded state (columns CMD_*) at rest at the positions ``x0`` (m)."""
    state = np.zeros((len(AXES), 2))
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
def limit_commands(k, v_request, v_meas, cmd_limits, cmd_state, Ts, sup_state, v_cmd):
    """The speed commands v(k) of step k from the requests into ``v_cmd`` (:func:`limit_command`; a standstill
    noted)."""
    for a in range(cmd_state.shape[0]):
        v_cmd[a] = limit_command(a, v_request[a], v_meas[a], cmd_limits, cmd_state, Ts)
    note_standstill(k, sup_state, v_cmd)
