"""Kinematic-fidelity closed loop of both axes at the position-loop rate (Sec. 2.2, Eq. 11-18).

Per step k (t = k Ts): the controller of each axis reads the axis position from the magnetic scale
(Gaussian noise ``scale_noise_m``) and the reference ``ref[k]`` (:func:`lgcf.sim.api.reference`), returns
v(k) (Eq. 13-14);
:func:`limit_speed` clips it (acceleration, speed, braking distance to the end of travel; Eq. 17-18) and the
axis advances through the speed loop (ideal, or a first-order lag ``speed_loop_tau_s``; :func:`lag_step`).
The braking bound is evaluated on the commanded position (the running sum of v Ts from the start), not on
the noisy scale reading: near the end of travel the bound is steep (v ~ sqrt(2 a d)), so 10 um of noise
would otherwise demand speed jumps beyond the acceleration limit.
"""

from __future__ import annotations

import numpy as np

from ..params import AXES, FacilityParams
from ..position.model import lag_step, limit_speed_command


def ctrl_step(ctrl, x_meas: float, v_prev: float, ref_row) -> float:
    """One controller step; preview controllers get the reference's speed and acceleration too."""
    if ctrl.preview:
        return ctrl.step(x_meas, v_prev, float(ref_row[0]), float(ref_row[1]), float(ref_row[2]))
    return ctrl.step(x_meas, v_prev, float(ref_row[0]))


def run_kinematic(params: FacilityParams, controllers: dict, ref: np.ndarray, x0: np.ndarray, seed: int) -> dict:
    """Simulate ``ref.shape[0]`` steps (``ref[k, a]`` = reference [position, speed, acceleration] of axis a);
    logs ``pos``, ``speed``, ``cmd`` (n_steps, n_axes) at t_k."""
    Ts = params.position_loop.Ts
    tau = params.position_loop.speed_loop_tau_s
    n = ref.shape[0]
    scale_noise = np.random.default_rng([seed, 0x5343]).normal(0.0, params.sensors.scale_noise_m, size=(2, n))
    logs = {k: np.empty((n, len(AXES))) for k in ("pos", "speed", "cmd")}
    for a, name in enumerate(AXES):
        axis = params.axis(name)
        ctrl = controllers[name]
        ctrl.reset()
        x, v, v_prev = float(x0[a]), 0.0, 0.0
        x_cmd = x
        for k in range(n):
            logs["pos"][k, a], logs["speed"][k, a] = x, v
            u = ctrl_step(ctrl, x + scale_noise[a, k], v_prev, ref[k, a])
            v_cmd = limit_speed_command(u, v_prev, x_cmd, axis, Ts)
            logs["cmd"][k, a] = v_cmd
            x_cmd += v_cmd * Ts
            x, v = lag_step(x, v, v_cmd, Ts, tau)
            v_prev = v_cmd
    return logs
