"""The desired-path container and the checks every path passes (Sec. 4.1).

A :class:`DesiredPath` is the CLRV position X_r, Y_r with its speeds v_rx, v_ry and accelerations a_rx, a_ry,
sampled uniformly from t = 0. The crane follows X, the trolley Y. Leaving the field (+/- crane travel in X,
+/- trolley travel in Y) is an error; speeds or accelerations beyond the axis limits (Eq. 17-18) are a
:class:`PathWarning`, because the facility can still run the path, only not follow it exactly.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import LgcfError
from ..params import FacilityParams

ARRAYS = ("t_s", "x_m", "y_m", "vx_mps", "vy_mps", "ax_mps2", "ay_mps2")


class PathWarning(UserWarning):
    """A desired path asks for more speed or acceleration than an axis can deliver."""


@dataclass(frozen=True, eq=False)
class DesiredPath:
    """CLRV path sampled every ``dt_s`` from t = 0 (Sec. 4.1, Fig. 4-7); arrays are read-only float64.

    ``ax_mps2[k]``/``ay_mps2[k]`` act over [t_k, t_k+1) (the last value is repeated), so
    v_{k+1} = v_k + a_k dt and x_{k+1} = x_k + v_k dt + a_k dt^2 / 2 hold exactly for built-in paths.
    """

    name: str
    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    vx_mps: np.ndarray
    vy_mps: np.ndarray
    ax_mps2: np.ndarray
    ay_mps2: np.ndarray

    def __post_init__(self):
        n = len(np.asarray(self.t_s))
        for key in ARRAYS:
            a = np.array(getattr(self, key), dtype=np.float64)
            if a.ndim != 1 or len(a) != n or n < 2:
                raise LgcfError(f"path {self.name}: {key} must be 1-D with {n} >= 2 samples like t_s")
            a.setflags(write=False)
            object.__setattr__(self, key, a)
        if self.t_s[0] != 0.0 or not np.all(np.diff(self.t_s) > 0):
            raise LgcfError(f"path {self.name}: t_s must start at 0 and increase")

    @property
    def dt_s(self) -> float:
        """Sampling period, s."""
        return float(self.t_s[1] - self.t_s[0])

    @property
    def duration_s(self) -> float:
        """Time of the last sample, s."""
        return float(self.t_s[-1])

    def at(self, t_s):
        """(x, y, vx, vy) at ``t_s`` (scalar or array, s): linear interpolation, held after the end."""
        out = tuple(np.interp(t_s, self.t_s, a) for a in (self.x_m, self.y_m, self.vx_mps, self.vy_mps))
        return tuple(float(v) for v in out) if np.ndim(t_s) == 0 else out


def check_inside_field(path: DesiredPath, params: FacilityParams, where: str) -> None:
    """Raise :class:`LgcfError` at the first sample outside |X| <= crane travel, |Y| <= trolley travel."""
    fields = (("x", path.x_m, params.crane.travel_m), ("y", path.y_m, params.trolley.travel_m))
    for axis, pos, travel in fields:
        bad = np.flatnonzero(np.abs(pos) > travel)
        if bad.size:
            k = bad[0]
            raise LgcfError(
                f"{where}: {axis} = {pos[k]:.4g} m at t = {path.t_s[k]:.4g} s is outside the field, "
                f"allowed [-{travel:g}, {travel:g}] m"
            )


def warn_if_unfollowable(path: DesiredPath, params: FacilityParams, where: str) -> None:
    """Issue a :class:`PathWarning` per speed or acceleration above the axis limit (Eq. 17-18)."""
    checks = (
        ("vx", path.vx_mps, params.crane.speed_limit_mps, "m/s", "crane speed limit"),
        ("vy", path.vy_mps, params.trolley.speed_limit_mps, "m/s", "trolley speed limit"),
        ("ax", path.ax_mps2, params.crane.accel_limit_mps2, "m/s^2", "crane acceleration limit"),
        ("ay", path.ay_mps2, params.trolley.accel_limit_mps2, "m/s^2", "trolley acceleration limit"),
    )
    for name, values, limit, unit, what in checks:
        k = int(np.argmax(np.abs(values)))
        if abs(values[k]) > limit:
            warnings.warn(
                f"{where}: peak |{name}| = {abs(values[k]):.4g} {unit} at t = {path.t_s[k]:.4g} s exceeds "
                f"the {what} {limit:g} {unit}; the facility cannot follow it exactly",
                PathWarning,
                stacklevel=3,
            )
