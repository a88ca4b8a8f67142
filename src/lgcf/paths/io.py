"""User paths from CSV (columns t, x, y in s, m) and export of any path to the same format (Sec. 4.1).

A CSV path is validated (header, column count, finite values, strictly increasing time, at least
``MIN_ROWS`` rows, inside the field), shifted to start at t = 0 and resampled linearly to a uniform ``dt_s``.
Speeds and accelerations are finite differences on the file's own samples, then interpolated, so a coarse
file does not produce spurious acceleration spikes at its knots. Speeds or accelerations above the axis
limits give a :class:`~lgcf.paths.core.PathWarning`.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from ..errors import LgcfError
from ..fileio import atomic_write, read_csv_table
from ..limits import check_budget
from ..params import FacilityParams
from ..sampling import samples_in
from .builtin import ALLOWED, PLANS, STRESS_PLANS, builtin_path
from .core import ARRAYS, DesiredPath, warn_if_unfollowable

HEADER = ("t", "x", "y")
MIN_ROWS = 3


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
    columns = []
    for p_raw in (data[:, 1], data[:, 2]):
        v_raw = np.gradient(p_raw, t_raw)
        a_raw = np.gradient(v_raw, t_raw)
        columns.append([np.interp(t, t_raw, c) for c in (p_raw, v_raw, a_raw)])
    (x, vx, ax), (y, vy, ay) = columns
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
