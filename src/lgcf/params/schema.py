"""The facility's parameters composed of their parts, with the paper's values as defaults (Table 1, Table 2,
Eq. 34, Sec. 2.1, 4.1): the plant's (:mod:`.plant`), the control's (:mod:`.control`) and the sensing's
(:mod:`.sensing`), each table a frozen dataclass validated on construction (:mod:`.base`); the true plant's
departures from the nominal (``plant`` overrides) and dotted-path copies.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from ..fields import num, sub
from .base import ParameterError, Params
from .control import (
    AxisLoopParams,
    DriveParams,
    LQIParams,
    MPCParams,
    PIParams,
    PositionLoopParams,
    PreviewParams,
    SupervisorParams,
    crane_loop,
    trolley_loop,
)
from .plant import (
    RAILS,
    SYNC_SCHEMES,
    AxisParams,
    BridgeParams,
    MotorParams,
    RoverParams,
    crane_axis,
    crane_motor,
    trolley_axis,
    trolley_motor,
)
from .sensing import CableAngleParams, EstimatorParams, FusionParams, SensorParams, TelemetryParams

__all__ = [
    "AXES", "PLANT_KEYS", "RAILS", "SYNC_SCHEMES", "AxisLoopParams", "AxisParams", "BridgeParams",
    "CableAngleParams", "DriveParams", "EstimatorParams", "FacilityParams", "FusionParams", "LQIParams",
    "MPCParams", "MotorParams", "PIParams", "ParameterError", "Params", "PositionLoopParams", "PreviewParams",
    "RoverParams", "SensorParams", "SupervisorParams", "TelemetryParams", "check_plant_key", "crane_axis",
    "crane_loop", "crane_motor", "flat_keys", "nested", "trolley_axis", "trolley_loop", "trolley_motor",
    "with_plant_values", "with_values",
]


@dataclass(frozen=True)
class FacilityParams(Params):
    """Everything lgcf needs: both axes, the position loop, the sensors and the rover."""

    gravity_mps2: float = num(9.81, 0.1, 100, unit="m/s^2")
    crane: AxisParams = sub(crane_axis)
    trolley: AxisParams = sub(trolley_axis)
    position_loop: PositionLoopParams = sub(PositionLoopParams)
    sensors: SensorParams = sub(SensorParams)
    drive: DriveParams = sub(DriveParams)
    rover: RoverParams = sub(RoverParams)
    estimator: EstimatorParams = sub(EstimatorParams)
    cable_angle: CableAngleParams = sub(CableAngleParams)
    telemetry: TelemetryParams = sub(TelemetryParams)
    fusion: FusionParams = sub(FusionParams)
    supervisor: SupervisorParams = sub(SupervisorParams)
    bridge: BridgeParams = sub(BridgeParams)
    plant: tuple = ()  # the true plant's departures from the nominal: sorted (dotted key, value) pairs

    def __post_init__(self):
        super().__post_init__()
        pairs = tuple(sorted((str(k), v) for k, v in dict(self.plant).items()))
        for key, _ in pairs:
            check_plant_key(key)
        object.__setattr__(self, "plant", pairs)
        if pairs:
            self.plant_params()  # validates the values

    def axis(self, name: str) -> AxisParams:
        """The axis called ``crane`` or ``trolley``."""
        return getattr(self, _axis_name(name))

    def loop(self, name: str) -> AxisLoopParams:
        """Controller tuning of the axis called ``crane`` or ``trolley``."""
        return getattr(self.position_loop, _axis_name(name))

    def plant_params(self) -> FacilityParams:
        """The true plant: these (nominal) parameters with the ``plant`` overrides applied. The controllers
        (inner loops, feed-forward, position loop, estimator) read the nominal set, the simulated plant
        this one; with no overrides the two are equal."""
        if not self.plant:
            return self
        base = FacilityParams(**{f.name: getattr(self, f.name) for f in fields(self) if f.name != "plant"})
        try:
            return with_values(base, dict(self.plant))
        except ParameterError as exc:
            raise ParameterError(f"plant.{exc}") from None

    def to_dict(self) -> dict:
        out = super().to_dict()
        out["plant"] = nested(dict(self.plant))
        return out

    @property
    def cable_force_n(self) -> float:
        """The cable's pull on the trolley (N): ``bridge.cable_force_n`` where set, else the compensated part of
        the rover's weight, compensated_fraction x rover.mass_kg x gravity (Sec. 4.1: 5/6 m g)."""
        if self.bridge.cable_force_n is not None:
            return self.bridge.cable_force_n
        return self.rover.compensated_fraction * self.rover.mass_kg * self.gravity_mps2

    @classmethod
    def from_dict(cls, data: dict, prefix: str = "", base=None):
        """As :meth:`Params.from_dict`; a ``plant`` table holds the true plant's overrides with the nominal's
        keys (e.g. ``[plant.crane] mass_kg = 14000``), merged into those of ``base``. Refused: a table that
        sets ``bridge.cable_force_n`` and a quantity it derives from (:data:`CABLE_SOURCES`) beyond
        :data:`CABLE_FORCE_REL_TOL` of each other."""
        params = cls._from_tables(data, prefix, base)
        check_cable_force(flat_keys(data) if isinstance(data, dict) else {}, params, prefix)
        return params

    @classmethod
    def _from_tables(cls, data: dict, prefix: str = "", base=None):
        if not isinstance(data, dict) or "plant" not in data:
            return super().from_dict(data, prefix, base)
        data = dict(data)
        plant_table = data.pop("plant")
        if not isinstance(plant_table, dict):
            raise ParameterError(f"{prefix}plant: must be a table, got {plant_table!r}")
        params = super().from_dict(data, prefix, base)
        pairs = {**dict(params.plant), **flat_keys(plant_table)}
        return FacilityParams(**{f.name: getattr(params, f.name) for f in fields(params) if f.name != "plant"},
                              plant=tuple(pairs.items()))


AXES = ("crane", "trolley")

# what the cable force derives from (FacilityParams.cable_force_n), and how far a table that sets both may let
# them part: a cable force written by hand to three figures
CABLE_SOURCES = ("rover.mass_kg", "rover.compensated_fraction", "gravity_mps2")
CABLE_FORCE_REL_TOL = 0.01


def check_cable_force(values: dict, params: FacilityParams, prefix: str = "") -> None:
    """Refuse dotted-path ``values`` that set ``bridge.cable_force_n`` and one of :data:`CABLE_SOURCES`
    inconsistently: the force beyond :data:`CABLE_FORCE_REL_TOL` of compensated_fraction m g."""
    sources = [k for k in CABLE_SOURCES if k in values]
    if values.get("bridge.cable_force_n") is None or not sources:
        return
    r = params.rover
    derived = r.compensated_fraction * r.mass_kg * params.gravity_mps2
    force = params.bridge.cable_force_n
    if abs(force - derived) > CABLE_FORCE_REL_TOL * derived:
        raise ParameterError(
            f"{prefix}bridge.cable_force_n = {force!r}: contradicts {prefix}{sources[0]} = {values[sources[0]]!r} "
            f"(compensated_fraction x rover.mass_kg x gravity_mps2 = {derived:.6g} N); must be within "
            f"{CABLE_FORCE_REL_TOL:.0%} of it, or leave bridge.cable_force_n out (derived)")


# what the ``plant`` overrides may set: the physical quantities of the axes, their motors and the kinematic
# speed-loop lag; not the motor count (the arrays' structure) nor the controllers' limits and tuning; and the
# true rover sensors and cable, which the estimator knows only by their nominal values (its sensor model)
PLANT_AXIS_KEYS = ("mass_kg", "wheel_radius_m", "gear_ratio", "rolling_friction", "travel_m")
PLANT_MOTOR_KEYS = ("dc_bus_v", "inductance_h", "resistance_ohm", "flux_wb", "inertia_kgm2", "damping_nms")
SENSING_KEYS = (("sensors.vision_noise_m", "sensors.vision_delay_samples")
                + tuple(f"cable_angle.{f.name}" for f in fields(CableAngleParams))
                + tuple(f"telemetry.{f.name}" for f in fields(TelemetryParams))
                + ("rover.cable_height_m", "rover.cable_mass_kgpm", "rover.cable_damping_ratio"))
PLANT_KEYS = (tuple(f"{a}.{k}" for a in ("crane", "trolley") for k in PLANT_AXIS_KEYS)
              + tuple(f"{a}.motor.{k}" for a in ("crane", "trolley") for k in PLANT_MOTOR_KEYS)
              + ("gravity_mps2", "drive.adhesion_scale", "position_loop.speed_loop_tau_s") + SENSING_KEYS)


def check_plant_key(key: str) -> None:
    """Refuse a ``plant`` override that is not a physical quantity of the plant (:data:`PLANT_KEYS`)."""
    if key not in PLANT_KEYS:
        raise ParameterError(f"plant.{key}: not a plant quantity (allowed: {', '.join(PLANT_KEYS)})")


def flat_keys(data: dict, prefix: str = "") -> dict:
    """Nested tables as dotted-path values: {"a": {"b": 1}} -> {"a.b": 1} (the inverse of :func:`nested`)."""
    out = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(flat_keys(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _axis_name(name: str) -> str:
    if name not in AXES:
        raise ParameterError(f"axis = {name!r}: must be one of {', '.join(AXES)}")
    return name


def nested(values: dict) -> dict:
    """Dotted-path values as nested tables: {"a.b": 1} -> {"a": {"b": 1}}."""
    data = {}
    for path, v in values.items():
        node = data
        *head, last = path.split(".")
        for key in head:
            node = node.setdefault(key, {})
        node[last] = v
    return data


def with_values(params: Params, values: dict):
    """A copy of ``params`` with dotted-path overrides, e.g. ``{"crane.mass_kg": 14000.0}``; validated."""
    return type(params).from_dict(nested(values), base=params)


def with_plant_values(params: FacilityParams, values: dict) -> FacilityParams:
    """A copy of ``params`` whose true plant departs from the nominal by the dotted-path ``values`` (merged
    into its ``plant`` overrides; keys of :data:`PLANT_KEYS`); the nominal is unchanged. Validated."""
    return FacilityParams.from_dict({"plant": nested(values)}, base=params)
