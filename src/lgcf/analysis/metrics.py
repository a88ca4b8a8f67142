"""Tracking-error measures and the error impact factors of Eq. 35-40.

dP_x = X_u - X_r, dP_y = Y_u - Y_r (crane/trolley position minus the rover's true position, m) and
dP = sqrt(dP_x^2 + dP_y^2) (Sec. 5). With the lifting point H (10 m) above the rover:

    eps_h = dF_h / F_DP = (c G dP / H) / (u_DP w G) = c dP / (H u_DP w)     (Eq. 35, 37, 39)
    eps_v = dF_v / F_C  = 1 - cos(atan(dP / H))                             (Eq. 36, 38, 40)

with c = 5/6 the compensated fraction, u_DP = 0.8 and w = 1/6 the wheel-load fraction, so eps_h = 0.625 dP.
The paper's Eq. 41 (eps_h < 0.125 at dP = 0.2 m) follows; its Eq. 42 (eps_v < 0.00045) does not:
1 - cos(atan(0.02)) = 2.0e-4 (0.00045 would need dP = 0.30 m). lgcf computes Eq. 40 as written.
"""

from __future__ import annotations

import numpy as np

from ..params import AxisParams, RoverParams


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


def constraint_violations(position_m, speed_mps, speed_cmd_mps, Ts: float, axis: AxisParams,
                          rel_tol: float = 1e-9) -> dict:
    """Samples where the axis exceeds its travel or speed limit, or the position loop's command exceeds the
    acceleration limit (Eq. 17-18 constrain the model's input u = (v(k) - v(k-1)) / Ts).

    Position and speed are the axis's own (at drive fidelity the physical ones); the acceleration is the
    backward difference of the speed commands (spaced Ts, s), starting from rest.
    """
    x = np.asarray(position_m, dtype=float)
    v = np.asarray(speed_mps, dtype=float)
    a = np.diff(np.asarray(speed_cmd_mps, dtype=float), prepend=0.0) / Ts
    tol = 1.0 + rel_tol
    return {
        "position": int(np.count_nonzero(np.abs(x) > axis.travel_m * tol)),
        "speed": int(np.count_nonzero(np.abs(v) > axis.speed_limit_mps * tol)),
        "accel": int(np.count_nonzero(np.abs(a) > axis.accel_limit_mps2 * tol)),
    }


def summarize(signals: dict, params) -> dict:
    """The paper's error measures of a run: per axis and combined max/RMS dP, eps_h and eps_v at max dP,
    constraint-violation counts (per axis and kind, and their total ``constraint_violations``)."""
    Ts = float(signals["t_s"][1] - signals["t_s"][0])
    out = {}
    total = 0
    for name in ("crane", "trolley"):
        axis = params.axis(name)
        stats = error_stats(signals[f"{name}_error_m"])
        viol = constraint_violations(signals[f"{name}_position_m"], signals[f"{name}_speed_mps"],
                                     signals[f"{name}_speed_cmd_mps"], Ts, axis)
        total += sum(viol.values())
        out[name] = {
            "max_error_m": stats["max_m"],
            "rms_error_m": stats["rms_m"],
            "peak_speed_mps": float(np.max(np.abs(signals[f"{name}_speed_mps"]))),
            "peak_accel_mps2": float(np.max(np.abs(np.diff(signals[f"{name}_speed_mps"]))) / Ts),
            "violations": viol,
        }
    combined = error_stats(signals["error_m"])
    out.update(
        max_error_m=combined["max_m"],
        rms_error_m=combined["rms_m"],
        eps_h=float(eps_h(combined["max_m"], params.rover)),
        eps_v=float(eps_v(combined["max_m"], params.rover)),
        constraint_violations=total,
    )
    return out


def drive_limits_summary(current_peak_a, voltage_peak_v, motor_axes, params, rel_tol: float = 1e-9) -> dict:
    """Peak stator current and voltage magnitudes over all motors and ticks, and the number of motors whose
    peak exceeded the Eq. 7 limits sqrt(2) I_N and Udc / sqrt(3)."""
    over = 0
    for i_pk, u_pk, name in zip(current_peak_a, voltage_peak_v, motor_axes, strict=True):
        motor = params.axis(name).motor
        over += int(i_pk > motor.current_limit_a * (1 + rel_tol))
        over += int(u_pk > motor.voltage_limit_v * (1 + rel_tol))
    return {"peak_motor_current_a": float(np.max(current_peak_a)),
            "peak_motor_voltage_v": float(np.max(voltage_peak_v)), "eq7_violations": over}
