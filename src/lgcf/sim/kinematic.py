"""Kinematic-fidelity closed loop of both axes at the position-loop rate (Sec. 2.2, Eq. 11-18).

Per step k (t = k Ts): the controller of each axis reads the axis position from the magnetic scale
(Gaussian noise ``scale_noise_m``) and the reference ``ref[k]`` (:func:`lgcf.sim.api.reference`), returns
v(k) (Eq. 13-14);
:func:`limit_speed` clips it (acceleration, speed, braking distance to the end of travel; Eq. 17-18) and the
axis advances through the speed loop (ideal, or a first-order lag ``speed_loop_tau_s``; :func:`lag_step`)
towards v(k - d), d = ``command_delay_steps`` (0: v(k) acts over [t_k, t_k+1), Eq. 15-16; 1: from t_k+1,
Eq. 12's n_ref(k+1) read literally).
The safety supervisor (:mod:`lgcf.safety.supervisor`) watches the tracking errors and, once tripped,
replaces the controllers by the controlled stop.
The braking bound is evaluated on the commanded position (the running sum of v Ts from the start), not on
the noisy scale reading: near the end of travel the bound is steep (v ~ sqrt(2 a d)), so 10 um of noise
would otherwise demand speed jumps beyond the acceleration limit.
"""

from __future__ import annotations

import numpy as np

from ..params import AXES, FacilityParams
from ..position.feasibility import feasibility_events
from ..position.model import lag_step, limit_speed_command
from ..safety.supervisor import MODE_TRACK, new_supervisor, note_standstill, stop_speed, supervise, supervisor_events


def run_kinematic(params: FacilityParams, controllers: dict, ref: np.ndarray, x0: np.ndarray, seed: int) -> dict:
    """Simulate ``ref.shape[0]`` steps (``ref[k, a]`` = reference [position, speed, acceleration] of axis a);
    logs ``pos``, ``speed``, ``cmd`` (n_steps, n_axes) at t_k, the steps outside a controller's feasible
    set and the time-stamped events."""
    Ts = params.position_loop.Ts
    tau = params.plant_params().position_loop.speed_loop_tau_s  # the plant's lag; the controllers are nominal
    ref = np.ascontiguousarray(ref, dtype=float)
    n = ref.shape[0]
    scale_noise = np.random.default_rng([seed, 0x5343]).normal(0.0, params.sensors.scale_noise_m, size=(2, n))
    logs = {k: np.empty((n, len(AXES))) for k in ("pos", "speed", "cmd")}
    ctrl = [controllers[name] for name in AXES]
    axes = [params.axis(name) for name in AXES]
    for c in ctrl:
        c.reset()
    x = np.array(x0, dtype=float)
    v, v_prev = np.zeros(len(AXES)), np.zeros(len(AXES))
    x_cmd = x.copy()
    delay = params.position_loop.command_delay_steps
    applied = np.zeros((delay + 1, len(AXES)))  # v(k - delay) .. v(k) at step k, Eq. 12
    sup_limits, sup_state, stop_decel = new_supervisor(params, Ts, len(AXES))
    for k in range(n):
        logs["pos"][k], logs["speed"][k] = x, v
        x_meas = x + scale_noise[:, k]
        tracking = supervise(k, sup_state, sup_limits, x_meas - ref[k, :, 0]) == MODE_TRACK
        for a in range(len(AXES)):
            v_request = (ctrl[a].command(x_meas[a], v_prev[a], ref[k, a]) if tracking
                         else stop_speed(v_prev[a], stop_decel[a], Ts))
            v_cmd = limit_speed_command(v_request, v_prev[a], x_cmd[a], axes[a], Ts)
            logs["cmd"][k, a] = v_cmd
            x_cmd[a] += v_cmd * Ts
            applied[:-1, a] = applied[1:, a]
            applied[-1, a] = v_cmd
            x[a], v[a] = lag_step(x[a], v[a], applied[0, a], Ts, tau)
            v_prev[a] = v_cmd
        note_standstill(k, sup_state, logs["cmd"][k])
    logs["outside_feasible_steps"] = sum(c.outside_feasible()[0] for c in ctrl)
    events = feasibility_events(ctrl, Ts, AXES) + supervisor_events(sup_state, Ts, AXES)
    logs["events"] = sorted(events, key=lambda e: e.t_s)
    return logs
