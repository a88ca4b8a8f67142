"""Full-fidelity multi-rate closed loop of both axes (Sec. 2, Fig. 3): the compiled engine.

Rates: drive, current/speed loops and their sensors every ``drive_period_s`` (10 kHz, :mod:`.drive_kernel`),
magnetic scale every ``scale_period_s`` (1 kHz, inside the drive kernel), position loop every Ts (5 ms),
vision every 50 ms with its delay (the reference arrays, computed before the run since vision sees only
the rover). At the start of each position step k (t = k Ts) the controller of each axis reads the latest
scale sample and the reference, returns v(k) (Eq. 13-14); :func:`limit_speed` clips it (Eq. 17-18 and the
braking bound on the commanded position), and v(k) is the speed reference of the axis's drives for the next
Ts (Eq. 12: omega_ref = r_g / r_w v). Logs hold the state at t_k.

Two drivers share the same drive ticks, so they give the same numbers for the same controller:

* :func:`closed_loop_chunk` (compiled): controllers given as arrays (``kind``, ``cp``, ``cs``), so the
  whole position step, explicit law included, runs inside numba; no Python call per step;
* :func:`run_closed_loop` with a Python :class:`PositionController` that has no compiled form (online MPC):
  a Python loop over the position steps around compiled blocks of drive ticks.

Noise is drawn per chunk of ``CHUNK_STEPS`` position steps from one seeded generator, so results do not
depend on which driver ran them.
"""

from __future__ import annotations

import numpy as np

from ..jit import kernel
from ..mpqp.law import evaluate_law
from ..params import AXES, FacilityParams
from ..position.empc import ExplicitMPC
from ..position.lqi import lqi_step
from ..position.model import command_travel_m, limit_speed
from ..position.pi import pi_step
from ..position.preview import PreviewMPC
from ..safety.faults import drive_events
from ..safety.supervisor import MODE_TRACK, new_supervisor, note_standstill, stop_speed, supervise, supervisor_events
from .drive_kernel import (
    AP_K,
    AS_ACCEL_REF,
    AS_OMEGA_FILT,
    AS_POS,
    AS_POS_MEAS,
    AS_SPEED,
    CF_ACCEL_FF,
    CF_SIG_OMEGA,
    CF_SIG_THETA,
    CF_TS,
    MP_AXIS,
    MP_UDC,
    MS_ENABLE,
    MS_ENC_VALID,
    MS_I_PEAK,
    MS_ID,
    MS_IQ,
    MS_U_PEAK,
    build_drive,
    drive_tick,
    noise_width,
)
from .kinematic import ctrl_step

KIND_PI, KIND_LQI, KIND_EMPC, KIND_PREVIEW = 0, 1, 2, 3
KINDS = {"pi": KIND_PI, "lqi": KIND_LQI}
# explicit MPC in compiled form: cp = [Ts, a_max, tol, v_max],
# cs = [last region, steps outside the feasible set, first such step (-1: none), current step]
EM_TS, EM_AMAX, EM_TOL, EM_VMAX = range(4)
EM_REGION, EM_OUTSIDE, EM_FIRST, EM_STEP = range(4)
LIM_A, LIM_V, LIM_TRAVEL, LIM_BAND = range(4)
PS_XCMD, PS_VPREV = range(2)
CHUNK_STEPS = 200


@kernel(error_model="numpy")
def explicit_step(law, cp, cs, theta, v_prev, u_offset):
    """Speed command of an explicit law: v(k-1) + (u_offset + first move of the region holding theta) Ts
    (Eq. 27, tree point location). Outside the feasible set the safe law brakes to standstill at the
    acceleration limit and ``cs[EM_OUTSIDE]`` counts the step."""
    u, r = evaluate_law(theta, law[0], law[1], law[2], law[3], law[4], law[5], law[6], law[7], law[8], law[9],
                        cp[EM_TOL])
    cs[EM_REGION] = r
    cs[EM_STEP] += 1.0
    if r < 0:
        if cs[EM_OUTSIDE] == 0.0:
            cs[EM_FIRST] = cs[EM_STEP] - 1.0
        cs[EM_OUTSIDE] += 1.0
        return v_prev - min(max(v_prev / cp[EM_TS], -cp[EM_AMAX]), cp[EM_AMAX]) * cp[EM_TS]
    # the law's hard input limit holds to its rounding (~1e-7 with soft constraints): clip that rounding
    return v_prev + min(max(u_offset + u, -cp[EM_AMAX]), cp[EM_AMAX]) * cp[EM_TS]


@kernel(error_model="numpy")
def position_step(kind, cp, cs, law, x_meas, v_prev, ref):
    """Speed command v(k) (m/s) of the compiled controller ``kind`` with parameters ``cp``, state ``cs``,
    explicit-law arrays ``law`` and reference ``ref`` = [position, speed, acceleration]: the paper's
    explicit MPC at theta = [X_u, v(k-1), X_ref], the preview MPC at theta = [X_u - p, v(k-1), v_r, a_r]."""
    if kind == KIND_PI:
        return pi_step(cp, cs, x_meas, v_prev, ref[0])
    if kind == KIND_LQI:
        return lqi_step(cp, cs, x_meas, v_prev, ref[0])
    if kind == KIND_EMPC:
        return explicit_step(law, cp, cs, np.array([x_meas, v_prev, ref[0]]), v_prev, 0.0)
    v_r = min(max(ref[1], -cp[EM_VMAX]), cp[EM_VMAX])  # as lgcf.position.preview.preview_theta
    a_r = min(max(ref[2], -cp[EM_AMAX]), cp[EM_AMAX])
    return explicit_step(law, cp, cs, np.array([x_meas - ref[0], v_prev, v_r, a_r]), v_prev, a_r)


@kernel(error_model="numpy")
def log_step(k, ms, axs, log_pos, log_speed, log_current):
    """Record axis position (m), speed (m/s) and each motor's |i| (A) at position step k."""
    for a in range(axs.shape[0]):
        log_pos[k, a] = axs[a, AS_POS]
        log_speed[k, a] = axs[a, AS_SPEED]
    for m in range(ms.shape[0]):
        log_current[k, m] = np.hypot(ms[m, MS_ID], ms[m, MS_IQ])


@kernel(error_model="numpy")
def limit_and_hold(a, v, lim, ps, Ts, axs, ap):
    """Keep v within LIM_BAND (> 0) of the drive's measured speed (position-loop anti-windup: a saturated
    drive does not let the command run away), clip it with the axis's limits on the commanded position;
    advance the commanded state; return v."""
    band = lim[a, LIM_BAND]
    if band > 0.0:
        v_meas = axs[a, AS_OMEGA_FILT] / ap[a, AP_K]
        v = min(max(v, v_meas - band), v_meas + band)
    v = limit_speed(v, ps[a, PS_VPREV], ps[a, PS_XCMD], lim[a, LIM_A], lim[a, LIM_V], lim[a, LIM_TRAVEL], Ts)
    ps[a, PS_XCMD] += v * Ts
    ps[a, PS_VPREV] = v
    return v


@kernel(error_model="numpy")
def drive_ticks(ms, mp, axs, ap, dl, gs, cfg, v_from, v_cmd, noise, first, count):
    """Run ``count`` drive ticks towards the speed command ``v_cmd``; tick j uses noise row ``first + j``.

    With the acceleration feed-forward (CF_ACCEL_FF) the speed reference ramps from ``v_from`` (the last
    command) to ``v_cmd`` over the ticks, at the acceleration the feed-forward is given; without it the
    reference steps to ``v_cmd`` and is held (the paper's speed loop).
    """
    ramp = cfg[CF_ACCEL_FF] != 0.0
    v = v_cmd.copy()
    for a in range(axs.shape[0]):
        axs[a, AS_ACCEL_REF] = (v_cmd[a] - v_from[a]) / (count * cfg[CF_TS]) if ramp else 0.0
    for j in range(count):
        if ramp:
            for a in range(axs.shape[0]):
                v[a] = v_from[a] + (v_cmd[a] - v_from[a]) * (j + 1) / count
        drive_tick(ms, mp, axs, ap, dl, gs, cfg, v, noise[first + j])


@kernel(error_model="numpy")
def supervised_step(kk, axs, ref, sv, sp, errors):
    """Run the supervisor at step kk on the scale readings; returns True while the axes track."""
    for a in range(axs.shape[0]):
        errors[a] = axs[a, AS_POS_MEAS] - ref[kk, a, 0]
    return supervise(kk, sv, sp, errors) == MODE_TRACK


@kernel(error_model="numpy")
def closed_loop_chunk(k0, n_steps, tps, Ts, ms, mp, axs, ap, dl, gs, cfg, noise, ref, kinds, cp, cs, law0, law1,
                      lim, ps, sv, sp, a_stop, log_pos, log_speed, log_cmd, log_current):
    """Position steps k0 .. k0 + n_steps - 1, each followed by ``tps`` drive ticks (noise rows from 0);
    ``law0``/``law1``: explicit-law arrays of axis 0/1 (placeholders for other controllers); ``sv``/``sp``
    the supervisor's state and parameters, ``a_stop`` each axis's controlled-stop deceleration."""
    n_a = axs.shape[0]
    v = np.empty(n_a)
    v_from = np.empty(n_a)
    errors = np.empty(n_a)
    for k in range(n_steps):
        v_from[:] = ps[:, PS_VPREV]
        kk = k0 + k
        log_step(kk, ms, axs, log_pos, log_speed, log_current)
        tracking = supervised_step(kk, axs, ref, sv, sp, errors)
        for a in range(n_a):
            if tracking:
                law = law0 if a == 0 else law1
                u = position_step(kinds[a], cp[a], cs[a], law, axs[a, AS_POS_MEAS], ps[a, PS_VPREV], ref[kk, a])
            else:
                u = stop_speed(ps[a, PS_VPREV], a_stop[a], Ts)
            v[a] = limit_and_hold(a, u, lim, ps, Ts, axs, ap)
            log_cmd[kk, a] = v[a]
        note_standstill(kk, sv, v)
        drive_ticks(ms, mp, axs, ap, dl, gs, cfg, v_from, v, noise, k * tps, tps)


def apply_drive_fault(drv, params: FacilityParams, fault, on: bool) -> None:
    """Change the drive arrays as ``fault`` starts (``on``) or ends (:mod:`lgcf.safety.faults`)."""
    ms, mp, _, _, _, _, cfg = drv.kernel_args()
    s = params.sensors
    if fault.kind == "encoder_burst":
        factor = fault.factor if on else 1.0
        cfg[CF_SIG_THETA] = s.encoder_angle_noise_rad * factor
        cfg[CF_SIG_OMEGA] = s.encoder_speed_noise_radps * factor
    elif fault.kind == "bus_sag":
        for m, name in enumerate(drv.axes[int(a)] for a in mp[:, MP_AXIS]):
            mp[m, MP_UDC] = params.axis(name).motor.dc_bus_v * ((1.0 - fault.fraction) if on else 1.0)
    else:
        m = drv.motors_of(fault.axis)[fault.motor]
        ms[m, MS_ENC_VALID if fault.kind == "encoder_loss" else MS_ENABLE] = 0.0


def chunk_starts(n_steps: int, Ts: float, events) -> list[int]:
    """Position steps where a chunk starts: every CHUNK_STEPS and at each drive-fault event."""
    cuts = set(range(0, n_steps, CHUNK_STEPS))
    cuts.update(min(n_steps - 1, int(np.ceil(t / Ts - 1e-9))) for t, _, _ in events)
    return sorted(cuts)


def _compiled_form(controller):
    """(kind, cp, cs, law arrays) if ``controller`` has a compiled form, else None."""
    explicit_kind = (KIND_EMPC if isinstance(controller, ExplicitMPC)
                     else KIND_PREVIEW if isinstance(controller, PreviewMPC) and controller.explicit else None)
    if explicit_kind is not None:
        cp = np.array([controller.Ts, controller.axis.accel_limit_mps2, controller.tol,
                       controller.axis.speed_limit_mps])
        return explicit_kind, cp, np.array([-1.0, 0.0, -1.0, 0.0]), controller.law.kernel_args()
    kind = KINDS.get(getattr(controller, "kind", None))
    return None if kind is None else (kind, controller.cp, controller.cs, None)


def _placeholder_law():
    """Explicit-law arrays of the right types for an axis without an explicit law (never evaluated)."""
    f, i = np.zeros((1, 3)), np.zeros(1, dtype=np.int64)
    return f, np.zeros(1), np.zeros((1, 2), dtype=np.int64), i, i, i, f, np.zeros(1), f, np.zeros(1)


def run_closed_loop(params: FacilityParams, controllers: dict, ref: np.ndarray, x0: np.ndarray, seed: int,
                    pwm: str = "average", faults=()) -> dict:
    """Simulate ``ref.shape[0]`` position steps of both axes; ``ref[k, a]`` is the reference [position (m),
    speed (m/s), acceleration (m/s^2)] of axis a at step k and ``x0`` the initial positions (m); drive
    ``faults`` (:mod:`lgcf.safety.faults`) act at their times. Returns logs per step, the drive arrays'
    peaks and the time-stamped events (faults, supervisor trip and standstill)."""
    Ts = params.position_loop.Ts
    drv = build_drive(params, AXES, pwm=pwm)
    ms, mp, axs, ap, dl, gs, cfg = drv.kernel_args()
    axs[:, AS_POS] = x0
    axs[:, AS_POS_MEAS] = x0
    tps = round(Ts / params.sensors.drive_period_s)
    n_steps, n_axes, n_m = ref.shape[0], len(AXES), drv.n_motors
    ctrl = [controllers[name] for name in AXES]
    for c in ctrl:
        c.reset()
    forms = [_compiled_form(c) for c in ctrl]
    compiled = all(f is not None for f in forms)
    lim = np.array([[params.axis(n).accel_limit_mps2, params.axis(n).speed_limit_mps,
                     command_travel_m(params.axis(n)), params.position_loop.command_band_mps] for n in AXES])
    ps = np.zeros((n_axes, 2))
    ps[:, PS_XCMD] = x0
    sp, sv, a_stop = new_supervisor(params, Ts, n_axes)
    logs = {k: np.zeros((n_steps, n_axes)) for k in ("pos", "speed", "cmd")}
    logs["current"] = np.zeros((n_steps, n_m))
    rng = np.random.default_rng([seed, 0x4452])
    width = noise_width(n_m, n_axes)
    if compiled:
        kinds = np.array([f[0] for f in forms], dtype=np.int64)
        cp = np.zeros((n_axes, max(len(f[1]) for f in forms)))
        cs = np.zeros((n_axes, max(len(f[2]) for f in forms)))
        for a, f in enumerate(forms):
            cp[a, : len(f[1])] = f[1]
            cs[a, : len(f[2])] = f[2]
        laws = [f[3] if f[3] is not None else _placeholder_law() for f in forms]
    events = drive_events(faults)
    starts = chunk_starts(n_steps, Ts, events)
    fault_log = []
    v = np.zeros(n_axes)
    errors = np.zeros(n_axes)
    for k0, k1 in zip(starts, [*starts[1:], n_steps], strict=True):
        while events and events[0][0] <= k0 * Ts + 1e-12:
            _, fault, on = events.pop(0)
            apply_drive_fault(drv, params, fault, on)
            fault_log.append({"t_s": k0 * Ts, "event": "fault" if on else "fault cleared", "fault": fault.label()})
        n = k1 - k0
        noise = rng.standard_normal((n * tps, width))
        if compiled:
            closed_loop_chunk(k0, n, tps, Ts, ms, mp, axs, ap, dl, gs, cfg, noise, ref, kinds, cp, cs, laws[0],
                              laws[1], lim, ps, sv, sp, a_stop, logs["pos"], logs["speed"], logs["cmd"],
                              logs["current"])
            continue
        for k in range(k0, k1):
            v_from = ps[:, PS_VPREV].copy()
            log_step(k, ms, axs, logs["pos"], logs["speed"], logs["current"])
            tracking = supervised_step(k, axs, ref, sv, sp, errors)
            for a, c in enumerate(ctrl):
                u = (ctrl_step(c, axs[a, AS_POS_MEAS], ps[a, PS_VPREV], ref[k, a]) if tracking
                     else stop_speed(ps[a, PS_VPREV], a_stop[a], Ts))
                v[a] = limit_and_hold(a, u, lim, ps, Ts, axs, ap)
                logs["cmd"][k, a] = v[a]
            note_standstill(k, sv, v)
            drive_ticks(ms, mp, axs, ap, dl, gs, cfg, v_from, v, noise, (k - k0) * tps, tps)
    logs["outside_feasible_steps"] = (
        int(sum(cs[a, EM_OUTSIDE] for a, f in enumerate(forms) if f[0] >= KIND_EMPC)) if compiled else 0)
    law_log = [{"t_s": cs[a, EM_FIRST] * Ts, "event": "explicit law outside its feasible set: safe law",
                "axis": AXES[a], "steps": int(cs[a, EM_OUTSIDE])}
               for a, f in enumerate(forms) if compiled and f[0] >= KIND_EMPC and cs[a, EM_OUTSIDE] > 0]
    logs["events"] = sorted(fault_log + law_log + supervisor_events(sv, Ts, AXES), key=lambda e: e["t_s"])
    logs["motor_current_peak_a"] = ms[:, MS_I_PEAK].copy()
    logs["motor_voltage_peak_v"] = ms[:, MS_U_PEAK].copy()
    logs["motor_axis"] = [drv.axes[int(a)] for a in mp[:, MP_AXIS]]
    return logs
