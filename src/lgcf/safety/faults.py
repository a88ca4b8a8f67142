"""Fault injection: what real sensors, drives and rovers do, configured per scenario (TOML) or on the CLI.

A fault is a kind, a start time and the kind's own fields (SI units):

| kind | fields | effect |
| --- | --- | --- |
| ``vision_dropout`` | start_s, duration_s | no vision frames in the window (0.2-2 s in the studies) |
| ``vision_outlier`` | start_s, magnitude_m, axis | one frame offset by magnitude_m (e.g. a 0.5 m spike) |
| ``vision_freeze`` | start_s, duration_s | every frame in the window repeats the last one before it |
| ``encoder_burst`` | start_s, duration_s, factor | encoder noise (angle and speed) times factor |
| ``encoder_loss`` | start_s, axis, motor | that motor's encoder is lost for the rest of the run |
| ``motor_failure`` | start_s, axis, motor | that motor delivers zero torque from start_s on |
| ``bus_sag`` | start_s, duration_s, fraction | dc-bus voltage of every drive lowered by fraction (0.1) |
| ``rover_overrun`` | start_s, duration_s, accel_mps2, axis | the rover adds accel_mps2 to its acceleration |
| ``angle_dropout`` | start_s, duration_s | no cable-angle samples in the window |
| ``angle_stuck`` | start_s, duration_s | every cable-angle reading in the window repeats the last one before it |
| ``angle_bias`` | start_s, angle_rad, axis | the cable-angle reading of that axis offset by angle_rad from start_s on |
| ``telemetry_loss`` | start_s, duration_s | no telemetry packets sampled in the window arrive |
| ``telemetry_latency`` | start_s, duration_s, latency_s | packets sampled in the window arrive latency_s later |
| ``telemetry_bias`` | start_s, accel_mps2, axis | that axis's telemetry acceleration + accel_mps2 from start_s on |
| ``adhesion_drop`` | start_s, duration_s, rail, fraction | adhesion of the crane wheels on that rail x (1 - fraction) |
| ``wheel_diameter`` | start_s, axis, motor, offset_m | that motor's wheel's diameter changes by offset_m (wear) |
| ``scale_loss`` | start_s, rail | that rail's end-truck scale keeps its last reading for the rest of the run |

A ``telemetry_bias`` offsets the speed by the acceleration offset's integral too (an inertial solution
integrates its own acceleration).

Vision, cable-angle, telemetry and rover faults act on the inputs before a run (the angle and telemetry
faults need their sensor in the run's sensors); drive faults (encoder, motor, bus, and the bridge's:
adhesion, wheel diameter, scale) change the drive arrays at their times and need ``fidelity = "drive"``; the
bridge's need ``bridge.model = "planar"`` too.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, fields
from pathlib import Path

import numpy as np

from ..errors import LgcfError
from ..fields import INF, FieldError, build, check, check_fields, check_keys, choice, num
from ..fileio import is_number_text, read_toml
from ..params import AXES, FacilityParams
from ..params.schema import RAILS
from ..paths import DesiredPath

FAULT_FIELDS = {
    "vision_dropout": ("start_s", "duration_s"),
    "vision_outlier": ("start_s", "magnitude_m", "axis"),
    "vision_freeze": ("start_s", "duration_s"),
    "encoder_burst": ("start_s", "duration_s", "factor"),
    "encoder_loss": ("start_s", "axis", "motor"),
    "motor_failure": ("start_s", "axis", "motor"),
    "bus_sag": ("start_s", "duration_s", "fraction"),
    "rover_overrun": ("start_s", "duration_s", "accel_mps2", "axis"),
    "angle_dropout": ("start_s", "duration_s"),
    "angle_stuck": ("start_s", "duration_s"),
    "angle_bias": ("start_s", "angle_rad", "axis"),
    "telemetry_loss": ("start_s", "duration_s"),
    "telemetry_latency": ("start_s", "duration_s", "latency_s"),
    "telemetry_bias": ("start_s", "accel_mps2", "axis"),
    "adhesion_drop": ("start_s", "duration_s", "rail", "fraction"),
    "wheel_diameter": ("start_s", "axis", "motor", "offset_m"),
    "scale_loss": ("start_s", "rail"),
}
SENSOR_OF_FAULT = {"angle_dropout": "cable-angle", "angle_stuck": "cable-angle", "angle_bias": "cable-angle",
                   "telemetry_loss": "telemetry", "telemetry_latency": "telemetry", "telemetry_bias": "telemetry"}
BRIDGE_FAULTS = ("adhesion_drop", "wheel_diameter", "scale_loss")
DRIVE_FAULTS = ("encoder_burst", "encoder_loss", "motor_failure", "bus_sag", *BRIDGE_FAULTS)
ENDING_FAULTS = ("encoder_burst", "bus_sag", "adhesion_drop")  # drive faults that end after duration_s
# The value of a kind's field at which the fault would do nothing (refused: a fault that never acts is a
# mistake), and what is allowed instead.
NO_EFFECT = {
    "duration_s": (0.0, "a number in (0, inf) s"),
    "magnitude_m": (0.0, "a nonzero number in [-100, 100] m"),
    "factor": (1.0, "a number in (1, 1e+06]"),
    "fraction": (0.0, "a number in (0, 0.9]"),
    "accel_mps2": (0.0, "a nonzero number in [-20, 20] m/s^2"),
    "angle_rad": (0.0, "a nonzero number in [-0.5, 0.5] rad"),
    "latency_s": (0.0, "a number in (0, 10] s"),
    "offset_m": (0.0, "a nonzero number in [-0.02, 0.02] m"),
}


@dataclass(frozen=True)
class Fault:
    """One injected fault (see the module table); unused fields keep their defaults. Validated on construction."""

    kind: str = choice(MISSING, FAULT_FIELDS)
    start_s: float = num(0.0, 0, INF, unit="s")
    duration_s: float = num(0.0, 0, INF, unit="s")
    magnitude_m: float = num(0.5, -100, 100, unit="m")
    axis: str = choice("crane", AXES)
    motor: int = num(0, 0, 15, integer=True)
    factor: float = num(50.0, 1, 1e6)
    fraction: float = num(0.1, 0, 0.9)
    accel_mps2: float = num(2.0, -20, 20, unit="m/s^2")
    angle_rad: float = num(0.01, -0.5, 0.5, unit="rad")
    latency_s: float = num(0.2, 0, 10, unit="s")
    rail: str = choice("left", RAILS)
    offset_m: float = num(0.002, -0.02, 0.02, unit="m")

    def __post_init__(self):
        check_fields(self)

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def label(self) -> str:
        """Short description for tables and event logs."""
        parts = [f"{k}={getattr(self, k)}" for k in FAULT_FIELDS[self.kind]]
        return f"{self.kind}({', '.join(parts)})"


def make_fault(data: dict, where: str, params: FacilityParams | None = None) -> Fault:
    """A validated Fault from a dict (a TOML table or parsed CLI text); errors name ``where`` and the field."""
    params = params or FacilityParams()
    if not isinstance(data, dict) or "kind" not in data:
        raise FieldError(f"{where}: a fault needs a kind, one of {', '.join(FAULT_FIELDS)}")
    declared = {f.name: f.metadata for f in fields(Fault)}
    kind = check(f"{where}.kind", data["kind"], declared["kind"])
    check_keys(f"{where}.", data, ("kind", *FAULT_FIELDS[kind]), f" for kind = {kind!r}")
    fault = build(Fault, data, f"{where}.")
    for name in FAULT_FIELDS[kind]:
        if name in NO_EFFECT and getattr(fault, name) == NO_EFFECT[name][0]:
            what = f" = {data[name]!r}: a {kind} with it" if name in data else f": missing, a {kind} without it"
            raise FieldError(f"{where}.{name}{what} does nothing, must be {NO_EFFECT[name][1]}")
    n_motors = params.axis(fault.axis).n_motors
    if fault.kind in ("encoder_loss", "motor_failure", "wheel_diameter") and fault.motor >= n_motors:
        raise FieldError(f"{where}.motor = {fault.motor}: out of range, must be an integer in "
                         f"[0, {fault.axis}.n_motors - 1 = {n_motors - 1}]")
    return fault


def parse_fault(text: str, params: FacilityParams | None = None) -> Fault:
    """A Fault from CLI text ``kind:key=value,key=value`` (e.g. ``vision_dropout:start_s=5,duration_s=1``)."""
    kind, _, rest = text.partition(":")
    data: dict = {"kind": kind.strip()}
    for item in filter(None, (p.strip() for p in rest.split(","))):
        key, sep, value = (part.strip() for part in item.partition("="))
        if not sep:
            raise LgcfError(f"--fault {text!r}: expected key=value, got {item!r}")
        if key in data:
            raise LgcfError(f"--fault {text!r}: {key} given twice")
        if not is_number_text(value):
            data[key] = value
        elif value.lstrip("+-").isdigit() and len(value) < 20:
            data[key] = int(value)
        else:
            data[key] = float(value)
    return make_fault(data, f"--fault {kind.strip()}", params)


def load_faults(path, params: FacilityParams | None = None) -> tuple[Fault, ...]:
    """Faults from a TOML file with ``[[faults]]`` tables."""
    p = Path(path)
    data = read_toml(p)
    check_keys(f"{p}: ", data, ("faults",))
    return faults_from_tables(data.get("faults", []), str(p), params)


def faults_from_tables(tables, where: str, params: FacilityParams | None = None) -> tuple[Fault, ...]:
    """Faults from an array of tables (``[[faults]]``); errors name ``where`` (the file) and the field."""
    if not isinstance(tables, list):
        raise FieldError(f"{where}: faults = {tables!r}: must be an array of tables ([[faults]])")
    return tuple(make_fault(t, f"{where}: faults[{i}]", params) for i, t in enumerate(tables))


def check_fault_times(faults, path: DesiredPath) -> None:
    """Refuse a fault that starts at or after the end of ``path``: it would never act."""
    for f in faults:
        if f.start_s >= path.duration_s:
            raise LgcfError(f"fault {f.label()}: start_s = {f.start_s!r}: out of range, must be a number in "
                            f"[0, {path.duration_s:g}) s ({path.name} ends at {path.duration_s:g} s)")


def check_fidelity(faults, fidelity: str, params: FacilityParams | None = None) -> None:
    """Drive faults exist only at drive fidelity, the bridge's only with the planar bridge."""
    for f in faults:
        if f.kind in DRIVE_FAULTS and fidelity != "drive":
            raise LgcfError(f"fault {f.kind} acts on the drives: it needs --fidelity drive")
        if f.kind in BRIDGE_FAULTS and not (params or FacilityParams()).bridge.planar:
            raise LgcfError(f"fault {f.kind} acts on the planar bridge: it needs bridge.model = 'planar' "
                            f"(or --sync)")


def _blank_window(t_s: np.ndarray, values: np.ndarray, f, hold: bool) -> None:
    """In place: the samples of ``values`` (time along the first axis) in the window of fault ``f`` missing
    (NaN, a dropout) or, with ``hold``, each the last sample before the window (a frozen or stuck sensor)."""
    window = (t_s >= f.start_s) & (t_s < f.end_s)
    if not hold:
        values[window] = np.nan
        return
    before = np.flatnonzero(t_s < f.start_s)
    if before.size:
        values[window] = values[before[-1]]


def apply_vision_faults(frame_t_s: np.ndarray, z: np.ndarray, axis_index: int, faults) -> np.ndarray:
    """Vision frames of one axis with the vision faults applied (NaN = no frame)."""
    z = np.array(z, dtype=float)
    for f in faults:
        if f.kind in ("vision_dropout", "vision_freeze"):
            _blank_window(frame_t_s, z, f, hold=f.kind == "vision_freeze")
        elif f.kind == "vision_outlier" and AXES.index(f.axis) == axis_index:
            j = int(np.searchsorted(frame_t_s, f.start_s))
            if j < len(z):
                z[j] += f.magnitude_m
    return z


def check_sensor_faults(faults, sensors) -> None:
    """A cable-angle or telemetry fault needs that sensor among the run's ``sensors``."""
    for f in faults:
        need = SENSOR_OF_FAULT.get(f.kind)
        if need and need not in sensors:
            raise LgcfError(f"fault {f.kind} acts on the {need} sensor: it needs --sensors with {need}")


def apply_angle_faults(stream, faults):
    """A :class:`lgcf.sensors.cable_angle.AngleStream` with the cable-angle faults applied (NaN = no sample)."""
    dep = np.array(stream.departure_rad, dtype=float)
    t = stream.t_s
    for f in faults:
        if f.kind in ("angle_dropout", "angle_stuck"):
            _blank_window(t, dep, f, hold=f.kind == "angle_stuck")
        elif f.kind == "angle_bias":
            dep[t >= f.start_s, AXES.index(f.axis)] += f.angle_rad
    return stream._replace(departure_rad=dep)


def apply_telemetry_faults(stream, faults):
    """A :class:`lgcf.sensors.telemetry.TelemetryStream` with the telemetry faults applied (arrival inf =
    lost)."""
    arrival, accel, speed = (np.array(a, dtype=float) for a in (stream.arrival_s, stream.accel_mps2, stream.speed_mps))
    t = stream.t_s
    for f in faults:
        window = (t >= f.start_s) & (t < f.end_s)
        if f.kind == "telemetry_loss":
            arrival[window] = np.inf
        elif f.kind == "telemetry_latency":
            arrival[window] += f.latency_s
        elif f.kind == "telemetry_bias":
            after, a = t >= f.start_s, AXES.index(f.axis)
            accel[after, a] += f.accel_mps2
            speed[after, a] += f.accel_mps2 * (t[after] - f.start_s)
    return stream._replace(arrival_s=arrival, accel_mps2=accel, speed_mps=speed)


def apply_rover_faults(path, faults):
    """The desired path with every ``rover_overrun`` added to its acceleration (integrated again)."""
    overruns = [f for f in faults if f.kind == "rover_overrun"]
    if not overruns:
        return path
    t, dt = path.t_s, path.dt_s
    acc = {"x": path.ax_mps2.copy(), "y": path.ay_mps2.copy()}
    for f in overruns:
        acc["x" if f.axis == "crane" else "y"][(t >= f.start_s) & (t < f.end_s)] += f.accel_mps2
    out = {}
    for c, p0 in (("x", path.x_m[0]), ("y", path.y_m[0])):
        a = acc[c][:-1]
        v = np.concatenate(([0.0], np.cumsum(a * dt)))
        out[c] = (p0 + np.concatenate(([0.0], np.cumsum(v[:-1] * dt + a * dt * dt / 2))), v)
    return DesiredPath(f"{path.name} + overrun", t, out["x"][0], out["y"][0], out["x"][1], out["y"][1],
                       acc["x"], acc["y"])


def drive_events(faults) -> list[tuple[float, Fault, bool]]:
    """(time, fault, on) for every drive fault's start and, if it ends, its end; sorted by time."""
    events = []
    for f in faults:
        if f.kind in DRIVE_FAULTS:
            events.append((f.start_s, f, True))
            if f.kind in ENDING_FAULTS:
                events.append((f.end_s, f, False))
    return sorted(events, key=lambda e: e[0])
