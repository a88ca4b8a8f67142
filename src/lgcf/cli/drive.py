"""``lgcf drive``: a drive-only run of one axis for tuning the inner loops (speed, dq currents, voltages).

Prints a summary (JSON with ``--json``) with ``final_speed_rpm``, ``iq_a``, ``id_a`` (per motor: means over
the last ``--window`` seconds and over all the axis's motors), ``max_current_a`` and ``max_voltage_v``
(peaks over all the axis's motors, to compare with the Eq. 7 limits); writes ``drive.png`` (speed, dq
currents, voltages, torque), ``drive_signals.npz`` and ``drive_summary.json`` as one output set
(:func:`lgcf.fileio.output_set`) into ``--out DIR``, by default ./out like ``lgcf simulate``, and like it never
over an earlier run's files unless ``--force``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..choices import PWM_MODES, SUMMARY_WINDOW_S
from ..errors import LgcfError
from ..fields import SEED, check, declared, num, within
from ..params.schema import AXES, with_values
from .common import (
    add_config_option,
    add_force_option,
    check_options,
    declared_option,
    output_dir,
    params_from_args,
    print_json,
    refuse_earlier_run,
)

if TYPE_CHECKING:
    import numpy as np

    from ..sim.drive_run import DriveRun

RPM_PER_RADPS = 60 / (2 * math.pi)
OUTPUT_NAMES = ("drive_signals.npz", "drive.png", "drive_summary.json")


@dataclass(frozen=True)
class DriveOptions:
    """The numeric options of ``lgcf drive`` with their defaults and ranges (docs/limits.md); the load torque
    is bounded further by what the axis's motors hold (:func:`_check_load`), the duration by one drive period."""

    duration: float = num(6.0, 0, 3600, unit="s", lo_open=True)
    load_torque: float = num(0.0, -1e4, 1e4, unit="N m")
    window: float = num(SUMMARY_WINDOW_S, 0, 3600, unit="s", lo_open=True)


OPTIONS = declared(DriveOptions)


def register(subparsers) -> None:
    p = subparsers.add_parser("drive", help="drive-only run of one axis (PMSM vector control, SVPWM)")
    add_config_option(p)
    p.add_argument("--axis", choices=AXES, default="crane", help="the axis whose drives run (default crane)")
    p.add_argument("--speed-profile", default="step", metavar="{step,ramp,FILE.csv}",
                   help="step or ramp to --speed, or a CSV with header t_s,speed_mps (axis speed)")
    p.add_argument("--speed", type=float, default=None, metavar="MPS",
                   help="target axis speed for step/ramp, m/s (default: the axis's design speed)")
    p.add_argument("--load-torque", type=float, default=DriveOptions.load_torque, metavar="NM",
                   help="external load torque at each motor shaft, N m (opposes positive speed)")
    p.add_argument("--pwm", choices=PWM_MODES, default="average",
                   help="inverter model: period-average voltage or switching SVPWM (default average)")
    p.add_argument("--no-field-weakening", action="store_true", help="keep i_d* = 0 at every speed")
    p.add_argument("--duration", type=float, default=DriveOptions.duration, metavar="S",
                   help="simulated time, s (default 6)")
    p.add_argument("--seed", type=declared_option("--seed", SEED), default=0,
                   help="seed of the sensor noise")
    p.add_argument("--window", type=float, default=DriveOptions.window, metavar="S",
                   help="the summary's means are over the last S seconds and all the axis's motors (default 1)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--out", default="out", metavar="DIR",
                   help="write figure, signals and summary here (default ./out, like lgcf simulate)")
    add_force_option(p)
    p.set_defaults(func=run)


def _check_args(args) -> None:
    from ..sim.drive_run import PROFILES

    check_options(args, DriveOptions)
    if args.speed_profile not in PROFILES and not Path(args.speed_profile).suffix.lower() == ".csv":
        raise LgcfError(f"--speed-profile = {args.speed_profile!r}: must be step, ramp or a .csv file")


def _check_load(params, axis: str, load_nm: float) -> None:
    """Refuse a load torque beyond what the axis's drives can hold: the motor's torque at the drive's
    current limit (k_t x margin x sqrt(2) I_N). A larger load turns the motor backwards with nothing to stop
    it (millions of rpm, currents far beyond the limit): not a run that tells anything about the drive."""
    m = params.axis(axis).motor
    hold = m.torque_constant_nm_per_a * m.current_limit_a * params.drive.current_limit_margin
    why = f"the most a {axis} motor holds at its drive's current limit; a larger load overruns the axis"
    check("--load-torque", load_nm, within(OPTIONS["load_torque"], -hold, hold, why))


def run(args) -> int:
    from ..sim.drive_run import profile_command, run_drive

    _check_args(args)
    params = params_from_args(args)
    out = output_dir(args.out, files=OUTPUT_NAMES)
    if args.no_field_weakening:
        params = with_values(params, {"drive.field_weakening": 0})
    _check_load(params, args.axis, args.load_torque)
    cmd = profile_command(params, args.axis, args.speed_profile, args.duration, args.speed)
    refuse_earlier_run(out, OUTPUT_NAMES, args.force)
    log_every = max(1, len(cmd) // 20000)
    result = run_drive(params, cmd[:, None], axes=(args.axis,), pwm=args.pwm, seed=args.seed,
                       load_torque_nm=args.load_torque, log_every=log_every)
    summary = result.summary(args.axis, args.window)
    summary["field_weakening"] = bool(params.drive.field_weakening)
    summary["load_torque_nm"] = args.load_torque
    summary["speed_profile"] = args.speed_profile
    summary["files"] = [str(p) for p in write_outputs(out, result, summary)]
    if args.json:
        print_json(summary)
    else:
        print(f"means over the last {summary['window_s']:.6g} s and all {args.axis} motors")
        for key in ("final_speed_rpm", "final_speed_mps", "iq_a", "id_a", "max_current_a", "current_limit_a",
                    "max_voltage_v", "voltage_limit_v", "realtime_factor"):
            print(f"{key:20s} {summary[key]:.6g}")
    return 0


def write_outputs(out: Path, result: DriveRun, summary: dict) -> list[Path]:
    """Signals (npz), figure and summary (JSON) as one output set in ``out``; their final paths."""
    from ..fileio import atomic_write, atomic_write_text, json_text, output_set

    signals = drive_signals(result)
    with output_set(out, "lgcf drive") as staged:
        npz, png, summary_json = (staged.staging / name for name in OUTPUT_NAMES)
        atomic_write(npz, lambda tmp: _save_npz(tmp, signals))
        atomic_write(png, lambda tmp: _plot(tmp, signals, summary))
        atomic_write_text(summary_json, json_text(summary))
    return [out / name for name in OUTPUT_NAMES]


def drive_signals(result: DriveRun) -> dict[str, np.ndarray]:
    """Logged signals of motor 1 and the axis, named with their units."""
    from .. import layout as ly

    return {
        "t_s": result.t_s,
        "speed_command_mps": result.v_cmd_mps[:, 0],
        "speed_mps": result.axis_state(ly.AS_SPEED),
        "motor_speed_rpm": result.axis_state(ly.AS_OMEGA) * RPM_PER_RADPS,
        "id_a": result.motor_state(ly.MS_ID),
        "iq_a": result.motor_state(ly.MS_IQ),
        "id_ref_a": result.axis_diag(ly.AD_ID_REF),
        "iq_ref_a": result.axis_diag(ly.AD_IQ_REF),
        "ud_v": result.motor_diag(ly.MD_UD_REF),
        "uq_v": result.motor_diag(ly.MD_UQ_REF),
        "torque_nm": result.motor_diag(ly.MD_TORQUE),
        "traction_force_n": result.axis_diag(ly.AD_F_TRACTION),
        "slipping": result.axis_state(ly.AS_SLIP),
    }


def _save_npz(tmp: str, signals: dict) -> None:
    import numpy as np

    with open(tmp, "wb") as fh:
        np.savez(fh, **signals)


def _plot(tmp: str, s: dict, summary: dict) -> None:
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
    t = s["t_s"]
    ax[0].plot(t, s["speed_command_mps"], "k--", label="command")
    ax[0].plot(t, s["speed_mps"], label="axis")
    ax[0].set_ylabel("speed (m/s)")
    ax[1].plot(t, s["id_a"], label="i_d")
    ax[1].plot(t, s["iq_a"], label="i_q")
    ax[1].plot(t, s["id_ref_a"], ":", label="i_d*")
    ax[1].plot(t, s["iq_ref_a"], ":", label="i_q*")
    ax[1].axhline(summary["current_limit_a"], color="r", lw=0.8)
    ax[1].set_ylabel("current (A)")
    ax[2].plot(t, s["ud_v"], label="u_d")
    ax[2].plot(t, s["uq_v"], label="u_q")
    ax[2].plot(t, np.hypot(s["ud_v"], s["uq_v"]), label="|u|")
    ax[2].axhline(summary["voltage_limit_v"], color="r", lw=0.8)
    ax[2].set_ylabel("voltage (V)")
    ax[3].plot(t, s["torque_nm"], label="T_e motor 1")
    ax[3].set_ylabel("torque (N m)")
    ax[3].set_xlabel("time (s)")
    for a in ax:
        a.legend(loc="best", fontsize=8)
        a.grid(alpha=0.3)
    fw = "on" if summary["field_weakening"] else "off"
    fig.suptitle(f"lgcf drive: {summary['axis']}, {summary['pwm']} PWM, field weakening {fw}")
    fig.tight_layout()
    fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)
