"""Full-fidelity multi-rate closed loop of both axes (Sec. 2, Fig. 3): the compiled engine.

Rates: drive, current/speed loops and their sensors every ``drive_period_s`` (10 kHz, :mod:`.drive_kernel`),
magnetic scale every ``scale_period_s`` (1 kHz, inside the drive kernel), position loop every Ts (5 ms),
vision every 50 ms with its delay (packets delivered to the controller unit as they arrive). At the start
of each position step k (t = k Ts) the controller unit (:mod:`lgcf.controller.unit`) reads the latest scale
samples, the drives' measured speeds and the packets that have arrived, and commands v(k) (Eq. 13-18); v(k -
d) is the speed reference of the axis's drives for the next Ts (Eq. 12: omega_ref = r_g / r_w v;
:mod:`.loop`). Logs hold the state at t_k.

One position step is :func:`begin_step` (log, the axes' readings), the unit's step, then :func:`end_step`
(the command delay, drive ticks). Two drivers run it, with the same numbers for the same controller:

* :func:`closed_loop_chunk` (compiled): the unit's compiled step (:func:`lgcf.controller.unit.unit_step`),
  each axis's controller its step kernel passed as a first-class function; no Python call per step;
* the Python driver in :func:`run_closed_loop`, for a controller without a step kernel (online MPC) or on
  request (``compiled=False``): a Python loop over the position steps calling the unit's ``step_inputs``,
  around the same compiled step parts.

Noise is drawn per chunk of ``CHUNK_STEPS`` position steps from one seeded generator, so results do not
depend on which driver ran them.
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
from ..events import Event, EventKind
from ..jit import kernel
from ..layout import (
    AD_E_REGEN,
    AD_E_REGEN_RUN_PEAK,
    AD_I_BUS_PEAK,
    AD_P_REGEN_PEAK,
    AI_ACCEL_REF,
    AI_SCALE_VALID,
    AP_K,
    AP_POSITION_AXIS,
    AS_OMEGA_FILT,
    AS_POS,
    AS_POS_MEAS,
    AS_SPEED,
    CF_ACCEL_FF,
    CF_DRIVE_PERIOD_S,
    CF_SIG_OMEGA,
    CF_SIG_THETA,
    D_AXIS_INPUT,
    D_AXIS_NOMINAL,
    D_AXIS_PARAMS,
    D_AXIS_STATE,
    D_CONFIG,
    D_MOTOR_DIAG,
    D_MOTOR_STATE,
    D_WHEELS,
    DRIVE_ARRAYS_TYPE,
    MD_I2_INT,
    MD_I_PEAK,
    MD_TORQUE,
    MD_U_PEAK,
    MI_ENABLE,
    MI_ENCODER_VALID,
    MP_UDC,
    MS_ID,
    MS_IQ,
)
from ..params import AXES, FacilityParams
from ..plant import bridge as br
from ..safety.drive_faults import DriveInputs
from ..safety.faults import apply_drive_faults, drive_events
from ..sampling import first_index_at_or_after
from ..sensors.axis import noise_width
from .drive_arrays import axis_mean, build_drive, bus_window_figures
from .drive_kernel import run_ticks
from .loop import carry_commands, deliver, new_delay_line

CHUNK_STEPS = 200
# each axis's DC-bus figures at the end of a run: metrics key -> axis_diag column
BUS_FIGURES = {"regen_energy_j": AD_E_REGEN, "regen_peak_energy_j": AD_E_REGEN_RUN_PEAK,
               "regen_peak_power_w": AD_P_REGEN_PEAK, "peak_bus_current_a": AD_I_BUS_PEAK}


@kernel(error_model="numpy")
def begin_step(k, drive, logs, inputs):
    """Log the state at position step k (axis position and speed, each motor's |i|, MD_I2_INT and torque over
    the last tick, MD_TORQUE; with the planar bridge its true and measured skew x_left - x_right) and write the
    axes' readings into the unit's ``inputs`` (logged too): each axis's measured position (its scale; a planar
    bridge's mean of its end trucks' working scales; a lost scale's truck is read by odometry, for the skew),
    its drives' measured speed and the bridge's measured skew and scales."""
    ms, axs, md = drive[D_MOTOR_STATE], drive[D_AXIS_STATE], drive[D_MOTOR_DIAG]
    ap, ai = drive[D_AXIS_PARAMS], drive[D_AXIS_INPUT]
    log_pos, log_speed, _, log_current, log_i2, log_skew = logs[:6]
    n_axes = log_pos.shape[1]
    v_meas = measured_speeds(drive, n_axes)
    for a in range(n_axes):
        log_pos[k, a] = axis_mean(axs, ap, ai, a, AS_POS, False)
        log_speed[k, a] = axis_mean(axs, ap, ai, a, AS_SPEED, False)
        inputs[IN_POSITION + a] = axis_mean(axs, ap, ai, a, AS_POS_MEAS, True)
        inputs[IN_SPEED + a] = v_meas[a]
    for m in range(ms.shape[0]):
        log_current[k, m] = np.hypot(ms[m, MS_ID], ms[m, MS_IQ])
        log_i2[k, m] = md[m, MD_I2_INT]
        logs[9][k, m] = md[m, MD_TORQUE]
    inputs[IN_SKEW], inputs[IN_SCALES_OK] = np.nan, 1.0
    if drive[D_WHEELS].shape[0] > 0 and axs.shape[0] > n_axes:  # the bridge's end trucks: kernel axes 0, 1
        log_skew[k, 0] = axs[0, AS_POS] - axs[1, AS_POS]
        log_skew[k, 1] = axs[0, AS_POS_MEAS] - axs[1, AS_POS_MEAS]
        inputs[IN_SKEW] = log_skew[k, 1]
        inputs[IN_SCALES_OK] = 1.0 if ai[0, AI_SCALE_VALID] != 0.0 and ai[1, AI_SCALE_VALID] != 0.0 else 0.0
    logs[8][k] = inputs


@kernel(error_model="numpy")
def measured_speeds(drive, n_axes):
    """Each axis's speed as its drives measure it (m/s): the mean of its kernel axes' filtered motor speed,
    converted with the nominal ``AP_K`` (the command band's reference, :func:`.position_step.limit_command`)."""
    axs, ap, ai = drive[D_AXIS_STATE], drive[D_AXIS_NOMINAL], drive[D_AXIS_INPUT]
    v_meas = np.empty(n_axes)
    for a in range(n_axes):
        first = 0
        while int(ap[first, AP_POSITION_AXIS]) != a:
            first += 1
        v_meas[a] = axis_mean(axs, ap, ai, a, AS_OMEGA_FILT, False) / ap[first, AP_K]
    return v_meas


@kernel(error_model="numpy")
def drive_ticks(drive, v_from, v_cmd, noise, first, count):
    """Run ``count`` drive ticks of ``drive`` towards the speed command ``v_cmd``; tick j uses noise row
    ``first + j``.

    With the acceleration feed-forward (CF_ACCEL_FF) the speed reference ramps from ``v_from`` (the last
    command) to ``v_cmd`` over the ticks, at the acceleration the feed-forward is given (AI_ACCEL_REF);
    without it the reference steps to ``v_cmd`` and is held (the paper's speed loop).
    """
    axis_input, cfg, ap = drive[D_AXIS_INPUT], drive[D_CONFIG], drive[D_AXIS_PARAMS]
    ramp = cfg[CF_ACCEL_FF] != 0.0
    v = np.empty((count, axis_input.shape[0]))
    for g in range(axis_input.shape[0]):  # every kernel axis (a planar bridge's end trucks) follows its axis
        a = int(ap[g, AP_POSITION_AXIS])
        axis_input[g, AI_ACCEL_REF] = (v_cmd[a] - v_from[a]) / (count * cfg[CF_DRIVE_PERIOD_S]) if ramp else 0.0
        for j in range(count):
            v[j, g] = v_from[a] + (v_cmd[a] - v_from[a]) * (j + 1) / count if ramp else v_cmd[a]
    run_ticks(*drive, v, noise[first:first + count])


@kernel(error_model="numpy")
def end_step(k, v_cmd, u2, drive, delay_line, noise, first_tick, ticks, logs):
    """Log the unit's outputs of step k and run the step's ``ticks`` drive ticks (noise rows from
    ``first_tick``) towards v(k - d) from v(k - 1 - d), d = the command delay."""
    v_from, v_to = carry_commands(k, v_cmd, u2, delay_line, (logs[2], logs[6], logs[7]))
    drive_ticks(drive, v_from, v_to, noise, first_tick, ticks)


_CHUNK_SIGNATURE = types.none(
    types.int64, types.int64, types.int64, types.float64, DRIVE_ARRAYS_TYPE, F2, F2, F1, UNIT_F1, UNIT_F2,
    ESTIMATOR_KERNEL_TYPE, *CONTROLLER_TYPES, *CONTROLLER_TYPES, F2, types.UniTuple(F2, 10))


@kernel(_CHUNK_SIGNATURE, error_model="numpy")
def closed_loop_chunk(k0, n_steps, ticks, Ts, drive, noise, packets, cursor, u1, u2, estimate, step0, parameters0,
                      state0, law0, step1, parameters1, state1, law1, delay_line, logs):
    """Position steps k0 .. k0 + n_steps - 1 of the two axes with the unit compiled in the loop (its arrays
    ``u1``, ``u2``, its estimator and each axis's controller), each step followed by ``ticks`` drive ticks
    (noise rows from 0); ``logs`` = (position, speed, speed command, motor |i|, motor MD_I2_INT, skew true and
    measured, reference, held frame, the unit's inputs, motor torque)."""
    v_cmd = np.empty(2)
    for k in range(n_steps):
        kk = k0 + k
        begin_step(kk, drive, logs, u1[U_INPUTS])
        t_s = kk * Ts
        unit_step(kk, t_s, deliver(packets, cursor, t_s, Ts), u1, u2, estimate, step0, parameters0, state0, law0,
                  step1, parameters1, state1, law1, v_cmd)
        end_step(kk, v_cmd, u2, drive, delay_line, noise, k * ticks, ticks, logs)


def drive_inputs(drv) -> DriveInputs:
    """The drive arrays ``drv`` as drive faults edit them (:class:`lgcf.safety.drive_faults.DriveInputs`:
    views; made before any fault acts, it keeps their nominal values)."""
    mi, cfg = drv.motor_input, drv.config
    return DriveInputs(mi[:, MI_ENABLE], mi[:, MI_ENCODER_VALID], drv.motor_params[:, MP_UDC],
                       cfg[CF_SIG_THETA:CF_SIG_THETA + 1], cfg[CF_SIG_OMEGA:CF_SIG_OMEGA + 1],
                       drv.axis_input[:, AI_SCALE_VALID], drv.wheels, drv.sides, drv.motors_of, drv.groups_of)


class DriveFaultClock:
    """The drive faults of a run on its drive arrays ``drv`` (:func:`drive_inputs`): :meth:`advance` to a time
    applies every start and end up to it, the inputs then set from all the faults active
    (:func:`lgcf.safety.faults.apply_drive_faults`)."""

    def __init__(self, drv, params: FacilityParams, faults):
        self.inputs, self.params = drive_inputs(drv), params
        self.pending, self.active = drive_events(faults), []

    def advance(self, t_s: float) -> list[Event]:
        """Apply the starts and ends at or before ``t_s`` (s); returns their events, stamped ``t_s``."""
        log = []
        while self.pending and self.pending[0][0] <= t_s + 1e-12:
            _, fault, on = self.pending.pop(0)
            if on:
                self.active.append(fault)
            else:
                self.active.remove(fault)
            log.append(Event(t_s, EventKind.FAULT if on else EventKind.FAULT_CLEARED, fault=fault.label()))
        if log:
            apply_drive_faults(self.inputs, self.params, self.active)
        return log


def chunk_starts(n_steps: int, Ts: float, events) -> list[int]:
    """Position steps where a chunk starts: every CHUNK_STEPS and at each drive-fault event."""
    cuts = set(range(0, n_steps, CHUNK_STEPS))
    cuts.update(min(n_steps - 1, first_index_at_or_after(t, Ts)) for t, _, _ in events)
    return sorted(cuts)


def run_closed_loop(params: FacilityParams, unit, packets: np.ndarray, n_steps: int, x0: np.ndarray, seed: int,
                    pwm: str = "average", faults=(), compiled: bool = True) -> dict:
    """Simulate ``n_steps`` position steps of both axes with the controller ``unit``
    (:class:`lgcf.controller.unit.ControllerUnit`) fed ``packets`` (rows of PK_* sorted by arrival) as they
    arrive, the axes starting at rest at ``x0`` (m); drive ``faults`` (:mod:`lgcf.safety.faults`) act at their
    times. ``compiled=False`` steps the unit from Python even for controllers with a step kernel. Returns logs
    per step (``ref`` and ``held`` the unit's reference and held frame), the drive arrays' peaks, each motor's
    MD_I2_INT at every step start and at the end (``motor_i2_int_a2s``, (n_steps + 1, n_motors), A^2 s), each
    axis's DC-bus figures (``bus``, keys of BUS_FIGURES) and the time-stamped events (faults, the unit's:
    supervisor trip and standstill, steps outside a controller's feasible set)."""
    Ts = params.position_loop.Ts
    drv = build_drive(params, AXES, pwm=pwm, position0_m=x0)
    drive = drv.kernel_args()
    ticks = round(Ts / params.sensors.drive_period_s)
    n_axes, n_m = len(AXES), drv.n_motors
    unit.reset()
    u1, u2, estimate = unit.kernel_args()
    forms = unit.compiled_forms()
    compiled = compiled and forms is not None
    logs = tuple(np.zeros((n_steps, n)) for n in (n_axes, n_axes, n_axes, n_m, n_m, 2, n_axes, n_axes, IN_N, n_m))
    delay_line, cursor = new_delay_line(params, n_axes), np.zeros(1)
    packets = np.ascontiguousarray(packets, dtype=float)
    rng = np.random.default_rng([seed, 0x4452])
    width = noise_width(n_m, drv.axis_state.shape[0])
    clock = DriveFaultClock(drv, params, faults)
    starts = chunk_starts(n_steps, Ts, clock.pending)
    fault_log = []
    for k0, k1 in zip(starts, [*starts[1:], n_steps], strict=True):
        fault_log += clock.advance(k0 * Ts)
        n = k1 - k0
        noise = rng.standard_normal((n * ticks, width))
        if compiled:
            closed_loop_chunk(k0, n, ticks, Ts, drive, noise, packets, cursor, u1, u2, estimate, *forms[0], *forms[1],
                              delay_line, logs)
            continue
        for k in range(k0, k1):
            begin_step(k, drive, logs, u1[U_INPUTS])
            v_cmd = unit.step_inputs(k, deliver(packets, cursor, k * Ts, Ts), compiled)
            end_step(k, v_cmd, u2, drive, delay_line, noise, (k - k0) * ticks, ticks, logs)
    out = dict(zip(("pos", "speed", "cmd", "current"), logs[:4], strict=True))
    out["ref"], out["held"], out["inputs"], out["torque"] = logs[6], logs[7], logs[8], logs[9]
    out["outside_feasible_steps"] = unit.outside_feasible_steps()
    out["events"] = sorted(fault_log + unit.events(), key=lambda e: e.t_s)
    out["motor_current_peak_a"] = drv.motor_diag[:, MD_I_PEAK].copy()
    out["motor_voltage_peak_v"] = drv.motor_diag[:, MD_U_PEAK].copy()
    out["motor_axis"] = drv.motor_axis_names()
    out["motor_i2_int_a2s"] = np.vstack([logs[4], drv.motor_diag[:, MD_I2_INT]])
    out["bus"] = {name: {**{key: float(drv.axis_diag[drv.groups_of(name)[0], col]) for key, col in BUS_FIGURES.items()},
                         **bus_window_figures(drv.axis_diag[drv.groups_of(name)[0]])} for name in drv.axes}
    if drv.planar:
        out["skew_m"] = logs[5][:, 0].copy()
        out["skew_measured_m"] = logs[5][:, 1].copy()
        out["bridge"] = bridge_figures(drv)
    return out


def bridge_figures(drv) -> dict:
    """The planar bridge's figures at the end of a run: skew peak, flange contacts, per-wheel slip."""
    bs, wh = drv.bridge_state, drv.wheels
    names = drv.motor_axis_names()
    wheels = []
    for m in range(drv.n_motors):
        index = m - drv.motors_of(names[m]).start
        wheels.append({"axis": names[m], "motor": index, "slip_time_s": float(wh[m, br.WH_SLIP_TIME_S]),
                       "slip_peak_mps": float(wh[m, br.WH_SLIP_PEAK_MPS])})
    return {"max_skew_m": float(bs[br.BS_SKEW_PEAK_M]), "flange_contacts": int(bs[br.BS_CONTACTS]),
            "flange_contact_time_s": float(bs[br.BS_CONTACT_TIME_S]),
            "flange_force_peak_n": float(bs[br.BS_FLANGE_FORCE_PEAK_N]), "wheels": wheels}
