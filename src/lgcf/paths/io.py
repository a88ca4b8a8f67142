"""User paths from CSV (columns t, x, y in s, m) and export of any path to the same format (Sec. 4.1).

A CSV path is validated (header, column count, finite values, strictly increasing time, at least
``MIN_ROWS`` rows, inside the field), shifted to start at t = 0 and resampled linearly to a uniform ``dt_s``.
Speeds and accelerations are finite differences on the file's own samples, then interpolated, so a coarse
file does not produce spurious acceleration spikes at its knots. Speeds or accelerations above the axis
limits give a :class:`~lgcf.paths.core.PathWarning`, and so does a file the rover cannot drive
(:func:`warn_if_undrivable`: a speed step at t = 0, a speed or an acceleration above the rover's).
"""

from __future__ import annotations

import csv
import os
import warnings
from pathlib import Path

import numpy as np

from ..errors import LgcfError
from ..fileio import atomic_write, read_csv_table
from ..limits import check_budget
from ..params import FacilityParams
from ..sampling import samples_in
from .builtin import ALLOWED, PLANS, STRESS_PLANS, builtin_path
from .core import ARRAYS, DesiredPath, PathWarning, warn_if_unfollowable

HEADER = ("t", "x", "y")
MIN_ROWS = 3
ACCEL_WINDOW_S = 0.1  # the rover's acceleration judged as its mean over two vision frames (20 Hz)


def _check_rows(file: Path, data: np.ndarray, lines: np.ndarray, params: FacilityParams) -> None:
    """Strictly increasing time and every row inside the field, else an error naming the row."""
    bad = np.flatnonzero(np.diff(data[:, 0]) <= 0)
    if bad.size:
        k = bad[0] + 1
        raise LgcfError(
            f"path file {file}: line {lines[k]}: t = {data[k, 0]:g} s does not increase (previous {data[k - 1, 0]:g} s)"
        )
    for col, name, travel in ((1, "x", params.crane.travel_m), (2, "y", params.trolley.travel_m)):
        bad = np.flatnonzero(np.abs(data[:, col]) > travel)
        if bad.size:
            k = bad[0]
            raise LgcfError(
                f"path file {file}: line {lines[k]}: {name} = {data[k, col]:g} m is outside the field, "
                f"allowed [-{travel:g}, {travel:g}] m"
            )


def warn_if_undrivable(file: Path, t_s: np.ndarray, vx_mps: np.ndarray, vy_mps: np.ndarray,
                       params: FacilityParams) -> None:
    """A :class:`~lgcf.paths.core.PathWarning` for each way the file's rover motion is beyond the rover, naming
    the first time and the value: a speed step at t = 0 (the rover starts at rest, so by the second row it can
    have reached at most ``rover.max_accel_mps2`` times that row's time), a speed above ``rover.max_speed_mps``
    or an acceleration (the mean over :data:`ACCEL_WINDOW_S`) above ``rover.max_accel_mps2``, each with the
    share of the built-in paths' noise on top (10^(-accel_snr_db / 20): 10 % at 20 dB; a file exported from a
    built-in path is drivable). ``vx_mps``, ``vy_mps``: the speeds on the file's own rows ``t_s`` (s, from 0)."""
    rover = params.rover
    allowance = 1 + 10 ** (-rover.accel_snr_db / 20)
    speed = np.hypot(vx_mps, vy_mps)
    reach = rover.max_accel_mps2 * t_s[1]
    if speed[0] > reach * allowance:
        _warn(f"path file {file}: a speed step at t = 0 s: the rover moves at {speed[0]:.4g} m/s from the first "
              f"row, but starts at rest and reaches at most {reach:.4g} m/s by the next ({t_s[1]:g} s at "
              f"rover.max_accel_mps2 = {rover.max_accel_mps2:g} m/s^2)")
    t_mean = np.arange(0.0, t_s[-1], ACCEL_WINDOW_S)
    accel = np.hypot(*(np.diff(np.interp([*t_mean, t_s[-1]], t_s, v)) for v in (vx_mps, vy_mps)))
    accel /= np.diff([*t_mean, t_s[-1]])
    for name, t, values, limit, unit, key in (
            ("speed", t_s, speed, rover.max_speed_mps, "m/s", "max_speed_mps"),
            ("acceleration", t_mean, accel, rover.max_accel_mps2, "m/s^2", "max_accel_mps2")):
        over = np.flatnonzero(values > limit * allowance)
        if over.size:
            k = over[np.argmax(values[over])]
            _warn(f"path file {file}: rover {name} {values[k]:.4g} {unit} at t = {t[k]:.4g} s is above the "
                  f"rover's {limit:g} {unit} (rover.{key}, with {allowance - 1:.0%} for the path noise)")


def _warn(text: str) -> None:
    warnings.warn(text, PathWarning, stacklevel=4)


def load_path_csv(file, params: FacilityParams | None = None, dt_s: float = 1e-3) -> DesiredPath:
    """Path from a CSV file with header ``t,x,y`` (s, m), resampled to ``dt_s`` from t = 0."""
    params = params or FacilityParams()
    file = Path(file)
    data, lines = read_csv_table(file, "path file", HEADER)
    if len(data) < MIN_ROWS:
        raise LgcfError(f"path file {file}: {len(data)} data rows, need at least {MIN_ROWS}")
    _check_rows(file, data, lines, params)
    t_raw = data[:, 0] - data[0, 0]
    if t_raw[-1] < dt_s:
        raise LgcfError(f"path file {file}: lasts {t_raw[-1]:g} s, must last at least dt_s = {dt_s:g} s")
    n = samples_in(t_raw[-1], dt_s)
    check_budget(f"path file {file}: lasts {t_raw[-1]:g} s, {n} samples of {dt_s:g} s",
                 memory_bytes=n * 8 * len(ARRAYS))
    t = np.arange(n) * dt_s
    columns, speeds = [], []
    for p_raw in (data[:, 1], data[:, 2]):
        v_raw = np.gradient(p_raw, t_raw)
        a_raw = np.gradient(v_raw, t_raw)
        speeds.append(v_raw)
        columns.append([np.interp(t, t_raw, c) for c in (p_raw, v_raw, a_raw)])
    (x, vx, ax), (y, vy, ay) = columns
    warn_if_undrivable(file, t_raw, *speeds, params)
    path = DesiredPath(file.name, t, x, y, vx, vy, ax, ay)
    warn_if_unfollowable(path, params, str(file))
    return path


def save_path_csv(path: DesiredPath, file) -> Path:
    """Write ``path`` as CSV ``t,x,y`` (s, m) atomically (:func:`lgcf.fileio.atomic_write`); returns the file."""

    def write(tmp):
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(HEADER)
            for row in zip(path.t_s, path.x_m, path.y_m, strict=True):
                writer.writerow([repr(float(v)) for v in row])

    return atomic_write(file, write)


def load_path(spec, seed: int = 0, params: FacilityParams | None = None, dt_s: float = 1e-3) -> DesiredPath:
    """Built-in path for ``spec`` "1".."4" (or 1-4) or a stress-path name ("figure8", ...), else the CSV file
    ``spec`` (CLI ``--path``)."""
    text = str(spec).strip()
    if text in {str(n) for n in PLANS}:
        return builtin_path(int(text), seed, params, dt_s)
    if not isinstance(spec, os.PathLike) and text.lower() in STRESS_PLANS:
        return builtin_path(text.lower(), seed, params, dt_s)
    if isinstance(spec, os.PathLike) or text.lower().endswith(".csv"):
        return load_path_csv(text, params, dt_s)
    raise LgcfError(f"path = {spec!r}: must be one of {ALLOWED} or a .csv file (columns t, x, y)")
