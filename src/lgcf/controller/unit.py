"""The facility's position-loop software as one unit: what a real controller receives in, speed commands out.

Every position step t_k = k Ts the unit gets the packets that have arrived since the last step (rows of
PK_* columns, :mod:`.intake`: time of arrival, stream, sampling time, values) and the axes' readings (the
scale readings, the drives' measured speeds and, with the planar bridge, the measured skew and whether both
scales work: :data:`INPUTS`). Inside, in this order: the vision intake (frozen frames, gating, coasting, the
held frame, :mod:`.intake`), the rover estimator (:mod:`lgcf.estimation.base`: the held frame, the vision
estimator or a table given in advance), the supervisor's rover watchdog, loss-of-tracking and skew tests
(:mod:`lgcf.safety`), each axis's position controller (:mod:`lgcf.position`) or the controlled stop, and the
command limiter (:mod:`.limiter`). Out: the speed commands v(k) (m/s), the mode, the reference and the
held frame.

The unit is built from the controller's nominal parameters only and holds its whole state in arrays
(:meth:`ControllerUnit.state`): it reads nothing of the run's future or of the truth. :func:`unit_step` is
the compiled step both engines call inside their loops; :meth:`ControllerUnit.step` runs the same parts from
Python (a controller without a step kernel, such as the online MPC, runs there).
"""

from __future__ import annotations

import copy

import numpy as np
from numba import types

from ..choices import SENSORS
from ..estimation.base import ESTIMATOR_KERNEL_TYPE
from ..estimation.registry import ESTIMATORS
from ..jit import kernel
from ..mpqp.law import LAW_ARRAYS_TYPE
from ..params import AXES, FacilityParams
from ..position.base import STEP_KERNEL_TYPE
from ..position.feasibility import feasibility_events
from ..position.registry import make_controller
from ..safety.supervisor import (
    MODE_TRACK,
    SP_TS,
    SV_MODE,
    new_supervisor,
    supervise,
    supervise_skew,
    supervisor_events,
    trip_watch,
)
from ..safety.watchdog import WL_SIGMA, WL_STALE, newest_accepted_age, watch_limits, watch_step
from .intake import AX_REJECTED, PK_N, SL_N, SLOTS_PER_STEP, axis_offset, intake_config, intake_state, intake_step
from .limiter import CMD_SPEED, command_limits, limit_commands, new_command_state, stop_requests

# the axes' readings each step: scale reading per axis (m), measured speed per axis (m/s), the planar bridge's
# measured skew (m; NaN: a rigid crane) and whether both of its scales work (1.0 or 0.0)
IN_POSITION, IN_SPEED, IN_SKEW, IN_SCALES_OK = 0, 2, 4, 5
IN_N = 6
STATE_NAMES = ("intake", "estimator", "supervisor", "command")  # the unit's own state arrays, by name
INPUTS = ("crane_position_m", "trolley_position_m", "crane_speed_mps", "trolley_speed_mps", "skew_m", "scales_ok")

F1, F2 = types.Array(types.float64, 1, "C"), types.Array(types.float64, 2, "C")
# the unit's arrays as the compiled step takes them (:meth:`ControllerUnit.kernel_args`): the 1-D ones (the
# intake's configuration and state, the estimator's parameters and state, its deviations, the watchdog's limits
# and streams, the supervisor's limits and state, the stop decelerations, the axes' readings) and the 2-D ones
# (decided frame slots, held frame, reference, ages, command limits and commanded state)
U_INTAKE_CFG, U_INTAKE, U_EST_PAR, U_EST, U_SIGMA, U_WATCH, U_STREAMS, U_SUP_LIMITS, U_SUP, U_STOP, U_INPUTS = range(11)
V_SLOTS, V_HELD, V_REF, V_AGE, V_CMD_LIMITS, V_CMD = range(6)
UNIT_F1 = types.UniTuple(F1, 11)
UNIT_F2 = types.UniTuple(F2, 6)
# one axis's controller in a compiled step: its step kernel, parameters, state and law arrays
CONTROLLER_TYPES = (STEP_KERNEL_TYPE, F1, F1, LAW_ARRAYS_TYPE)


@kernel(error_model="numpy")
def unit_begin(k, t_s, packets, u1, u2, estimate):
    """Intake, estimator, watchdog and supervisor of step k at t_s (s); returns True while the axes track."""
    intake_cfg, intake_st, est_par, est_st, sigma, wl, streams, sup_limits, sup_state, _, inputs = u1
    slots, held, ref, age, _, _ = u2
    n = intake_step(intake_cfg, intake_st, packets, t_s, slots, held)
    estimate(est_par, est_st, packets, slots, n, t_s, held, ref, age, sigma)
    what, axis, value = watch_step(age, sigma, wl)
    if what >= 0:
        stale = what < age.shape[0]
        trip_watch(k, sup_state, sup_limits, streams[what] if stale else -1.0, axis, value,
                   wl[WL_STALE + what] if stale else wl[WL_SIGMA], newest_accepted_age(age, axis))
    errors = np.empty(2)
    for a in range(2):
        errors[a] = inputs[IN_POSITION + a] - ref[a, 0]
    mode = supervise(k, sup_state, sup_limits, errors)
    if np.isfinite(inputs[IN_SKEW]):
        mode = supervise_skew(k, sup_state, sup_limits, inputs[IN_SKEW], inputs[IN_SCALES_OK] != 0.0)
    return mode == MODE_TRACK


@kernel(error_model="numpy")
def unit_end(k, v_request, tracking, u1, u2, v_cmd):
    """The controlled stop's requests (once tripped) and the command limiter: v(k) into ``v_cmd``."""
    sup_limits, sup_state, stop_decel, inputs = u1[U_SUP_LIMITS], u1[U_SUP], u1[U_STOP], u1[U_INPUTS]
    cmd_limits, cmd_state = u2[V_CMD_LIMITS], u2[V_CMD]
    Ts = sup_limits[SP_TS]
    if not tracking:
        stop_requests(v_request, cmd_state, stop_decel, Ts)
    limit_commands(k, v_request, inputs[IN_SPEED:IN_SPEED + 2], cmd_limits, cmd_state, Ts, sup_state, v_cmd)


_RUN_SIGNATURE = types.none(F2, F1, F2, UNIT_F1, UNIT_F2, ESTIMATOR_KERNEL_TYPE, *CONTROLLER_TYPES, *CONTROLLER_TYPES,
                            F2, F2, F1)


@kernel(_RUN_SIGNATURE, error_model="numpy")
def unit_run(packets, delivered, inputs, u1, u2, estimate, step0, parameters0, state0, law0, step1, parameters1,
             state1, law1, commands, reference, mode):
    """The unit over recorded inputs, compiled: at step k the packets ``delivered[k]`` .. ``delivered[k + 1]``
    of ``packets`` and the axes' readings ``inputs[k]``; writes each step's commands, reference positions and
    mode."""
    v_cmd = np.empty(2)
    Ts = u1[U_SUP_LIMITS][SP_TS]
    for k in range(inputs.shape[0]):
        u1[U_INPUTS][:] = inputs[k]
        unit_step(k, k * Ts, packets[int(delivered[k]):int(delivered[k + 1])], u1, u2, estimate, step0, parameters0,
                  state0, law0, step1, parameters1, state1, law1, v_cmd)
        commands[k] = v_cmd
        reference[k] = u2[V_REF][:, 0]
        mode[k] = u1[U_SUP][SV_MODE]


@kernel(error_model="numpy")
def unit_step(k, t_s, packets, u1, u2, estimate, step0, parameters0, state0, law0, step1, parameters1, state1, law1,
              v_cmd):
    """One position step of the unit with each axis's controller a compiled step kernel (its parameters,
    state and law arrays): the speed commands v(k) (m/s) into ``v_cmd``."""
    tracking = unit_begin(k, t_s, packets, u1, u2, estimate)
    ref, cmd_state, inputs = u2[V_REF], u2[V_CMD], u1[U_INPUTS]
    v_request = np.zeros(2)
    if tracking:
        v_request[0] = step0(parameters0, state0, law0, inputs[IN_POSITION], cmd_state[0, CMD_SPEED], ref[0])
        v_request[1] = step1(parameters1, state1, law1, inputs[IN_POSITION + 1], cmd_state[1, CMD_SPEED], ref[1])
    unit_end(k, v_request, tracking, u1, u2, v_cmd)


class ControllerUnit:
    """The unit for ``controller`` on both axes (a name of :mod:`lgcf.position.registry`, or each axis's
    controller object by axis name) with the rover estimator ``estimator`` (a name of
    :data:`lgcf.estimation.base.ESTIMATORS`; ``table`` its rows for the table, ``streams`` the rover sensors
    it watches), built from the nominal ``params`` for a rover starting at rest at ``rover_start_m`` and the
    axes at ``axes_start_m`` (m). ``step`` returns the speed commands; ``reset`` restores the start."""

    def __init__(self, params: FacilityParams, controller, rover_start_m, axes_start_m,
                 estimator: str = "hold", table=None, streams: tuple = ("vision",)):
        self.params, self.Ts = params, params.position_loop.Ts
        self.controllers = [controller[axis] if isinstance(controller, dict)
                            else make_controller(controller, params, axis) for axis in AXES]
        self.spec = spec = ESTIMATORS[estimator]
        self.estimate, est_par, est_state = spec.build(params, tuple(map(float, rover_start_m)), table)
        self.streams = tuple(streams)
        cfg = intake_config(params, rover_start_m)
        sup_limits, sup_state, stop_decel = new_supervisor(params, self.Ts, len(AXES))
        # each watched stream's index in SENSORS, named by a trip; a sensor registered beyond them has no
        # staleness limit (watch_limits: inf), so it never trips
        names = np.array([float(SENSORS.index(s)) if s in SENSORS else -1.0 for s in self.streams])
        self._u1 = (cfg, intake_state(cfg), est_par, est_state, np.full(2, np.nan),
                    watch_limits(params, self.streams), names,
                    sup_limits, sup_state, stop_decel, np.zeros(IN_N))
        self._u2 = (np.zeros((SLOTS_PER_STEP, SL_N)), np.zeros((2, 2)), np.zeros((2, 3)),
                    np.full((len(self.streams), 2), np.nan), command_limits(params),
                    new_command_state(np.asarray(axes_start_m, dtype=float)))
        self._initial = copy.deepcopy((self._u1, self._u2))
        self.reset()

    def reset(self) -> None:
        """Back to the start: nothing received, the controllers' states reset."""
        for mine, start in zip((*self._u1, *self._u2), (*self._initial[0], *self._initial[1]), strict=True):
            mine[...] = start
        for c in self.controllers:
            c.reset()

    def copy(self) -> ControllerUnit:
        """An independent unit in the same state."""
        return copy.deepcopy(self)

    def state(self) -> dict:
        """The whole state as named arrays (copies): the unit's and each axis's controller's."""
        out = {n: a.copy() for n, a in zip(STATE_NAMES, self._states(), strict=True)}
        out.update({f"controller_{axis}": c.state.copy() for axis, c in zip(AXES, self.controllers, strict=True)})
        return out

    def load_state(self, state: dict) -> None:
        """Restore a :meth:`state`."""
        for name, a in zip(STATE_NAMES, self._states(), strict=True):
            a[...] = state[name]
        for axis, c in zip(AXES, self.controllers, strict=True):
            c.state[...] = state[f"controller_{axis}"]

    def _states(self) -> tuple:
        return self._u1[U_INTAKE], self._u1[U_EST], self._u1[U_SUP], self._u2[V_CMD]

    def kernel_args(self) -> tuple:
        """(unit F1 arrays, unit F2 arrays, estimator kernel) as :func:`unit_step` takes them."""
        return self._u1, self._u2, self.estimate

    def run(self, packets: np.ndarray, delivered: np.ndarray, inputs: np.ndarray) -> tuple:
        """From the start, the unit over recorded inputs (:func:`unit_run`'s; compiled where both controllers have
        a step kernel): (commands (n, 2) m/s, reference positions (n, 2) m, mode (n,))."""
        self.reset()
        n = len(inputs)
        commands, reference, mode = np.empty((n, 2)), np.empty((n, 2)), np.empty(n)
        packets = np.ascontiguousarray(np.reshape(packets, (-1, PK_N)), dtype=float)
        forms = self.compiled_forms()
        if forms is not None:
            unit_run(packets, np.asarray(delivered, dtype=float), np.ascontiguousarray(inputs, dtype=float), self._u1,
                     self._u2, self.estimate, *forms[0], *forms[1], commands, reference, mode)
            return commands, reference, mode
        for k in range(n):
            self._u1[U_INPUTS][:] = inputs[k]
            commands[k] = self.step_inputs(k, packets[int(delivered[k]):int(delivered[k + 1])])
            reference[k], mode[k] = self.reference[:, 0], self.mode
        return commands, reference, mode

    def compiled_forms(self):
        """Each axis's controller as (step kernel, parameters, state, law arrays), or None if one has no kernel."""
        forms = [c.compiled_form() for c in self.controllers]
        return None if any(f is None for f in forms) else forms

    def set_inputs(self, positions_m, speeds_mps, skew_m: float = np.nan, scales_ok: bool = True) -> None:
        """The axes' readings of this step (:data:`INPUTS`)."""
        self._u1[U_INPUTS][:] = (*positions_m, *speeds_mps, skew_m, float(scales_ok))

    def step(self, k: int, packets: np.ndarray, positions_m, speeds_mps, skew_m: float = np.nan,
             scales_ok: bool = True) -> np.ndarray:
        """Position step k (t = k Ts) with the packets that arrived since the last step (rows of PK_*) and the
        axes' readings (:data:`INPUTS`): the speed commands v(k) (m/s, per axis)."""
        self.set_inputs(positions_m, speeds_mps, skew_m, scales_ok)
        return self.step_inputs(k, np.ascontiguousarray(np.reshape(packets, (-1, PK_N)), dtype=float))

    def step_inputs(self, k: int, packets: np.ndarray, compiled: bool = True) -> np.ndarray:
        """:meth:`step` with the axes' readings already set (:meth:`set_inputs`); ``compiled=False`` calls each
        controller's ``command`` from Python even where it has a step kernel."""
        v_cmd = np.zeros(2)
        forms = self.compiled_forms()
        if compiled and forms is not None:
            unit_step(k, k * self.Ts, packets, self._u1, self._u2, self.estimate, *forms[0], *forms[1], v_cmd)
            return v_cmd
        tracking = unit_begin(k, k * self.Ts, packets, self._u1, self._u2, self.estimate)
        v_request = np.zeros(2)
        if tracking:
            inputs, cmd_state, ref = self._u1[U_INPUTS], self._u2[V_CMD], self._u2[V_REF]
            for a, c in enumerate(self.controllers):
                v_request[a] = c.command(inputs[IN_POSITION + a], cmd_state[a, CMD_SPEED], ref[a])
        unit_end(k, v_request, tracking, self._u1, self._u2, v_cmd)
        return v_cmd

    @property
    def reference(self) -> np.ndarray:
        """The reference rows [position (m), speed (m/s), acceleration (m/s^2)] per axis of the last step."""
        return self._u2[V_REF]

    @property
    def held(self) -> np.ndarray:
        """The held frame per axis (m) of the last step."""
        return self._u2[V_HELD][:, 0]

    @property
    def mode(self) -> float:
        """The supervisor's mode (:data:`lgcf.safety.supervisor.MODE_TRACK` while tracking)."""
        return float(self._u1[U_SUP][SV_MODE])

    def frames_rejected(self) -> int:
        """Vision frames rejected as outliers so far, both axes: the estimator's where it gates them itself,
        else the intake's."""
        if self.spec.rejected is not None:
            return self.spec.rejected(self._u1[U_EST_PAR], self._u1[U_EST])
        cfg, st = self._u1[U_INTAKE_CFG], self._u1[U_INTAKE]
        return int(sum(st[axis_offset(cfg, a) + AX_REJECTED] for a in range(2)))

    def events(self) -> list:
        """The supervisor's and the controllers' events so far (time-stamped)."""
        return feasibility_events(self.controllers, self.Ts, AXES) + supervisor_events(self._u1[U_SUP], self.Ts, AXES)

    def outside_feasible_steps(self) -> int:
        """Steps any controller spent outside its feasible set."""
        return sum(c.outside_feasible()[0] for c in self.controllers)
