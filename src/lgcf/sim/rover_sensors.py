"""The rover's sensors by name, each a record of what it is (:class:`RoverSensorSpec`): its cost grade, what
it measures, how its samples are built for a run and how the fusion estimator models it (docs/sensors.md).

A rover sensor sees only the rover, so its samples are built before the closed loop: ``samples(desired,
params, seed, faults)`` returns, per axis and per channel, (sampling time (s), arrival time (s; inf: lost),
value (NaN: none), raw reading (NaN: none)) with the run's faults applied; ``channels(params, bow_gain)`` the
fusion's model of each channel (:class:`lgcf.estimation.fusion.Channel`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

from ..errors import LgcfError
from ..estimation.channels import (
    angle_channels,
    angle_samples,
    telemetry_channels,
    telemetry_samples,
    vision_channels,
    vision_samples,
)
from ..estimation.fusion import SensorSamples
from ..params import FacilityParams
from ..safety.faults import apply_angle_faults, apply_telemetry_faults, apply_vision_faults
from ..safety.supervisor import drop_frozen
from ..sampling import samples_in
from ..sensors.cable_angle import measure_angle, rover_from_angle
from ..sensors.telemetry import measure_telemetry
from ..sensors.vision import measure


@dataclass(frozen=True)
class RoverSensorSpec:
    """A registered rover sensor: ``name``; ``cost`` its grade in the design study's cost proxy units
    (docs/design.md); ``measures`` what it measures (text); ``samples`` and ``channels`` as the module
    docstring says; ``referee``: the sensor that referees the others' solution separation (the vision)."""

    name: str
    cost: float
    measures: str
    samples: Callable
    channels: Callable[[FacilityParams, float], tuple]
    referee: bool = False
    period_field: str = ""  # the parameter setting its sampling period, named when a run's streams are refused


ROVER_SENSORS: dict[str, RoverSensorSpec] = {}


def register(spec: RoverSensorSpec) -> RoverSensorSpec:
    """Add ``spec`` to :data:`ROVER_SENSORS` (``--sensors`` and the design study's candidates follow)."""
    if spec.name in ROVER_SENSORS:
        raise LgcfError(f"sensor {spec.name!r}: registered already")
    ROVER_SENSORS[spec.name] = spec
    return spec


# memory per sample of one channel on one axis through the fusion (the sensor's stream, the merged and sorted
# copies, the filter's inputs): measured about 92 B (docs/limits.md, "Work budget")
STREAM_SAMPLE_BYTES = 128


def stream_samples(sensors: tuple, duration_s: float, params: FacilityParams) -> dict[str, int]:
    """The samples each of ``sensors`` delivers to the fusion over ``duration_s`` (s): every channel, both axes."""
    return {name: 2 * sum(samples_in(duration_s, c.period_s) for c in ROVER_SENSORS[name].channels(params, 0.0))
            for name in sensors}


def streams_text(counts: dict[str, int], params: FacilityParams) -> str:
    """``counts`` (:func:`stream_samples`) as text naming each sensor's period and the parameter setting it."""
    parts = []
    for name, n in counts.items():
        spec = ROVER_SENSORS[name]
        period = min(c.period_s for c in spec.channels(params, 0.0))
        field = f" ({spec.period_field})" if spec.period_field else ""
        parts.append(f"{name} every {period:g} s{field}: {n:.3g} samples")
    return ", ".join(parts)


def fusion_input(name: str, desired, params: FacilityParams, seed: int, faults, bow_gain: float) -> SensorSamples:
    """Sensor ``name`` of a run as :func:`lgcf.estimation.fusion.fuse` takes it."""
    spec = ROVER_SENSORS[name]
    return SensorSamples(name, spec.channels(params, bow_gain), spec.samples(desired, params, seed, faults),
                         spec.referee)


def faulted_vision(desired, params: FacilityParams, seed: int, faults=()):
    """The vision's frames of the run (Sec. 4.1), ``faults`` applied."""
    vision = measure(desired, params.sensors, seed)
    return replace(vision, **{k: apply_vision_faults(vision.t_s, getattr(vision, k), a, faults)
                              for a, k in enumerate(("x_m", "y_m"))})


def unfrozen(vision):
    """``vision`` without its frozen frames (:func:`lgcf.safety.supervisor.drop_frozen`): what an estimator takes."""
    return replace(vision, x_m=drop_frozen(vision.x_m), y_m=drop_frozen(vision.y_m))


def _vision(desired, params: FacilityParams, seed: int, faults) -> tuple:
    return vision_samples(unfrozen(faulted_vision(desired, params, seed, faults)))


def _cable_angle(desired, params: FacilityParams, seed: int, faults) -> tuple:
    angle = apply_angle_faults(measure_angle(desired, params, seed), faults)
    return angle_samples(angle, rover_from_angle(desired, angle, params))


def _telemetry(desired, params: FacilityParams, seed: int, faults) -> tuple:
    return telemetry_samples(apply_telemetry_faults(measure_telemetry(desired, params, seed), faults))


for _spec in (
    RoverSensorSpec("vision", 0.0, "the rover's position, 20 Hz, one frame late (Sec. 4.1)", _vision,
                    vision_channels, referee=True, period_field="sensors.vision_period_s"),
    RoverSensorSpec("cable-angle", 10.0, "the cable's angle at the lifting point: rover = scale reading - L theta",
                    _cable_angle, angle_channels, period_field="cable_angle.period_s"),
    RoverSensorSpec("telemetry", 5.0, "the rover's own acceleration and speed over radio, time-stamped",
                    _telemetry, telemetry_channels, period_field="telemetry.period_s"),
):
    register(_spec)
