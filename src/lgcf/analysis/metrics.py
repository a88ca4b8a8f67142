"""Tracking-error measures and the error impact factors of Eq. 35-40.

dP_x = X_u - X_r, dP_y = Y_u - Y_r (crane/trolley position minus the rover's true position, m) and
dP = sqrt(dP_x^2 + dP_y^2) (Sec. 5). With the lifting point H (10 m) above the rover:

    eps_h = dF_h / F_DP = (c G dP / H) / (u_DP w G) = c dP / (H u_DP w)     (Eq. 35, 37, 39)
    eps_v = dF_v / F_C  = 1 - cos(atan(dP / H))                             (Eq. 36, 38, 40)

with c = 5/6 the compensated fraction, u_DP = 0.8 and w = 1/6 the wheel-load fraction, so eps_h = 0.625 dP.
The paper's Eq. 41 (eps_h < 0.125 at dP = 0.2 m) follows; its Eq. 42 (eps_v < 0.00045) does not:
1 - cos(atan(0.02)) = 2.0e-4 (0.00045 would need dP = 0.30 m). lgcf computes Eq. 40 as written.

Limits (Eq. 17-18, the field) are counted on two bases (docs/duty.md, "Limits on two bases"): on the
position loop's command, up to rounding (:func:`command_violations`), and on the physical axis, past the
magnetic scale's noise and the drive's rated overshoot (:func:`axis_violations`).

Actuator duty (docs/duty.md): the fraction of position steps commanded at the acceleration limit, the axes'
RMS jerk and acceleration excursions at every fidelity; at drive fidelity also each motor's RMS current and
worst thermal load (:func:`motor_duty`) and each axis's DC-bus figures per drive tick and over moving windows
(:mod:`lgcf.plant.tick`).
"""

from __future__ import annotations

import numpy as np

from ..params import AxisParams, RoverParams

# a value counts as beyond its limit only past limit x (1 + LIMIT_REL_TOL): the rounding of a value held at it
LIMIT_REL_TOL = 1e-9


def eps_h(dP_m, rover: RoverParams):
    """Horizontal error impact factor (Eq. 39): drawbar-pull error over maximum drawbar pull."""
    dP = np.abs(np.asarray(dP_m, dtype=float))
    return rover.compensated_fraction * dP / rover.cable_height_m / (
        rover.drawbar_pull_factor * rover.wheel_load_fraction
    )


def eps_v(dP_m, rover: RoverParams):
    """Vertical error impact factor (Eq. 40): compensation-force error over F_C."""
    dP = np.abs(np.asarray(dP_m, dtype=float))
    return 1.0 - np.cos(np.arctan(dP / rover.cable_height_m))


def error_stats(err_m: np.ndarray) -> dict:
    """Max |e| and RMS of an error signal (m)."""
    e = np.asarray(err_m, dtype=float)
    return {"max_m": float(np.max(np.abs(e))), "rms_m": float(np.sqrt(np.mean(e * e)))}


def command_violations(position_m, speed_cmd_mps, Ts: float, axis: AxisParams,
                       rel_tol: float = LIMIT_REL_TOL) -> dict:
    """Position steps where the position loop's command exceeds a limit of Eq. 17-18 (the command basis):
    the position it plans, X(k) + Ts v(k) (Eq. 12), beyond the travel; the speed command v(k) beyond the
    speed limit; the commanded acceleration (v(k) - v(k-1)) / Ts (backward differences from rest, spaced Ts,
    s) beyond a_max. A command is a computed number: it counts past limit x (1 + ``rel_tol``), its rounding."""
    x = np.asarray(position_m, dtype=float)
    v = np.asarray(speed_cmd_mps, dtype=float)
    a = np.diff(v, prepend=0.0) / Ts
    tol = 1.0 + rel_tol
    return {
        "position": int(np.count_nonzero(np.abs(x + Ts * v) > axis.travel_m * tol)),
        "speed": int(np.count_nonzero(np.abs(v) > axis.speed_limit_mps * tol)),
        "accel": int(np.count_nonzero(np.abs(a) > axis.accel_limit_mps2 * tol)),
    }


def axis_violations(position_m, speed_mps, Ts: float, axis: AxisParams, position_tol_m: float,
                    overshoot: float) -> dict:
    """Position steps where the physical axis exceeds a limit (the axis basis): its position beyond the travel
    by more than ``position_tol_m`` (m: what its position measurement resolves), its speed beyond the speed
    limit and its own acceleration (forward differences of its speed, spaced Ts, s; the quantity of
    ``peak_accel_mps2``) beyond a_max, each by more than the drive's rated ``overshoot`` (a fraction of the
    limit)."""
    x = np.asarray(position_m, dtype=float)
    v = np.asarray(speed_mps, dtype=float)
    a = axis_accel_mps2(v, Ts)
    tol = 1.0 + overshoot
    return {
        "position": int(np.count_nonzero(np.abs(x) > axis.travel_m + position_tol_m)),
        "speed": int(np.count_nonzero(np.abs(v) > axis.speed_limit_mps * tol)),
        "accel": int(np.count_nonzero(np.abs(a) > axis.accel_limit_mps2 * tol)),
    }


def accel_limit_fraction(speed_cmd_mps, Ts: float, accel_limit_mps2: float, rel_tol: float = 1e-6) -> float:
    """Fraction of position steps whose commanded acceleration (v(k) - v(k-1)) / Ts (from rest, spaced Ts, s)
    is at the limit: |a| >= (1 - ``rel_tol``) ``accel_limit_mps2``."""
    a = np.diff(np.asarray(speed_cmd_mps, dtype=float), prepend=0.0) / Ts
    return float(np.mean(np.abs(a) >= accel_limit_mps2 * (1.0 - rel_tol)))


def axis_accel_mps2(speed_mps, Ts: float) -> np.ndarray:
    """The axis's own acceleration between position steps (m/s^2): forward differences of its speed."""
    return np.diff(np.asarray(speed_mps, dtype=float)) / Ts


def rms_jerk_mps3(speed_mps, Ts: float) -> float:
    """RMS of the axis's jerk (m/s^3): second differences of its speed sampled every Ts (s), over Ts^2."""
    j = np.diff(np.asarray(speed_mps, dtype=float), n=2) / (Ts * Ts)
    return float(np.sqrt(np.mean(j * j))) if j.size else 0.0


THERMAL_WINDOW_S = 60.0  # sliding window of the I^2 t load (s); the run's duration if shorter


def motor_duty(i2_int_a2s, Ts: float, rated_current_a: float, window_s: float = THERMAL_WINDOW_S) -> dict:
    """RMS phase current and worst thermal load of one motor from the running integral of |i_dq|^2 sampled
    every Ts (s) from the run's start to its end (``i2_int_a2s``, A^2 s, first entry 0).

    |i_dq| is the phase-current amplitude, so the phase RMS current over T is sqrt(int |i_dq|^2 dt / (2 T)).
    The thermal load is the largest mean of I_rms^2 over a sliding window of ``window_s`` (the run if
    shorter), over I_N^2 (``rated_current_a``, Table 1): 1 is the rated current's heating.
    """
    c = np.asarray(i2_int_a2s, dtype=float)
    n = c.size - 1
    w = max(1, min(n, round(window_s / Ts)))
    window_mean = np.max(c[w:] - c[:-w]) / (2.0 * w * Ts)
    return {"rms_current_a": float(np.sqrt(c[-1] / (2.0 * n * Ts))),
            "thermal_load": float(window_mean / rated_current_a**2), "window_s": w * Ts}


def summarize(signals: dict, params) -> dict:
    """The paper's error measures of a run: per axis and combined max/RMS dP, eps_h and eps_v at max dP, and
    the limits counted on two bases (docs/duty.md): per axis ``violations`` on the position loop's command
    (:func:`command_violations`; their total ``constraint_violations``: the limits of Eq. 17-18 the position
    loop must respect) and ``violations_axis`` on the physical axis (:func:`axis_violations`, position within
    the magnetic scale's noise ``sensors.scale_noise_m``, speed and acceleration within the drive's rated
    overshoot ``drive.rated_overshoot``; their total ``constraint_violations_axis``); and per axis the duty
    figures of every fidelity: the fraction of steps commanded at the acceleration limit, the RMS jerk and
    ``accel_excursions_axis`` (``violations_axis["accel"]``)."""
    Ts = float(signals["t_s"][1] - signals["t_s"][0])
    out = {}
    total = total_axis = 0
    for name in ("crane", "trolley"):
        axis = params.axis(name)
        stats = error_stats(signals[f"{name}_error_m"])
        position, speed = signals[f"{name}_position_m"], signals[f"{name}_speed_mps"]
        viol = command_violations(position, signals[f"{name}_speed_cmd_mps"], Ts, axis)
        physical = axis_violations(position, speed, Ts, axis, params.sensors.scale_noise_m,
                                   params.drive.rated_overshoot)
        total += sum(viol.values())
        total_axis += sum(physical.values())
        out[name] = {
            "max_error_m": stats["max_m"],
            "rms_error_m": stats["rms_m"],
            "peak_speed_mps": float(np.max(np.abs(speed))),
            "peak_accel_mps2": float(np.max(np.abs(np.diff(speed))) / Ts),
            "violations": viol,
            "violations_axis": physical,
            "accel_limit_fraction": accel_limit_fraction(signals[f"{name}_speed_cmd_mps"], Ts, axis.accel_limit_mps2),
            "rms_jerk_mps3": rms_jerk_mps3(speed, Ts),
            "accel_excursions_axis": physical["accel"],
        }
    combined = error_stats(signals["error_m"])
    out.update(
        max_error_m=combined["max_m"],
        rms_error_m=combined["rms_m"],
        eps_h=float(eps_h(combined["max_m"], params.rover)),
        eps_v=float(eps_v(combined["max_m"], params.rover)),
        constraint_violations=total,
        constraint_violations_axis=total_axis,
    )
    return out


def drive_limits_summary(current_peak_a, voltage_peak_v, motor_axes, params, rel_tol: float = LIMIT_REL_TOL) -> dict:
    """Peak stator current and voltage magnitudes over all motors and ticks, and the number of motors whose
    peak exceeded the Eq. 7 limits sqrt(2) I_N and Udc / sqrt(3)."""
    over = 0
    for i_pk, u_pk, name in zip(current_peak_a, voltage_peak_v, motor_axes, strict=True):
        motor = params.axis(name).motor
        over += int(i_pk > motor.current_limit_a * (1 + rel_tol))
        over += int(u_pk > motor.voltage_limit_v * (1 + rel_tol))
    return {"peak_motor_current_a": float(np.max(current_peak_a)),
            "peak_motor_voltage_v": float(np.max(voltage_peak_v)), "eq7_violations": over}


def drive_duty_summary(i2_int_a2s, bus: dict, motor_axes, Ts: float, params,
                       window_s: float = THERMAL_WINDOW_S) -> dict:
    """Per axis: each motor's RMS phase current (A) and thermal load (:func:`motor_duty`) in motor order,
    the rated current I_N (A) and the axis's DC-bus figures ``bus[axis]`` (energy returned in all and in
    the longest braking, J; peak regenerated power, W; peak bus current, A); and the window used (s)."""
    c = np.asarray(i2_int_a2s, dtype=float)
    out: dict = {name: {"motor_rms_current_a": [], "motor_thermal_load": [],
                        "rated_current_a": params.axis(name).motor.rated_current_a, **bus[name]}
                 for name in dict.fromkeys(motor_axes)}
    window = window_s
    for m, name in enumerate(motor_axes):
        duty = motor_duty(c[:, m], Ts, out[name]["rated_current_a"], window_s)
        out[name]["motor_rms_current_a"].append(duty["rms_current_a"])
        out[name]["motor_thermal_load"].append(duty["thermal_load"])
        window = duty["window_s"]
    out["thermal_window_s"] = window
    return out
