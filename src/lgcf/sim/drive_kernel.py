"""Compiled 10 kHz drive kernel: all motors of all simulated axes in one loop (Sec. 2, Fig. 3).

Each tick of :func:`run_ticks` advances every motor and axis by one drive period T_d (= PWM carrier period;
the position loop's period is Ts), by role:

1. the plant publishes its true shafts (:func:`lgcf.plant.tick.start_tick`);
2. the sensors sample them (:func:`lgcf.sensors.axis.sample_sensors`: encoders and current sensors into the
   delay line, the magnetic scale every ``scale_period / T_d`` ticks);
3. the drives control (:func:`lgcf.drive.tick.control_tick`): per axis field weakening -> speed PI, per motor
   current PI with decoupling and Eq. 7 limits -> inverse Park with the angle advanced by (delay + 1/2) T_d,
   from the samples taken ``delay`` ticks ago (Sec. 2.1: one period);
4. the plant advances (:func:`lgcf.plant.tick.plant_tick`): SVPWM -> inverter (average or switching) -> exact
   current integration, then per axis the summed torque -> drive train with adhesion (or the planar bridge).

The arrays (layouts and tuple order: :mod:`lgcf.layout`; built by :func:`lgcf.sim.drive_arrays.build_drive`)
hold everything a tick needs, so the kernel can be called in chunks and resumed, and a closed-loop kernel
can call :func:`run_ticks` directly (e.g. 50 ticks per 5 ms position step) with no Python in between. Per tick
k two rows come from outside the tuple: the standard normals ``noise[k]`` (:func:`lgcf.sensors.axis.noise_width`
columns; :func:`drive_chunk` draws them from a seeded ``numpy.random.Generator``, whose numbers numba
reproduces; a caller of :func:`run_ticks` passes its own, zeros: noise-free) and the axis speed commands
``v_cmd_mps[k]`` (m/s; Eq. 12: omega_ref = k v).
"""

from __future__ import annotations

import numpy as np

from ..drive.tick import control_tick
from ..jit import kernel
from ..layout import CF_DRIVE_PERIOD_S, GS_TICK
from ..plant.tick import plant_tick, start_tick
from ..sensors.axis import sample_sensors


@kernel(error_model="numpy", allocates=False)
def run_ticks(motor_state, axis_state, delay_line, global_state, motor_diag, axis_diag, motor_input, axis_input,
              scratch, motor_params, axis_params, motor_nominal, axis_nominal, config, motor_scratch, wheels, sides,
              bridge, bridge_state, v_cmd_mps, noise):
    """Advance all motors and axes by ``v_cmd_mps.shape[0]`` drive periods, tick k with the axis speed commands
    ``v_cmd_mps[k]`` (m/s) and the standard normals ``noise[k]``; the arrays in the order of
    :meth:`lgcf.sim.drive_arrays.DriveArrays.kernel_args`."""
    for k in range(v_cmd_mps.shape[0]):
        start_tick(config[CF_DRIVE_PERIOD_S], axis_state, axis_params, scratch, motor_params, motor_scratch, wheels)
        head, read = sample_sensors(global_state, motor_state, motor_input, motor_params, axis_state, axis_input,
                                    motor_scratch, delay_line, config, noise, k)
        control_tick(head, read, v_cmd_mps, k, global_state, motor_state, axis_state, motor_diag, axis_diag,
                     motor_input, axis_input, scratch, motor_params, motor_nominal, axis_nominal, config, delay_line)
        plant_tick(motor_state, axis_state, motor_diag, axis_diag, motor_input, axis_input, scratch, motor_params,
                   axis_params, config, motor_scratch, wheels, sides, bridge, bridge_state)
        global_state[GS_TICK] += 1.0


NOISE_BLOCK_TICKS = 64  # ticks whose noise :func:`drive_chunk` draws before running them


@kernel(error_model="numpy")
def drive_chunk(motor_state, axis_state, delay_line, global_state, motor_diag, axis_diag, motor_input, axis_input,
                scratch, motor_params, axis_params, motor_nominal, axis_nominal, config, motor_scratch, wheels, sides,
                bridge, bridge_state, v_cmd_mps, rng, logs, log_every):
    """Run ``v_cmd_mps.shape[0]`` ticks; ``v_cmd_mps[k]`` feeds tick k, whose noise row is drawn from ``rng``.

    ``rng`` is a ``numpy.random.Generator`` (numba draws the same numbers as NumPy, and advances its
    state in place, so consecutive chunks continue one stream). After every ``log_every`` ticks the motor
    state, motor diagnostics, axis state and axis diagnostics are copied into row r (r = 0, 1, ...) of the
    four arrays ``logs`` (rows beyond their length are not written).
    """
    motor_state_log, motor_diag_log, axis_state_log, axis_diag_log = logs
    n = v_cmd_mps.shape[0]
    noise = np.empty((min(log_every, NOISE_BLOCK_TICKS), 4 * motor_state.shape[0] + axis_state.shape[0]))
    to_log, r, k = log_every, 0, 0
    while k < n:
        count = min(noise.shape[0], to_log, n - k)
        for i in range(count):
            for j in range(noise.shape[1]):
                noise[i, j] = rng.standard_normal()
        run_ticks(motor_state, axis_state, delay_line, global_state, motor_diag, axis_diag, motor_input, axis_input,
                  scratch, motor_params, axis_params, motor_nominal, axis_nominal, config, motor_scratch, wheels,
                  sides, bridge, bridge_state, v_cmd_mps[k:k + count], noise[:count])
        k += count
        to_log -= count
        if to_log == 0:
            to_log = log_every
            if r < motor_state_log.shape[0]:
                motor_state_log[r] = motor_state
                motor_diag_log[r] = motor_diag
                axis_state_log[r] = axis_state
                axis_diag_log[r] = axis_diag
            r += 1

