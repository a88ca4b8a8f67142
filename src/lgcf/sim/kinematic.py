"""Kinematic-fidelity closed loop of both axes at the position-loop rate (Sec. 2.2, Eq. 11-18).

Per step k (t = k Ts): the loop holds the newest delayed vision sample of the rover (Sec. 4.1) as the
reference, reads the axis position from the magnetic scale (Gaussian noise ``scale_noise_m``), asks the
axis's position controller for v(k) (Eq. 13-14), clips it with :func:`limit_speed_command` (acceleration,
speed, braking distance to the end of travel; Eq. 17-18) and advances the axis through the speed loop
(ideal, or a first-order lag ``speed_loop_tau_s``; :func:`lag_step`). The braking bound is evaluated on the
commanded position (the running sum of v Ts from the start), not on the noisy scale reading: near the end
of travel the bound is steep (v ~ sqrt(2 a d)), so 10 um of noise would otherwise demand speed jumps beyond
the acceleration limit.
"""

from __future__ import annotations

import numpy as np

from ..params import AXES, FacilityParams
from ..position.base import PositionController
from ..position.model import lag_step, limit_speed_command
from ..sensors.vision import measure


def simulate_kinematic(path, controllers: dict[str, PositionController], params: FacilityParams, seed: int):
    """Run both axes on ``path``; returns the signal dict (SI units, time base ``t_s`` at Ts)."""
    Ts = params.position_loop.Ts
    tau = params.position_loop.speed_loop_tau_s
    n = int(np.floor(path.duration_s / Ts + 1e-9)) + 1
    t = np.arange(n) * Ts
    rover_x, rover_y, _, _ = path.at(t)
    vision = measure(path, params.sensors, seed)
    ref = dict(zip(AXES, vision.latest(t), strict=True))
    rover = {"crane": rover_x, "trolley": rover_y}
    scale_noise = np.random.default_rng([seed, 0x5343]).normal(0.0, params.sensors.scale_noise_m, size=(2, n))
    sig = {"t_s": t, "rover_x_m": rover_x, "rover_y_m": rover_y}
    sig.update(vision_x_m=ref["crane"], vision_y_m=ref["trolley"])
    for i, name in enumerate(AXES):
        axis = params.axis(name)
        ctrl = controllers[name]
        ctrl.reset()
        pos = np.empty(n)
        speed = np.empty(n)
        cmd = np.empty(n)
        x, v, v_prev = float(rover[name][0]), 0.0, 0.0
        x_cmd = x
        r, noise = ref[name], scale_noise[i]
        for k in range(n):
            pos[k], speed[k] = x, v
            x_meas = x + noise[k]
            v_cmd = limit_speed_command(ctrl.step(x_meas, v_prev, float(r[k])), v_prev, x_cmd, axis, Ts)
            cmd[k] = v_cmd
            x_cmd += v_cmd * Ts
            x, v = lag_step(x, v, v_cmd, Ts, tau)
            v_prev = v_cmd
        sig[f"{name}_position_m"] = pos
        sig[f"{name}_speed_mps"] = speed
        sig[f"{name}_speed_cmd_mps"] = cmd
        sig[f"{name}_error_m"] = pos - rover[name]
    sig["error_m"] = np.hypot(sig["crane_error_m"], sig["trolley_error_m"])
    return sig
