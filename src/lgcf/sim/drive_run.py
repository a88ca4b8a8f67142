"""Drive-only runs for tuning the inner loops: speed profiles in, logged drive signals out.

:func:`run_drive` feeds a per-tick axis-speed command to :func:`lgcf.sim.drive_kernel.drive_chunk` in
chunks; the kernel draws the sensor noise from ``numpy.random.default_rng(seed)`` (the same seed gives the
same numbers bit for bit, whatever the chunk size). Speed profiles are axis speeds in m/s.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import layout as ly
from ..choices import PWM_MODES, SUMMARY_WINDOW_S
from ..errors import LgcfError
from ..fields import check, num, within
from ..fileio import read_csv_table
from ..jit import kernel_array
from ..limits import check_budget
from ..params.derived import drive_accel_limit_mps2
from ..params.schema import AXES, FacilityParams
from . import drive_arrays as da
from . import drive_kernel as dk

# a drive-only run's duration (s) and target speed (m/s), narrowed at run time to one drive tick and more, and
# to the axis's speed limit
DURATION = num(None, 0, math.inf, unit="s", lo_open=True).metadata
SPEED = num(None, -math.inf, math.inf, unit="m/s").metadata

PROFILES = ("step", "ramp")


def step_profile(t_s: np.ndarray, speed_mps: float, t_step_s: float = 0.0) -> np.ndarray:
    """0 before ``t_step_s``, ``speed_mps`` from then on (m/s)."""
    return np.where(t_s >= t_step_s, speed_mps, 0.0)


def ramp_profile(t_s: np.ndarray, speed_mps: float, accel_mps2: float) -> np.ndarray:
    """Ramp at ``accel_mps2`` from 0 to ``speed_mps``, then hold (m/s)."""
    return np.sign(speed_mps) * np.minimum(accel_mps2 * t_s, abs(speed_mps))


def csv_profile(path: str | Path, t_s: np.ndarray, speed_limit_mps: float) -> np.ndarray:
    """Linear interpolation of a CSV with header ``t_s,speed_mps`` (held beyond its ends), m/s.

    Times must be finite, >= 0 and strictly increasing; speeds finite with |v| <= ``speed_limit_mps``.
    """
    data, lines = read_csv_table(path, "speed-profile", ("t_s", "speed_mps"))
    if not len(data):
        raise LgcfError(f"speed-profile {path}: no data rows")
    times, speeds = data[:, 0].tolist(), data[:, 1].tolist()
    for k, (line, t, v) in enumerate(zip(lines.tolist(), times, speeds, strict=True)):
        if t < 0 or (k and t <= times[k - 1]):
            raise LgcfError(f"speed-profile {path}: line {line}: t_s = {t!r}: must be >= 0 and increasing")
        check(f"speed-profile {path}: line {line}: speed_mps", v,
              within(SPEED, -speed_limit_mps, speed_limit_mps, "the axis's speed limit"))
    return np.interp(t_s, times, speeds)


@dataclass
class DriveRun:
    """A drive-only run: logs sampled every ``log_every`` ticks (layouts of :mod:`lgcf.layout`).

    ``motor_state_log[r, m, MS_*]``, ``motor_diag_log[r, m, MD_*]``, ``axis_state_log[r, a, AS_*]`` and
    ``axis_diag_log[r, a, AD_*]`` are snapshots at ``t_s[r]``; ``v_cmd_mps[r, a]`` the command of the tick
    that ended at ``t_s[r]``; ``arrays`` the final state.
    """

    t_s: np.ndarray
    motor_state_log: np.ndarray
    motor_diag_log: np.ndarray
    axis_state_log: np.ndarray
    axis_diag_log: np.ndarray
    v_cmd_mps: np.ndarray
    arrays: da.DriveArrays
    pwm: str
    seed: int
    wall_s: float

    @property
    def simulated_s(self) -> float:
        return float(self.arrays.global_state[dk.GS_TICK] * self.arrays.config[dk.CF_DRIVE_PERIOD_S])

    def motor_state(self, column: int, m: int = 0) -> np.ndarray:
        return self.motor_state_log[:, m, column]

    def motor_diag(self, column: int, m: int = 0) -> np.ndarray:
        return self.motor_diag_log[:, m, column]

    def axis_state(self, column: int, a: int = 0) -> np.ndarray:
        return self.axis_state_log[:, a, column]

    def axis_diag(self, column: int, a: int = 0) -> np.ndarray:
        return self.axis_diag_log[:, a, column]

    def window_mean(self, signal: np.ndarray, window_s: float) -> float:
        """Mean of ``signal`` (time along its first axis; all its columns alike) over the last ``window_s``
        seconds of the log."""
        return float(np.mean(signal[self.t_s >= self.t_s[-1] - window_s]))

    def summary(self, axis: str, window_s: float = SUMMARY_WINDOW_S) -> dict:
        """Final values of one axis, means over the last ``window_s`` (the whole run if shorter) and over all
        the axis's motors (i_q, i_d, torque, u_d, u_q per motor) and kernel axes (a planar bridge's end trucks),
        and the Eq. 7 peaks; SI plus rpm."""
        groups = self.arrays.groups_of(axis)  # the axis, or a planar bridge's two end trucks
        rows = list(self.arrays.motors_of(axis))
        peaks = self.arrays.motor_diag[rows]
        m0 = rows[0]
        window_s = min(window_s, self.simulated_s)

        def mean(column):
            return self.window_mean(self.axis_state_log[:, groups, column], window_s)

        omega = mean(ly.AS_OMEGA)
        return {
            "axis": axis,
            "pwm": self.pwm,
            "seed": self.seed,
            "duration_s": self.simulated_s,
            "window_s": window_s,
            "final_speed_mps": mean(ly.AS_SPEED),
            "final_speed_radps": omega,
            "final_speed_rpm": omega * 60 / (2 * math.pi),
            "speed_command_mps": float(self.v_cmd_mps[-1, groups[0]]),
            "id_a": self.window_mean(self.motor_state_log[:, rows, ly.MS_ID], window_s),
            "iq_a": self.window_mean(self.motor_state_log[:, rows, ly.MS_IQ], window_s),
            "torque_nm": self.window_mean(self.motor_diag_log[:, rows, ly.MD_TORQUE], window_s),
            "ud_v": self.window_mean(self.motor_diag_log[:, rows, ly.MD_UD_REF], window_s),
            "uq_v": self.window_mean(self.motor_diag_log[:, rows, ly.MD_UQ_REF], window_s),
            "max_current_a": float(peaks[:, ly.MD_I_PEAK].max()),
            "max_voltage_v": float(peaks[:, ly.MD_U_PEAK].max()),
            "current_limit_a": float(self.arrays.motor_params[m0, ly.MP_IMAX]),
            "voltage_limit_v": float(self.arrays.motor_params[m0, ly.MP_UDC] / math.sqrt(3)),
            "slipped": bool(np.any(self.axis_state_log[:, groups, ly.AS_SLIP] > 0)),
            **self.bus_figures(axis),
            "wall_s": self.wall_s,
            "realtime_factor": self.simulated_s / self.wall_s if self.wall_s > 0 else None,
        }


    def bus_figures(self, axis: str) -> dict:
        """The DC bus of ``axis`` over the run (docs/duty.md): the largest regenerated power (W) and bus current
        (A) of one drive tick and of the means over the moving windows ``bus_windows_s`` (s, as the kernel
        takes ``drive.bus_windows_s``)."""
        row = self.arrays.axis_diag[self.arrays.groups_of(axis)[0]]
        period_s = float(self.arrays.config[ly.CF_DRIVE_PERIOD_S])
        sub = self.arrays.config[ly.CF_BUS_SUB_TICKS:ly.CF_BUS_SUB_TICKS + ly.BUS_WINDOWS]
        return {"regen_peak_power_w": float(row[ly.AD_P_REGEN_PEAK]),
                "peak_bus_current_a": float(row[ly.AD_I_BUS_PEAK]), **da.bus_window_figures(row),
                "bus_windows_s": [float(ly.BUS_RING * n * period_s) for n in sub]}


def run_drive(params: FacilityParams, v_cmd_mps: np.ndarray, *, axes=AXES, pwm: str = "average",
              seed: int = 0, load_torque_nm=0.0, speed0_mps=None, log_every: int = 1,
              chunk_ticks: int = 20000, arrays: da.DriveArrays | None = None) -> DriveRun:
    """Run the drive kernel on ``v_cmd_mps[k, a]`` (axis a's speed command during tick k, m/s; one column per
    axis, or per kernel axis: a planar bridge's end trucks are two).

    ``arrays`` resumes from a previous state (its axes and pwm mode win); otherwise a new state is built
    with :func:`lgcf.sim.drive_arrays.build_drive` from ``axes``, ``pwm``, ``speed0_mps`` and
    ``load_torque_nm`` (per motor shaft). Sensor noise: standard normals from ``default_rng(seed)``. The
    command (one tick or more, finite), the load torques and the start speeds are checked before the kernel
    runs (an LgcfError, a ValueError, names the input).
    """
    cmd = kernel_array("speed command", v_cmd_mps, (None,) if np.ndim(v_cmd_mps) <= 1 else (None, None))
    cmd = np.ascontiguousarray(cmd.reshape(len(cmd), -1))
    for name, value in (("load_torque_nm", load_torque_nm), ("speed0_mps", speed0_mps)):
        if value is not None:
            kernel_array(name, np.atleast_1d(value), (None,))
    if arrays is None:
        arrays = da.build_drive(params, axes, pwm, speed0_mps, load_torque_nm)
    n_a = arrays.axis_state.shape[0]
    if cmd.shape[1] == len(arrays.axes) != n_a:  # the planar bridge: each end truck follows the crane's command
        cmd = np.ascontiguousarray(cmd[:, arrays.axis_params[:, ly.AP_POSITION_AXIS].astype(int)])
    if cmd.shape[1] != n_a:
        raise LgcfError(f"speed command: {cmd.shape[1]} columns, must be one per axis ({n_a})")
    if log_every < 1:
        raise LgcfError(f"log_every = {log_every}: must be an integer >= 1")
    n = cmd.shape[0]
    rows = n // log_every
    widths = (ly.MS_N, ly.MD_N, ly.AS_N, ly.AD_N)
    counts = (arrays.n_motors, arrays.n_motors, n_a, n_a)
    check_budget(f"drive run: {n} ticks of {arrays.n_motors} motors", n * arrays.n_motors,
                 rows * sum(c * w for c, w in zip(counts, widths, strict=True)) * 8)
    logs = tuple(np.zeros((rows, c, w)) for c, w in zip(counts, widths, strict=True))
    rng = np.random.default_rng(seed)
    chunk = max(log_every, chunk_ticks // log_every * log_every)
    t0_ticks = int(arrays.global_state[dk.GS_TICK])
    dk.drive_chunk(*arrays.kernel_args(), cmd[:0], rng, logs, log_every)  # compile or load the cache
    start = time.perf_counter()
    for k0 in range(0, n, chunk):
        k1 = min(n, k0 + chunk)
        r0 = k0 // log_every
        dk.drive_chunk(*arrays.kernel_args(), cmd[k0:k1], rng, tuple(log[r0:] for log in logs), log_every)
    wall = time.perf_counter() - start
    period_s = arrays.config[dk.CF_DRIVE_PERIOD_S]
    t = (t0_ticks + (np.arange(rows) + 1) * log_every) * period_s
    return DriveRun(t, *logs, cmd[log_every - 1::log_every][:rows], arrays, pwm_name(arrays), seed, wall)


def pwm_name(arrays: da.DriveArrays) -> str:
    return PWM_MODES[int(arrays.config[ly.CF_PWM])]


def profile_command(params: FacilityParams, axis: str, profile: str, duration_s: float,
                    speed_mps: float | None = None) -> np.ndarray:
    """Per-tick speed command (m/s) of ``axis`` for ``profile`` (step, ramp or a CSV path).

    step: ``speed_mps`` (default the design speed) from t = 0; ramp: the same at an acceleration the drives
    reach, the axis's acceleration limit or, where that is more, what the drives give it
    (:func:`lgcf.params.derived.drive_accel_limit_mps2`: the trolley's 2.608 m/s^2 is beyond its motors,
    docs/derivations.md); CSV: see :func:`csv_profile`.
    """
    ax = params.axis(axis)
    ts = params.sensors.drive_period_s
    check("duration", duration_s, within(DURATION, ts, math.inf, "at least one drive tick, sensors.drive_period_s"))
    n = round(duration_s / ts)
    check_budget(f"drive run: {duration_s:g} s at a drive period of {ts:g} s", n, 3 * n * 8)
    t = np.arange(n) * ts
    target = ax.design_speed_mps if speed_mps is None else speed_mps
    check("speed", target, within(SPEED, -ax.speed_limit_mps, ax.speed_limit_mps, f"the {axis}'s speed limit"))
    if profile == "step":
        return step_profile(t, target)
    if profile == "ramp":
        reach = drive_accel_limit_mps2(ax, params.drive, params.gravity_mps2)
        return ramp_profile(t, target, min(ax.accel_limit_mps2, reach))
    return csv_profile(profile, t, ax.speed_limit_mps)
