"""What both engines do around the controller unit each position step: deliver the packets that have
arrived, log the unit's outputs, and carry its speed commands to the axes through the command delay.

The unit (:mod:`lgcf.controller.unit`) commands v(k) at t_k; the axes follow v(k - d) over the step, d =
``position_loop.command_delay_steps`` (0: v(k) acts over [t_k, t_k+1), Eq. 15-16; 1: from t_k+1, Eq. 12's
n_ref(k+1) read literally): the delay belongs to the transport of the command, not to the controller.
"""

from __future__ import annotations

import numpy as np

from ..controller.intake import PK_ARRIVAL
from ..controller.unit import V_HELD, V_REF
from ..jit import kernel
from ..sampling import TIME_GRID_REL

# the logs of the unit's outputs at each step: speed command (m/s), reference position (m), held frame (m)
LOG_CMD, LOG_REF, LOG_HELD = range(3)


def new_delay_line(params, n_axes: int) -> np.ndarray:
    """(n_axes, d + 1) commands v(k-1) .. v(k-1-d) at rest."""
    return np.zeros((n_axes, params.position_loop.command_delay_steps + 1))


@kernel
def deliver(packets, cursor, t_s, Ts):
    """The rows of ``packets`` (sorted by arrival) that arrive by t_s (s) since the last call (``cursor[0]``
    the first not yet delivered), up to the time grid's rounding of a position period Ts."""
    c0 = int(cursor[0])
    c1 = c0
    while c1 < packets.shape[0] and packets[c1, PK_ARRIVAL] <= t_s + TIME_GRID_REL * Ts:
        c1 += 1
    cursor[0] = c1
    return packets[c0:c1]


@kernel
def carry_commands(k, v_cmd, u2, delay_line, unit_logs):
    """Log step k's commands, reference and held frame; returns (v(k-1-d), v(k-d)), the speeds the axes follow
    from and to over the step."""
    ref, held = u2[V_REF], u2[V_HELD]
    d = delay_line.shape[1] - 1
    v_from = delay_line[:, d].copy()
    for a in range(delay_line.shape[0]):
        unit_logs[LOG_CMD][k, a] = v_cmd[a]
        unit_logs[LOG_REF][k, a] = ref[a, 0]
        unit_logs[LOG_HELD][k, a] = held[a, 0]
        for j in range(d, 0, -1):
            delay_line[a, j] = delay_line[a, j - 1]
        delay_line[a, 0] = v_cmd[a]
    return v_from, delay_line[:, d].copy()
