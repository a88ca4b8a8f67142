"""Built-in desired paths 1-4 (Sec. 4.1, Fig. 4-7) and the project's stress paths (:data:`STRESS_PATHS`) from
acceleration profiles plus 20 dB acceleration noise.

Each path is a list of segments along the rover's heading psi: a tangential acceleration a (m/s^2) on the
signed speed s, and a curvature kappa (1/m, > 0 turns left), so psi' = s kappa. The clean accelerations are

    a_rx = a cos(psi) - kappa s^2 sin(psi),    a_ry = a sin(psi) + kappa s^2 cos(psi)

(a turn at speed V and radius R is the centripetal V^2/R: 0.9 m/s^2 at 3 m/s, 10 m). White Gaussian noise is
added per axis with power P_clean / 10^(SNR/10), P_clean the mean square clean acceleration of that axis
(SNR 20 dB, ``rover.accel_snr_db``), one draw per sample, so an axis without clean acceleration stays exact.
The clean a_k of sample interval [t_k, t_k+1) is its exact mean, (v(t_k+1) - v(t_k)) / dt of the analytic
velocity v = s (cos psi, sin psi), so segment boundaries need not fall on the sampling grid. Velocity and
position follow by integrating twice, exactly for acceleration constant over each sample:
v_{k+1} = v_k + a_k dt, x_{k+1} = x_k + v_k dt + a_k dt^2/2 (the clean velocity is reproduced). Every path
starts at rest and moves at once (paths 1, 4 start on the field edge X = -40 m, where noise during a
standstill could push X out; the stress paths start inside, 1.5 m or more from the edge) and ends with 2 s at
rest.

Segment tables (duration s, a m/s^2, turn; positions of the clean path):

Path 1, start (-40, 0), heading +X (Fig. 4; X only):
    4.0 a +0.875 -> 3.5 m/s | 5.0 cruise 3.5 | 1.5 a -1.0 uphill -> 2.0 m/s | 6.0 cruise 2.0 |
    1.8 a +1.0 downhill -> 3.8 m/s | 3.0 cruise 3.8 | 5.0 a -0.76 stop | 2.0 rest;  X -40 -> 26.7, 28.3 s
Path 2, start (-40, 0), heading +Y (Fig. 5; Y only, signed speed):
    2 +1 | 1 cruise 2 | 2 -1 (stop at Y 6) | 3 -1 | 1 cruise -3 | 3 +1 (stop at Y -6) |
    2.5 +1 | 5 -1 (reverse at 2.5 m/s without stopping, Y 0.25 -> -2.875) | 2.5 +1 (stop at Y -6) |
    3 +1 | 1 cruise 3 | 3 -1 (stop at Y 6) | 2 -1 | 1 cruise -2 | 2 +1 (stop at Y 0) | 2 rest;  36 s
Path 3, start (0, -9), heading +Y (Fig. 6):
    4 a +0.75 -> 3 m/s (Y -3) | 180 deg right turn R 10 m at 3 m/s, 10.472 s (apex Y 7, ends
    (20, -3) heading -Y) | 3 a -1.0 stop at (20, -7.5) | 2 rest;  19.47 s
Path 4, start (-40, 0), heading +X (Fig. 7; lane change around an obstacle):
    4 a +0.75 -> 3 m/s (X -34) | 3 cruise 3 | 45 deg left turn R 10 m, 2.618 s | 45 deg right
    turn R 10 m, 2.618 s (X -10.9, Y 5.86) | 10 cruise 3 | 4 a -0.75 stop at (25.1, 5.86) | 2 rest;  28.24 s

Stress paths of the project, named rather than numbered, for the rover's limits 4 m/s and 1 m/s^2
(``rover.max_speed_mps``, ``rover.max_accel_mps2`` at their defaults; the plans are fixed, they do not scale
with the parameters). The clean acceleration, centripetal included, stays <= 1 m/s^2, the clean speed <= 4 m/s
(the 20 dB noise adds a speed drift of ~0.01 m/s, so a path cruising at 4 m/s peaks at ~4.015 m/s).

figure8, start (0, 0), heading +45 deg (two 270 deg loops of opposite sense, R 8.5 m at 2.8 m/s, 0.92 m/s^2
centripetal). The loops lie side by side along X (centres (+/-12.02, 0)), so the 20 m wide field only bounds
R to ~9 m, not 4.5 m; 3 m/s would need R >= 9 m for <= 1 m/s^2, which leaves no margin at |Y| = 9.5 m, hence
2.8 m/s and R 8.5 m. The two straights cross at the origin at right angles, each tangent to both loops:
    4 a +0.7 -> 2.8 m/s (5.6 m, to (3.96, 3.96)) | 1.036 cruise to (6.01, 6.01) | 270 deg right loop
    R 8.5 m, 14.306 s (X up to 20.52, |Y| <= 8.5) to (6.01, -6.01) heading 135 deg | 6.071 cruise through the
    origin to (-6.01, 6.01) | 270 deg left loop R 8.5 m, 14.306 s (X down to -20.52) to (-6.01, -6.01)
    heading 45 deg | 1.036 cruise | 4 a -0.7 stop at (0, 0) | 2 rest;  46.75 s, X +/-20.52, Y +/-8.5
slalom, start (-38, -1.012), heading +X (6 gates, R 10 m at 3 m/s, 0.9 m/s^2; the heading swings between
+/-26 deg, the inflections lie on Y = 0, the gates (apexes) at Y = +/-1.012 m every 8.767 m in X):
    4 a +0.75 -> 3 m/s (X -32) | 26 deg left R 10 m, 1.513 s (X -27.6, Y 0) | 6 x 52 deg turns R 10 m,
    3.025 s each, right/left alternately (gates at X -23.2, -14.5, ..., 20.6; ends X 25.0, Y 0) |
    26 deg right R 10 m, 1.513 s (X 29.4, Y 1.012) | 4 a -0.75 stop at (35.37, 1.012) | 2 rest;  31.18 s
estop, start (-38, 0), heading +X (emergency stop from the rover's 4 m/s at its 1 m/s^2):
    5 a +0.8 -> 4 m/s (X -28) | 8 cruise 4 (X 4) | 4 a -1.0 stop at X 12 | 2 rest;  19 s
accel-step, start (-38, 0), heading +X: steps of the rover's full 1 m/s^2 at high speed. A step to +1 m/s^2 at
4 m/s would exceed the rover's speed, so "a step to the maximum acceleration at full speed" is read as: cruise
at 3 m/s, step to +1 m/s^2 up to 4 m/s, there reverse at once to -1 m/s^2 (a 2 m/s^2 step at full speed),
back to +1 m/s^2 at 3 m/s, cruise at 4 m/s, then step to -1 m/s^2 down to rest:
    4 a +0.75 -> 3 m/s (X -32) | 3 cruise 3 (X -23) | 1 a +1 -> 4 m/s (X -19.5) | 1 a -1 -> 3 m/s (X -16) |
    1 a +1 -> 4 m/s (X -12.5) | 3 cruise 4 (X -0.5) | 4 a -1 stop at X 7.5 | 2 rest;  19 s
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import LgcfError
from ..params import FacilityParams
from .core import DesiredPath, check_inside_field, warn_if_unfollowable


@dataclass(frozen=True)
class Segment:
    """``duration_s`` of tangential acceleration ``accel_mps2`` with curvature ``curvature_per_m``."""

    duration_s: float
    accel_mps2: float = 0.0
    curvature_per_m: float = 0.0


@dataclass(frozen=True)
class PathPlan:
    """Start pose (at rest) and the segments of one built-in path."""

    x0_m: float
    y0_m: float
    heading_rad: float
    segments: tuple[Segment, ...]


def turn(angle_rad: float, speed_mps: float, radius_m: float) -> Segment:
    """Constant-speed arc of ``radius_m`` at ``speed_mps`` through ``angle_rad`` (> 0 turns left)."""
    return Segment(abs(angle_rad) * radius_m / speed_mps, 0.0, math.copysign(1.0 / radius_m, angle_rad))


def _straight(*pairs) -> tuple[Segment, ...]:
    return tuple(Segment(d, a) for d, a in pairs)


PLANS = {
    1: PathPlan(-40.0, 0.0, 0.0, _straight(
        (4.0, 0.875), (5.0, 0.0), (1.5, -1.0), (6.0, 0.0),
        (1.8, 1.0), (3.0, 0.0), (5.0, -0.76), (2.0, 0.0))),
    2: PathPlan(-40.0, 0.0, math.pi / 2, _straight(
        (2, 1), (1, 0), (2, -1), (3, -1), (1, 0), (3, 1),
        (2.5, 1), (5, -1), (2.5, 1),
        (3, 1), (1, 0), (3, -1), (2, -1), (1, 0), (2, 1), (2, 0))),
    3: PathPlan(0.0, -9.0, math.pi / 2, (
        Segment(4.0, 0.75), turn(-math.pi, 3.0, 10.0), Segment(3.0, -1.0), Segment(2.0))),
    4: PathPlan(-40.0, 0.0, 0.0, (
        Segment(4.0, 0.75), Segment(3.0), turn(math.pi / 4, 3.0, 10.0),
        turn(-math.pi / 4, 3.0, 10.0), Segment(10.0), Segment(4.0, -0.75), Segment(2.0))),
}

# figure-eight: loops of radius R centred at (+/- R sqrt 2, 0), joined by two straights crossing at the origin
# at right angles (heading +/-45 deg), each straight tangent to both loops R from the origin
_F8_SPEED, _F8_RADIUS, _F8_ACCEL = 2.8, 8.5, 0.7
_F8_RAMP_M = _F8_SPEED**2 / (2 * _F8_ACCEL)  # 5.6 m to reach (or leave) the cruise speed
# slalom: arcs of radius R turning the heading between +/- alpha; the inflections lie on Y = 0
_SL_SPEED, _SL_RADIUS, _SL_ANGLE, _SL_GATES = 3.0, 10.0, math.radians(26.0), 6
_SL_AMPLITUDE_M = _SL_RADIUS * (1 - math.cos(_SL_ANGLE))

STRESS_PLANS = {
    "figure8": PathPlan(0.0, 0.0, math.pi / 4, (
        Segment(_F8_SPEED / _F8_ACCEL, _F8_ACCEL), Segment((_F8_RADIUS - _F8_RAMP_M) / _F8_SPEED),
        turn(-1.5 * math.pi, _F8_SPEED, _F8_RADIUS), Segment(2 * _F8_RADIUS / _F8_SPEED),
        turn(1.5 * math.pi, _F8_SPEED, _F8_RADIUS), Segment((_F8_RADIUS - _F8_RAMP_M) / _F8_SPEED),
        Segment(_F8_SPEED / _F8_ACCEL, -_F8_ACCEL), Segment(2.0))),
    "slalom": PathPlan(-38.0, -_SL_AMPLITUDE_M, 0.0, (
        Segment(4.0, 0.75), turn(_SL_ANGLE, _SL_SPEED, _SL_RADIUS),
        *(turn((-2 if i % 2 == 0 else 2) * _SL_ANGLE, _SL_SPEED, _SL_RADIUS) for i in range(_SL_GATES)),
        turn(-_SL_ANGLE, _SL_SPEED, _SL_RADIUS), Segment(4.0, -0.75), Segment(2.0))),
    "estop": PathPlan(-38.0, 0.0, 0.0, _straight((5.0, 0.8), (8.0, 0.0), (4.0, -1.0), (2.0, 0.0))),
    "accel-step": PathPlan(-38.0, 0.0, 0.0, _straight(
        (4.0, 0.75), (3.0, 0.0), (1.0, 1.0), (1.0, -1.0), (1.0, 1.0), (3.0, 0.0), (4.0, -1.0), (2.0, 0.0))),
}
STRESS_PATHS = tuple(STRESS_PLANS)
ALLOWED = ", ".join(map(str, (*PLANS, *STRESS_PATHS)))  # for error messages


def clean_velocity(plan: PathPlan, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free (v_rx, v_ry) = s (cos psi, sin psi) of ``plan`` at times ``t_s`` (at rest after the end)."""
    seg = plan.segments
    dur = np.array([s.duration_s for s in seg])
    acc = np.array([s.accel_mps2 for s in seg])
    kap = np.array([s.curvature_per_m for s in seg])
    start = np.concatenate(([0.0], np.cumsum(dur)))
    s0 = np.concatenate(([0.0], np.cumsum(acc * dur)))
    psi0 = plan.heading_rad + np.concatenate(([0.0], np.cumsum(kap * (s0[:-1] * dur + acc * dur**2 / 2))))
    i = np.clip(np.searchsorted(start, t_s, side="right") - 1, 0, len(seg) - 1)
    tau = np.minimum(t_s, start[-1]) - start[i]
    speed = s0[i] + acc[i] * tau
    psi = psi0[i] + kap[i] * (s0[i] * tau + acc[i] * tau**2 / 2)
    # |v| < 1e-12 m/s is the rounding of cos(pi/2): keep single-axis paths exactly single-axis
    return tuple(np.where(np.abs(v) < 1e-12, 0.0, v) for v in (speed * np.cos(psi), speed * np.sin(psi)))


def add_noise(accel: np.ndarray, snr_db: float, rng: np.random.Generator) -> np.ndarray:
    """``accel`` plus white Gaussian noise of power mean(accel^2) / 10^(snr_db/10)."""
    sigma = math.sqrt(float(np.mean(accel**2)) / 10 ** (snr_db / 10))
    return accel + sigma * rng.standard_normal(accel.shape)


def integrate(accel: np.ndarray, p0: float, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(position, velocity) from rest at ``p0`` with ``accel[k]`` constant over sample k (n+1 samples)."""
    v = np.concatenate(([0.0], np.cumsum(accel * dt_s)))
    p = p0 + np.concatenate(([0.0], np.cumsum(v[:-1] * dt_s + accel * dt_s**2 / 2)))
    return p, v


def builtin_path(number: int | str, seed: int = 0, params: FacilityParams | None = None,
                 dt_s: float = 1e-3) -> DesiredPath:
    """Desired path ``number`` (1-4 of Sec. 4.1 / Fig. 4-7, or a name of :data:`STRESS_PATHS`) every ``dt_s``
    s, noise seeded by ``seed``."""
    if isinstance(number, bool) or not (number in PLANS or isinstance(number, str) and number in STRESS_PLANS):
        raise LgcfError(f"path = {number!r}: must be one of {ALLOWED}")
    if not (isinstance(dt_s, int | float) and 1e-5 <= dt_s <= 0.05):
        raise LgcfError(f"dt_s = {dt_s!r}: must be a number in [1e-05, 0.05] s")
    params = params or FacilityParams()
    plan = PLANS[number] if number in PLANS else STRESS_PLANS[number]
    n = round(sum(s.duration_s for s in plan.segments) / dt_s)
    t = np.arange(n + 1) * dt_s
    rng = np.random.default_rng(seed)
    snr = params.rover.accel_snr_db
    ax, ay = (add_noise(np.diff(v) / dt_s, snr, rng) for v in clean_velocity(plan, t))
    x, vx = integrate(ax, plan.x0_m, dt_s)
    y, vy = integrate(ay, plan.y0_m, dt_s)
    path = DesiredPath(f"path {number}", t, x, y, vx, vy,
                       np.append(ax, ax[-1]), np.append(ay, ay[-1]))
    check_inside_field(path, params, path.name)
    warn_if_unfollowable(path, params, path.name)
    return path
