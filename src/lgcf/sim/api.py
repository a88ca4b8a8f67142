"""Python entry point: ``simulate(path, controller, ...)`` -> :class:`SimulationResult`."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import NamedTuple

import numpy as np

import lgcf

from ..analysis.metrics import drive_duty_summary, drive_limits_summary, summarize
from ..choices import FIDELITIES
from ..controller.intake import arrived
from ..controller.packets import log_header, log_text, vision_packets
from ..controller.unit import ControllerUnit
from ..errors import LgcfError
from ..estimation.fusion import fuse
from ..fields import SEED, check
from ..limits import check_budget
from ..params import AXES, FacilityParams
from ..params.schema import BridgeParams, DriveParams, flat_keys
from ..paths import DesiredPath, load_path
from ..position.model import command_travel_m
from ..position.registry import controller_spec, controllers_with
from ..safety.faults import apply_rover_faults, check_fault_times, check_fidelity, check_sensor_faults
from ..sampling import samples_in
from ..sensors.axis import noise_width
from ..sensors.cable_angle import bow_gain_rad_per_mps2, first_mode_radps
from .closed_loop import CHUNK_STEPS, run_closed_loop
from .drive_arrays import bus_windows_used_s
from .kinematic import run_kinematic
from .results import SimulationResult
from .rover_sensors import (
    ROVER_SENSORS,
    STREAM_SAMPLE_BYTES,
    faulted_vision,
    fusion_input,
    stream_samples,
    streams_text,
)

# what the controllers' reference comes from: the vision (the facility's sensor, Sec. 4.1) or, as a
# counterfactual of the reproduction's assumptions study only, the rover's own path
REFERENCE_SOURCES = ("vision", "estimate", "path")


def rover_truth(desired, params: FacilityParams) -> tuple[np.ndarray, np.ndarray]:
    """The position steps' instants t_k = k Ts (s) over the path and the rover's true (X, Y) then (n, 2)."""
    t = np.arange(samples_in(desired.duration_s, params.position_loop.Ts)) * params.position_loop.Ts
    x, y, _, _ = desired.at(t)
    return t, np.column_stack([x, y])


def told_future(desired, t: np.ndarray, preview: bool) -> tuple:
    """The table of a controller told the rover's future (``reference_source = "path"``): the path's position
    at t_k and, with ``preview``, its speed and acceleration; no deviation, no stream watched."""
    ref = np.zeros((len(t), 2, 3))
    ref[:, :, 0] = np.column_stack(desired.at(t)[:2])
    if preview:
        ref[:, :, 1] = np.column_stack(desired.at(t)[2:])
        ref[:, :, 2] = np.column_stack([np.interp(t, desired.t_s, a) for a in (desired.ax_mps2, desired.ay_mps2)])
    return ref, np.full((len(t), 2), np.nan), np.zeros((len(t), 0, 2))


def fused_table(desired, params: FacilityParams, seed: int, sensors: tuple, faults, t, start) -> tuple:
    """The fusion estimator's (:mod:`lgcf.estimation.fusion`) estimate on ``sensors`` at the instants ``t``,
    computed before the loop from the sensors' samples: (table, sensor statistics, events)."""
    cable = (bow_gain_rad_per_mps2(params), first_mode_radps(params))
    inputs = tuple(fusion_input(name, desired, params, seed, faults, cable[0]) for name in sensors)
    est = fuse(t, inputs, tuple(start), params, cable)
    return (est.state, est.sigma_m, est.age_s), est.stats, est.events


def build_unit(desired, params: FacilityParams, controller: str, seed: int, sensors: tuple, faults,
               reference_source: str, t: np.ndarray, rover: np.ndarray, x0: np.ndarray) -> tuple:
    """The run's controller unit (:class:`lgcf.controller.unit.ControllerUnit`) and the fusion's statistics
    and events (None, [] without it): the held frame for the paper's controllers, the vision estimator for a
    preview controller (or every controller with ``reference_source = "estimate"``), the fused estimate on
    sensors beyond the vision, the path itself with ``reference_source = "path"``."""
    preview = controller_spec(controller).preview
    if reference_source == "path":
        return ControllerUnit(params, controller, rover[0], x0, "table", told_future(desired, t, preview), ()), None, []
    if sensors != DEFAULT_SENSORS:
        table, stats, events = fused_table(desired, params, seed, sensors, faults, t, rover[0])
        return ControllerUnit(params, controller, rover[0], x0, "table", table, sensors), stats, events
    estimator = "vision" if preview or reference_source == "estimate" else "hold"
    return ControllerUnit(params, controller, rover[0], x0, estimator), None, []


DEFAULT_SENSORS = ("vision",)

# the parameters each fidelity's engine never reads (dotted keys; a key ending in "." stands for every key under
# it): the kinematic axis follows its speed command, so it has no drive train, motors, drives or drive sensors
# (drive.rated_overshoot, a tolerance of the metrics, is read at every fidelity); the drive has no kinematic lag
_DRIVE_TRAIN = ("mass_kg", "n_motors", "wheel_radius_m", "gear_ratio", "rolling_friction", "design_speed_mps",
                "motor.")
IGNORED_AT = {
    "kinematic": (*(f"{a}.{k}" for a in AXES for k in _DRIVE_TRAIN),
                  *(f"drive.{f.name}" for f in fields(DriveParams) if f.name != "rated_overshoot"),
                  "bridge.", "sensors.drive_period_s", "sensors.encoder_bits",
                  "sensors.encoder_angle_noise_rad", "sensors.encoder_speed_noise_radps", "sensors.current_noise_a",
                  "sensors.drive_delay_samples", "sensors.encoder_speed_delayed", "sensors.scale_period_s"),
    "drive": ("position_loop.speed_loop_tau_s",),
}
RIGID_IGNORED = tuple(f"bridge.{f.name}" for f in fields(BridgeParams) if f.name != "model")


def ignored_by(key: str, fidelity: str, params: FacilityParams) -> bool:
    """Whether a run at ``fidelity`` never reads the parameter ``key`` (dotted; a ``plant.`` override as its
    nominal key): :data:`IGNORED_AT`, and with the rigid crane (``bridge.model``) every other bridge key."""
    key = key.removeprefix("plant.")
    ignored = IGNORED_AT[fidelity] + (() if params.bridge.planar else RIGID_IGNORED)
    return any(key == k or (k.endswith(".") and key.startswith(k)) for k in ignored)


def ignored_parameters(params: FacilityParams, fidelity: str) -> list[str]:
    """The parameters ``params`` sets apart from the defaults that a run at ``fidelity`` never reads (sorted
    dotted keys; the true plant's overrides as ``plant.<key>``): set, they change nothing."""
    default = flat_keys(FacilityParams().to_dict())
    values = flat_keys(params.to_dict())
    return sorted(k for k, v in values.items() if default.get(k) != v and ignored_by(k, fidelity, params))


def check_sensors(sensors, preview: bool) -> tuple:
    """The sensor names as a tuple in the order of :data:`lgcf.sim.rover_sensors.ROVER_SENSORS`; refused: an
    unknown or repeated name, none, or sensors beyond the vision for a controller that does not take the rover
    estimate (only the preview controllers use the fused estimate)."""
    names, known = tuple(sensors), tuple(ROVER_SENSORS)
    for name in names:
        if name not in known:
            raise LgcfError(f"sensors: {name!r} is not a sensor, must be among {', '.join(known)}")
    if not names or len(set(names)) != len(names):
        raise LgcfError(f"sensors = {','.join(names)!r}: must name one or more of {', '.join(known)}, each once")
    ordered = tuple(n for n in known if n in names)
    if ordered != DEFAULT_SENSORS and not preview:
        raise LgcfError(f"sensors = {','.join(ordered)!r}: only a preview controller "
                        f"({', '.join(controllers_with(preview=True))}) uses sensors beyond the vision")
    return ordered


class PreparedRun(NamedTuple):
    """A run before its loop: the position steps' instants (s), the rover's true (X, Y) then (n, 2), the axes'
    start (m), the controller unit, the vision's packets (rows of PK_* sorted by arrival), the fusion's
    statistics and events (None, [] without it)."""

    t_s: np.ndarray
    rover_m: np.ndarray
    x0_m: np.ndarray
    unit: ControllerUnit
    packets: np.ndarray
    sensor_stats: dict | None
    events: list


def prepare_run(desired, params: FacilityParams, controller: str, seed: int = 0, sensors: tuple = DEFAULT_SENSORS,
                faults=(), reference_source: str = "vision") -> PreparedRun:
    """What the engines take for a run of ``controller`` following ``desired`` (its rover faults applied):
    the unit (:func:`build_unit`) and the packets its sensors send (faults applied)."""
    t, rover = rover_truth(desired, params)
    x0 = start_positions(rover[0], params)
    unit, stats, events = build_unit(desired, params, controller, seed, sensors, faults, reference_source, t, rover,
                                     x0)
    return PreparedRun(t, rover, x0, unit, vision_packets(faulted_vision(desired, params, seed, faults)), stats,
                       events)


def references(run: PreparedRun) -> tuple[np.ndarray, np.ndarray]:
    """The reference rows (n, 2, 3) and held frames (n, 2) the run's unit forms at each step from its packets
    alone (its estimator does not read the axes: the axes are held at their start here)."""
    unit, Ts = run.unit, run.unit.Ts
    unit.reset()
    ref, held = np.empty((len(run.t_s), 2, 3)), np.empty((len(run.t_s), 2))
    bounds = np.concatenate([[0], arrived(run.packets, np.arange(len(run.t_s)) * Ts, Ts)])
    for k in range(len(run.t_s)):
        unit.step(k, run.packets[bounds[k]:bounds[k + 1]], run.x0_m, (0.0, 0.0))
        ref[k], held[k] = unit.reference, unit.held
    return ref, held


def to_signals(t, rover, logs) -> dict:
    """Named signals (SI units in the names) of a run from the engine's logs."""
    sig = {"t_s": t, "rover_x_m": rover[:, 0], "rover_y_m": rover[:, 1], "vision_x_m": logs["held"][:, 0],
           "vision_y_m": logs["held"][:, 1], "reference_x_m": logs["ref"][:, 0], "reference_y_m": logs["ref"][:, 1]}
    for a, name in enumerate(AXES):
        sig[f"{name}_position_m"] = logs["pos"][:, a]
        sig[f"{name}_speed_mps"] = logs["speed"][:, a]
        sig[f"{name}_speed_cmd_mps"] = logs["cmd"][:, a]
        sig[f"{name}_error_m"] = logs["pos"][:, a] - rover[:, a]
    sig["error_m"] = np.hypot(sig["crane_error_m"], sig["trolley_error_m"])
    if "current" in logs:
        for m, name in enumerate(logs["motor_axis"]):
            sig[f"motor{m}_{name}_current_a"] = logs["current"][:, m]
            sig[f"motor{m}_{name}_torque_nm"] = logs["torque"][:, m]
    if "skew_m" in logs:
        sig["skew_m"] = logs["skew_m"]
        sig["skew_measured_m"] = logs["skew_measured_m"]
    return sig


def start_positions(rover_start, params: FacilityParams) -> np.ndarray:
    """Initial axis positions (m): under the rover's start, inside the travel the command may use (a path
    starting on the field edge, like paths 1, 2 and 4, starts its axis one travel margin inside)."""
    limits = np.array([command_travel_m(params.axis(name)) for name in AXES])
    return np.clip(rover_start, -limits, limits)


STEP_FLOATS = 72  # floats kept per position step: reference, logs, signals, the watchdog's ages and deviations, copies


def run_cost(duration_s: float, params: FacilityParams, fidelity: str,
             sensors: tuple = DEFAULT_SENSORS) -> tuple[float, float]:
    """(work in simulation steps, memory in bytes) of one run over ``duration_s`` seconds with the rover's
    ``sensors``: one step per position step and axis, one per sample of each sensor's stream and filter run
    through the fusion, and at drive fidelity one per drive tick and motor (memory: the per-step arrays, each
    stream's samples (:data:`~lgcf.sim.rover_sensors.STREAM_SAMPLE_BYTES` per sample of a channel on an axis;
    the vision alone: its frames) and, at drive fidelity, a chunk's sensor noise)."""
    steps = duration_s / params.position_loop.Ts + 1
    samples = sum(stream_samples(sensors, duration_s, params).values())
    work, memory = steps * len(AXES), steps * STEP_FLOATS * 8 + samples * STREAM_SAMPLE_BYTES
    if sensors != DEFAULT_SENSORS:
        work += samples * len(sensors)  # the filter on all sensors and without each but the referee
    if fidelity == "drive":
        ticks = round(params.position_loop.Ts / params.sensors.drive_period_s)
        motors = sum(params.axis(a).n_motors for a in AXES)
        work += steps * ticks * motors
        memory += min(steps, CHUNK_STEPS) * ticks * noise_width(motors, len(AXES)) * 8
    return work, memory


def check_path_duration(desired: DesiredPath, params: FacilityParams) -> None:
    """Refuse a path too short for the position loop to see the rover: it must outlast the vision delay
    (vision_delay_samples + 1 frame periods) and one position step."""
    s, Ts = params.sensors, params.position_loop.Ts
    need = (s.vision_delay_samples + 1) * s.vision_period_s
    if desired.duration_s < need:
        raise LgcfError(f"path {desired.name}: lasts {desired.duration_s:g} s, must last at least {need:g} s "
                        f"(sensors.vision_delay_samples + 1 = {s.vision_delay_samples + 1} vision periods of "
                        f"{s.vision_period_s:g} s)")
    if desired.duration_s < Ts:
        raise LgcfError(f"path {desired.name}: lasts {desired.duration_s:g} s, must last at least one position "
                        f"step (position_loop.Ts = {Ts:g} s)")


def check_drive_ticks(params: FacilityParams) -> None:
    """At drive fidelity each position step runs a whole number of drive ticks: refuse a Ts that is not one
    (it would run the position loop at another rate than asked, silently)."""
    Ts, period = params.position_loop.Ts, params.sensors.drive_period_s
    if abs(Ts / period - round(Ts / period)) > 1e-6 * Ts / period:
        raise LgcfError(f"position_loop.Ts = {Ts!r}: must be a whole number of drive periods "
                        f"(sensors.drive_period_s = {period!r} s) at drive fidelity")


def check_seed(seed, name: str = "seed") -> int:
    """``seed`` checked against :data:`lgcf.fields.SEED` (the sweeps' range), as an int."""
    return check(name, seed, SEED, LgcfError)


def check_run_args(fidelity: str, seed, reference_source: str = "vision") -> int:
    """The seed as an int; refuse an unknown fidelity or reference source, or a seed out of its range."""
    if fidelity not in FIDELITIES:
        raise LgcfError(f"fidelity = {fidelity!r}: must be one of {', '.join(FIDELITIES)}")
    if reference_source not in REFERENCE_SOURCES:
        raise LgcfError(f"reference_source = {reference_source!r}: must be one of {', '.join(REFERENCE_SOURCES)}")
    return check_seed(seed)


def simulate(
    path: str | int | DesiredPath = 1,
    controller: str = "pi",
    fidelity: str = "kinematic",
    params: FacilityParams | None = None,
    seed: int = 0,
    faults=(),
    sensors=DEFAULT_SENSORS,
    reference_source: str = "vision",
    packet_log: bool = False,
) -> SimulationResult:
    """Simulate both axes following ``path`` (1-4, a CSV file name, or a DesiredPath) with the named
    position controller on every axis; ``seed`` drives the path noise and every sensor; ``faults``
    (:class:`lgcf.safety.faults.Fault`) are injected at their times; ``sensors`` (of
    :data:`lgcf.sim.rover_sensors.ROVER_SENSORS`) are the rover's sensors (default the paper's vision);
    ``reference_source`` is one of :data:`REFERENCE_SOURCES` (:func:`build_unit`); with ``packet_log`` the
    result holds the controller unit's inputs as a packet log (:mod:`lgcf.controller.packets`), which
    ``lgcf replay`` feeds through the unit again."""
    params = params or FacilityParams()
    seed = check_run_args(fidelity, seed, reference_source)
    check_fidelity(faults, fidelity, params)
    desired = path if isinstance(path, DesiredPath) else load_path(str(path), seed=seed, params=params)
    if fidelity == "drive":
        check_drive_ticks(params)
    elif params.bridge.planar:
        raise LgcfError("bridge.model = 'planar': needs fidelity = 'drive' (the kinematic engine moves the crane "
                        "as one body)")
    preview = controller_spec(controller).preview
    sensors = check_sensors(sensors, preview)
    what = f"simulate: {desired.name}, {fidelity} fidelity, {desired.duration_s:g} s"
    if sensors != DEFAULT_SENSORS:
        what += f", sensors {streams_text(stream_samples(sensors, desired.duration_s, params), params)}"
    check_budget(what, *run_cost(desired.duration_s, params, fidelity, sensors))
    check_path_duration(desired, params)
    check_fault_times(faults, desired)
    desired = apply_rover_faults(desired, faults)
    check_sensor_faults(faults, sensors)
    if packet_log and (sensors != DEFAULT_SENSORS or reference_source == "path"):
        raise LgcfError(f"packet log: sensors = {','.join(sensors)!r}, reference_source = {reference_source!r}: "
                        "needs the vision alone and the reference_source 'vision' or 'estimate' (the fused "
                        "estimate and the told future are computed before the loop, not from packets)")
    run = prepare_run(desired, params, controller, seed, sensors, faults, reference_source)
    t, rover, x0, unit = run.t_s, run.rover_m, run.x0_m, run.unit
    if fidelity == "kinematic":
        logs = run_kinematic(params, unit, run.packets, len(t), x0, seed)
    else:
        logs = run_closed_loop(params, unit, run.packets, len(t), x0, seed, faults=faults)
    sensor_stats, estimator_events = run.sensor_stats, run.events
    rejected = unit.frames_rejected() if sensor_stats is None else sensor_stats.get("vision", {}).get("rejected", 0)
    sensor_stats = sensor_stats or {"vision": {"rejected": rejected}}
    signals = to_signals(t, rover, logs)
    meta = {
        "path": desired.name,
        "controller": controller,
        "fidelity": fidelity,
        "seed": seed,
        "lgcf_version": lgcf.__version__,
        "params": params.to_dict(),
        "faults": [f.label() for f in faults],
        "reference_source": reference_source,
        "formulation_keys": {a: c.formulation.key for a, c in zip(AXES, unit.controllers, strict=True)
                             if c.formulation is not None},
        "sensors": list(sensors),
        "sensor_stats": sensor_stats,
    }
    metrics = summarize(signals, params.plant_params())  # physical excursions: the true plant's travel
    events = sorted(logs["events"] + estimator_events, key=lambda e: e.t_s)
    metrics.update(events=[e.as_dict() for e in events], vision_frames_rejected=rejected,
                   outside_feasible_steps=logs.get("outside_feasible_steps", 0),
                   ignored_parameters=ignored_parameters(params, fidelity))
    if fidelity == "drive":
        add_drive_metrics(metrics, logs, params)
    log = log_text(log_header(params, controller, unit.spec.name), (*rover[0], *x0), run.packets, logs["inputs"],
                   params.position_loop.Ts) if packet_log else ""
    return SimulationResult(signals, meta, metrics, log)


def add_drive_metrics(metrics: dict, logs: dict, params: FacilityParams) -> None:
    """Add a drive-fidelity run's figures to its ``metrics``: the Eq. 7 limits (counted as constraint
    violations), each motor's duty and each bus's, the planar bridge's skew and wheels."""
    drive = drive_limits_summary(logs["motor_current_peak_a"], logs["motor_voltage_peak_v"], logs["motor_axis"],
                                 params)
    metrics.update(drive, constraint_violations=metrics["constraint_violations"] + drive["eq7_violations"],
                   constraint_violations_axis=metrics["constraint_violations_axis"] + drive["eq7_violations"])
    duty = drive_duty_summary(logs["motor_i2_int_a2s"], logs["bus"], logs["motor_axis"],
                              params.position_loop.Ts, params)
    metrics["thermal_window_s"] = duty.pop("thermal_window_s")
    metrics["bus_windows_s"] = bus_windows_used_s(params)
    for name, figures in duty.items():
        metrics[name].update(figures)
    if "bridge" in logs:
        metrics["bridge"] = {"model": "planar", "sync": params.bridge.sync,
                             "max_skew_measured_m": float(np.max(np.abs(logs["skew_measured_m"]))),
                             **logs["bridge"]}


@dataclass(frozen=True)
class Scenario:
    """A run described as data: ``Scenario(path=3, controller="empc-preview", fidelity="drive").run()``."""

    path: str | int | DesiredPath = 1
    controller: str = "pi"
    fidelity: str = "kinematic"
    seed: int = 0
    params: FacilityParams = field(default_factory=FacilityParams)
    faults: tuple = ()
    sensors: tuple = DEFAULT_SENSORS
    reference_source: str = "vision"

    def run(self) -> SimulationResult:
        """Simulate the scenario (:func:`simulate`)."""
        return simulate(self.path, self.controller, self.fidelity, self.params, self.seed, self.faults,
                        self.sensors, self.reference_source)
