"""Fault injection: what real sensors, drives and rovers do, configured per scenario (TOML) or on the CLI.

A fault is a kind, a start time and the kind's own fields (SI units). Every kind is declared once, in
:data:`FAULT_KINDS` (at the end of this module) as a :class:`FaultKind`: its fields (declared, with their
ranges and units, in :class:`Fault`), its :class:`Target` (what it acts on, and so the :class:`Stage` whose
data its effect edits), what its :class:`Window` means, how faults active at once combine (:class:`Combine`)
and its effect, written beside the other effects on the same data (the drive's in :mod:`.drive_faults`). The
stages apply the effects of the faults whose target is theirs: vision, cable-angle, telemetry and rover
faults the inputs before a run (:func:`apply_vision_faults`, :func:`apply_angle_faults`,
:func:`apply_telemetry_faults`, :func:`apply_rover_faults`; the angle and telemetry faults need their sensor
in the run's sensors), drive faults the drive kernel's inputs (:class:`.drive_faults.DriveInputs`) at every
start and end (:func:`drive_events`, :func:`apply_drive_faults`; they need ``fidelity = "drive"``, the
bridge's ``bridge.model = "planar"`` too). Every stage applies its faults in one order,
:func:`composition_order`, so that what a sample or an input is at any instant depends only on the set of
faults acting on it then.
docs/faults.md lists the kinds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from enum import Enum
from pathlib import Path

import numpy as np

from ..errors import LgcfError
from ..fields import INF, FieldError, build, check, check_fields, check_keys, choice, num
from ..fileio import is_number_text, read_toml
from ..params import AXES, FacilityParams
from ..params.schema import RAILS
from ..paths import DesiredPath
from . import drive_faults as dr


class Stage(Enum):
    """Where a fault's effect runs and what it edits in place; the value is the effect's signature."""

    VISION = ("effect(frame_t_s, z, fault): one axis's vision frames z (m, NaN = no frame; a fault with an axis "
              "sees its axis's only), before the run")
    CABLE_ANGLE = "effect(t_s, departure_rad, fault): the cable-angle readings (samples, 2 axes), before the run"
    TELEMETRY = ("effect(t_s, arrival_s, accel_mps2, speed_mps, fault): the telemetry packets (arrival inf = lost), "
                 "before the run")
    ROVER = "effect(t_s, accel_mps2, fault): the rover's acceleration {'x': (n,), 'y': (n,)}, before the run"
    DRIVE = ("effect(drive, params, fault): the drive kernel's inputs (DriveInputs), set from their nominal values "
             "and every fault active at each drive fault's start and end")


class Target(Enum):
    """What a fault acts on: its text, its stage, the sensor a run needs for it beyond the vision ("": none)
    and whether it needs the planar bridge."""

    VISION = "the vision frames", Stage.VISION, "", False
    CABLE_ANGLE = "the cable-angle readings", Stage.CABLE_ANGLE, "cable-angle", False
    TELEMETRY = "the telemetry packets", Stage.TELEMETRY, "telemetry", False
    ROVER = "the rover's acceleration", Stage.ROVER, "", False
    ENCODERS = "every motor's encoder", Stage.DRIVE, "", False
    ENCODER = "one motor's encoder", Stage.DRIVE, "", False
    MOTOR = "one motor", Stage.DRIVE, "", False
    BUS = "every drive's dc bus", Stage.DRIVE, "", False
    RAIL = "the crane's wheels on one rail", Stage.DRIVE, "", True
    WHEEL = "one motor's wheel", Stage.DRIVE, "", True
    SCALE = "one end truck's scale", Stage.DRIVE, "", True

    def __new__(cls, text: str, stage: Stage, sensor: str, planar: bool):
        member = object.__new__(cls)
        member._value_ = text
        member.stage, member.sensor, member.planar = stage, sensor, planar
        return member


class Window(Enum):
    """What a fault's times mean; a timed window has ``duration_s`` and ends at ``start_s + duration_s``."""

    SAMPLE = "the first sample at or after start_s"
    DROPOUT = "no samples in [start_s, start_s + duration_s)"
    HOLD = "every sample in [start_s, start_s + duration_s) repeats the last one before it"
    SPAN = "acts in [start_s, start_s + duration_s) only"
    STEP = "acts from start_s to the end of the run"

    @property
    def timed(self) -> bool:
        return self in (Window.DROPOUT, Window.HOLD, Window.SPAN)


class Combine(Enum):
    """How faults acting on the same data at once combine; their stage applies them in this order (members
    first to last, then by start time, then as given: :func:`composition_order`), so that each class's
    effects commute and a later class acts on what the earlier ones made."""

    FACTOR = "factors multiply: the data x the product of the active faults' factors"
    OFFSET = "offsets add: the data + the sum of the active faults' offsets"
    HOLD = ("holds merge: a sample in the union of the windows repeats the last sample before the stretch of "
            "the union it lies in, with the offsets that sample carried")
    LOSS = "losses unite: a sample or part lost by any active fault is lost, whatever else acts on it"


@dataclass(frozen=True)
class FaultKind:
    """One kind of fault: its name, the :class:`Fault` fields it takes (``start_s`` first; ``duration_s`` iff
    its window is timed), its target, its window, how it combines with faults acting at once, its effect (the
    signature of its target's stage) and what it does."""

    name: str
    fields: tuple[str, ...]
    target: Target
    window: Window
    combine: Combine
    effect: Callable
    text: str

    def __post_init__(self):
        declared = [f.name for f in fields(Fault)]
        unknown = [n for n in self.fields if n not in declared or n == "kind"]
        if self.fields[:1] != ("start_s",) or unknown:
            raise ValueError(f"fault kind {self.name}: fields must be start_s and fields of Fault, got {self.fields}")
        if ("duration_s" in self.fields) != self.window.timed:
            raise ValueError(f"fault kind {self.name}: a {self.window.name} window "
                             f"{'needs' if self.window.timed else 'takes no'} duration_s")
        if (self.window is Window.HOLD) != (self.combine is Combine.HOLD) or (
                self.window is Window.DROPOUT and self.combine is not Combine.LOSS):
            raise ValueError(f"fault kind {self.name}: a {self.window.name} window cannot combine as "
                             f"{self.combine.name}")
        if self.target.stage is Stage.DRIVE and self.combine is Combine.LOSS and self.window is not Window.STEP:
            raise ValueError(f"fault kind {self.name}: a drive part's loss lasts to the end of the run (a STEP window)")


@dataclass(frozen=True)
class Fault:
    """One injected fault (a kind of :data:`FAULT_KINDS`); unused fields keep their defaults. Validated on
    construction."""

    kind: str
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
        check("kind", self.kind, kind_declaration())
        check_fields(self)

    @property
    def spec(self) -> FaultKind:
        """The declaration of this fault's kind."""
        return FAULT_KINDS[self.kind]

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def label(self) -> str:
        """Short description for tables and event logs."""
        parts = [f"{k}={getattr(self, k)}" for k in self.spec.fields]
        return f"{self.kind}({', '.join(parts)})"


def kind_declaration() -> dict:
    """The declaration (:mod:`lgcf.fields`) of a fault's ``kind``: one of the kinds of :data:`FAULT_KINDS`."""
    return {"choices": tuple(FAULT_KINDS)}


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


def make_fault(data: dict, where: str, params: FacilityParams | None = None) -> Fault:
    """A validated Fault from a dict (a TOML table or parsed CLI text); errors name ``where`` and the field."""
    params = params or FacilityParams()
    if not isinstance(data, dict) or "kind" not in data:
        raise FieldError(f"{where}: a fault needs a kind, one of {', '.join(FAULT_KINDS)}")
    kind = check(f"{where}.kind", data["kind"], kind_declaration())
    spec = FAULT_KINDS[kind]
    check_keys(f"{where}.", data, ("kind", *spec.fields), f" for kind = {kind!r}")
    fault = build(Fault, data, f"{where}.")
    for name in spec.fields:
        if name in NO_EFFECT and getattr(fault, name) == NO_EFFECT[name][0]:
            what = f" = {data[name]!r}: a {kind} with it" if name in data else f": missing, a {kind} without it"
            raise FieldError(f"{where}.{name}{what} does nothing, must be {NO_EFFECT[name][1]}")
    n_motors = params.axis(fault.axis).n_motors
    if "motor" in spec.fields and fault.motor >= n_motors:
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
        if f.spec.target.stage is Stage.DRIVE and fidelity != "drive":
            raise LgcfError(f"fault {f.kind} acts on the drives: it needs --fidelity drive")
        if f.spec.target.planar and not (params or FacilityParams()).bridge.planar:
            raise LgcfError(f"fault {f.kind} acts on the planar bridge: it needs bridge.model = 'planar' "
                            f"(or --sync)")


def check_sensor_faults(faults, sensors) -> None:
    """A cable-angle or telemetry fault needs that sensor among the run's ``sensors``."""
    for f in faults:
        need = f.spec.target.sensor
        if need and need not in sensors:
            raise LgcfError(f"fault {f.kind} acts on the {need} sensor: it needs --sensors with {need}")


def composition_order(faults) -> list[Fault]:
    """``faults`` in the order their stage applies them: by their kinds' :class:`Combine` (factors and offsets,
    then holds, then losses), then by start time (a hold starting inside an earlier one repeats what that
    one holds), then as given."""
    return sorted(faults, key=lambda f: (list(Combine).index(f.spec.combine), f.start_s))


def in_window(t_s: np.ndarray, f: Fault) -> np.ndarray:
    """Which of the times ``t_s`` (s) lie in the window [start_s, start_s + duration_s) of fault ``f``."""
    return (t_s >= f.start_s) & (t_s < f.end_s)


def blank_window(t_s: np.ndarray, values: np.ndarray, f: Fault) -> None:
    """In place: the samples of ``values`` (time along the first axis) in the window of fault ``f`` missing
    (NaN, a DROPOUT window) or, in a HOLD window, each the last sample before it (a frozen or stuck sensor)."""
    window = in_window(t_s, f)
    if f.spec.window is not Window.HOLD:
        values[window] = np.nan
        return
    before = np.flatnonzero(t_s < f.start_s)
    if before.size:
        values[window] = values[before[-1]]


# The vision frames (Sec. 4.1).

def vision_outlier(frame_t_s: np.ndarray, z: np.ndarray, f: Fault) -> None:
    """The first frame at or after start_s offset by magnitude_m."""
    j = int(np.searchsorted(frame_t_s, f.start_s))
    if j < len(z):
        z[j] += f.magnitude_m


def apply_vision_faults(frame_t_s: np.ndarray, z: np.ndarray, axis_index: int, faults) -> np.ndarray:
    """Vision frames of one axis with the vision faults applied (NaN = no frame); a fault with an ``axis``
    acts on that axis's frames only."""
    z = np.array(z, dtype=float)
    for f in composition_order(f for f in faults if f.spec.target is Target.VISION
                               and ("axis" not in f.spec.fields or AXES.index(f.axis) == axis_index)):
        f.spec.effect(frame_t_s, z, f)
    return z


# The cable-angle readings (docs/sensors.md).

def angle_bias(t_s: np.ndarray, departure_rad: np.ndarray, f: Fault) -> None:
    """That axis's reading offset by angle_rad from start_s on."""
    departure_rad[t_s >= f.start_s, AXES.index(f.axis)] += f.angle_rad


def apply_angle_faults(stream, faults):
    """A :class:`lgcf.sensors.cable_angle.AngleStream` with the cable-angle faults applied (NaN = no sample)."""
    dep = np.array(stream.departure_rad, dtype=float)
    for f in composition_order(f for f in faults if f.spec.target is Target.CABLE_ANGLE):
        f.spec.effect(stream.t_s, dep, f)
    return stream._replace(departure_rad=dep)


# The telemetry packets (docs/sensors.md).

def telemetry_loss(t_s, arrival_s, accel_mps2, speed_mps, f: Fault) -> None:
    """The packets sampled in the window never arrive."""
    arrival_s[in_window(t_s, f)] = np.inf


def telemetry_latency(t_s, arrival_s, accel_mps2, speed_mps, f: Fault) -> None:
    """The packets sampled in the window arrive latency_s later."""
    arrival_s[in_window(t_s, f)] += f.latency_s


def telemetry_bias(t_s, arrival_s, accel_mps2, speed_mps, f: Fault) -> None:
    """That axis's acceleration + accel_mps2 from start_s on, and its speed + the offset's integral (an
    inertial solution integrates its own acceleration)."""
    after, a = t_s >= f.start_s, AXES.index(f.axis)
    accel_mps2[after, a] += f.accel_mps2
    speed_mps[after, a] += f.accel_mps2 * (t_s[after] - f.start_s)


def apply_telemetry_faults(stream, faults):
    """A :class:`lgcf.sensors.telemetry.TelemetryStream` with the telemetry faults applied (arrival inf =
    lost)."""
    arrival, accel, speed = (np.array(a, dtype=float) for a in (stream.arrival_s, stream.accel_mps2, stream.speed_mps))
    for f in composition_order(f for f in faults if f.spec.target is Target.TELEMETRY):
        f.spec.effect(stream.t_s, arrival, accel, speed, f)
    return stream._replace(arrival_s=arrival, accel_mps2=accel, speed_mps=speed)


# The rover's path (Sec. 4.1).

def rover_overrun(t_s: np.ndarray, accel_mps2: dict, f: Fault) -> None:
    """The rover adds accel_mps2 to its acceleration along that axis in the window."""
    accel_mps2["x" if f.axis == "crane" else "y"][in_window(t_s, f)] += f.accel_mps2


def apply_rover_faults(path, faults):
    """The desired path with the rover faults added to its acceleration (integrated again)."""
    overruns = [f for f in faults if f.spec.target is Target.ROVER]
    if not overruns:
        return path
    t, dt = path.t_s, path.dt_s
    acc = {"x": path.ax_mps2.copy(), "y": path.ay_mps2.copy()}
    for f in composition_order(overruns):
        f.spec.effect(t, acc, f)
    out = {}
    for c, p0 in (("x", path.x_m[0]), ("y", path.y_m[0])):
        a = acc[c][:-1]
        v = np.concatenate(([0.0], np.cumsum(a * dt)))
        out[c] = (p0 + np.concatenate(([0.0], np.cumsum(v[:-1] * dt + a * dt * dt / 2))), v)
    return DesiredPath(f"{path.name} + overrun", t, out["x"][0], out["y"][0], out["x"][1], out["y"][1],
                       acc["x"], acc["y"])


# The drive kernel's inputs (lgcf.sim.drive_kernel), during the run; the effects in .drive_faults.

def apply_drive_faults(drive: dr.DriveInputs, params: FacilityParams, faults) -> None:
    """Set the drive inputs to what the drive ``faults`` active now make them: the graded inputs from
    ``drive.nominal``, then each fault's effect in :func:`composition_order`; a wheel whose radius changed
    while rolling keeps rolling with its side."""
    k_before = drive.wheel_k.copy()
    for name, value in drive.nominal.items():
        getattr(drive, name)[:] = value
    for f in composition_order(faults):
        f.spec.effect(drive, params, f)
    dr.keep_rolling(drive, k_before)


def drive_events(faults) -> list[tuple[float, Fault, bool]]:
    """(time, fault, on) for every drive fault's start and, if its window is timed, its end; sorted by time."""
    events = []
    for f in faults:
        if f.spec.target.stage is Stage.DRIVE:
            events.append((f.start_s, f, True))
            if f.spec.window.timed:
                events.append((f.end_s, f, False))
    return sorted(events, key=lambda e: e[0])


def _kinds(*kinds: FaultKind) -> dict[str, FaultKind]:
    return {k.name: k for k in kinds}


# Every kind of fault, once: name, fields, target, window, how it combines, effect, what it does.
FAULT_KINDS = _kinds(
    FaultKind("vision_dropout", ("start_s", "duration_s"), Target.VISION, Window.DROPOUT, Combine.LOSS, blank_window,
              "no vision frames in the window (0.2-2 s in the studies)"),
    FaultKind("vision_outlier", ("start_s", "magnitude_m", "axis"), Target.VISION, Window.SAMPLE, Combine.OFFSET,
              vision_outlier, "one frame offset by magnitude_m (e.g. a 0.5 m spike)"),
    FaultKind("vision_freeze", ("start_s", "duration_s"), Target.VISION, Window.HOLD, Combine.HOLD, blank_window,
              "every frame in the window repeats the last one before it"),
    FaultKind("encoder_burst", ("start_s", "duration_s", "factor"), Target.ENCODERS, Window.SPAN, Combine.FACTOR,
              dr.encoder_burst, "encoder noise (angle and speed) times factor"),
    FaultKind("encoder_loss", ("start_s", "axis", "motor"), Target.ENCODER, Window.STEP, Combine.LOSS, dr.encoder_loss,
              "that motor's encoder is lost for the rest of the run"),
    FaultKind("motor_failure", ("start_s", "axis", "motor"), Target.MOTOR, Window.STEP, Combine.LOSS, dr.motor_failure,
              "that motor delivers zero torque from start_s on"),
    FaultKind("bus_sag", ("start_s", "duration_s", "fraction"), Target.BUS, Window.SPAN, Combine.FACTOR, dr.bus_sag,
              "dc-bus voltage of every drive x (1 - fraction)"),
    FaultKind("rover_overrun", ("start_s", "duration_s", "accel_mps2", "axis"), Target.ROVER, Window.SPAN,
              Combine.OFFSET, rover_overrun, "the rover adds accel_mps2 to its acceleration"),
    FaultKind("angle_dropout", ("start_s", "duration_s"), Target.CABLE_ANGLE, Window.DROPOUT, Combine.LOSS,
              blank_window, "no cable-angle samples in the window"),
    FaultKind("angle_stuck", ("start_s", "duration_s"), Target.CABLE_ANGLE, Window.HOLD, Combine.HOLD, blank_window,
              "every cable-angle reading in the window repeats the last one before it"),
    FaultKind("angle_bias", ("start_s", "angle_rad", "axis"), Target.CABLE_ANGLE, Window.STEP, Combine.OFFSET,
              angle_bias, "the cable-angle reading of that axis offset by angle_rad from start_s on"),
    FaultKind("telemetry_loss", ("start_s", "duration_s"), Target.TELEMETRY, Window.DROPOUT, Combine.LOSS,
              telemetry_loss, "no telemetry packets sampled in the window arrive"),
    FaultKind("telemetry_latency", ("start_s", "duration_s", "latency_s"), Target.TELEMETRY, Window.SPAN,
              Combine.OFFSET, telemetry_latency, "packets sampled in the window arrive latency_s later"),
    FaultKind("telemetry_bias", ("start_s", "accel_mps2", "axis"), Target.TELEMETRY, Window.STEP, Combine.OFFSET,
              telemetry_bias,
              "that axis's telemetry acceleration + accel_mps2 from start_s on (its speed + the integral)"),
    FaultKind("adhesion_drop", ("start_s", "duration_s", "rail", "fraction"), Target.RAIL, Window.SPAN,
              Combine.FACTOR, dr.adhesion_drop, "adhesion of the crane wheels on that rail x (1 - fraction)"),
    FaultKind("wheel_diameter", ("start_s", "axis", "motor", "offset_m"), Target.WHEEL, Window.STEP, Combine.OFFSET,
              dr.wheel_diameter, "that motor's wheel's diameter changes by offset_m (wear)"),
    FaultKind("scale_loss", ("start_s", "rail"), Target.SCALE, Window.STEP, Combine.LOSS, dr.scale_loss,
              "that rail's end-truck scale keeps its last reading for the rest of the run"),
)
