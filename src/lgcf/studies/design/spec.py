"""Design specifications: requirements, design variables with candidates, costs, and the runs that judge them.

A spec (TOML, docs/design.md)::

    fidelity = "kinematic"
    paths = ["1", "2", "3", "4"]         # built-in paths, "stress" (the four stress paths) or CSV files
    seeds = [0, 1, 2]
    search = "cheapest"                  # or "grid"
    base = "facility.toml"               # optional parameter file the designs start from

    [requirements]                       # upper bounds on the worst case over paths and seeds
    max_error_m = 0.2
    eps_h = 0.125

    [variables]                          # candidates (a list) or a range {low, high, steps}
    controller = ["lqi", "empc-preview"]
    sensors = ["vision", "vision,cable-angle"]   # the rover's sensors (preview controllers only)
    "crane.motor_scale" = [1.0, 1.5]
    "crane.gear_ratio" = {low = 8, high = 12, steps = 3}

    [costs]                              # optional: a cost per candidate, added to the cost proxy
    controller = [0, 2000]

Every design of the grid is built and validated here, before any run: an unknown variable or requirement, an
empty candidate list, a candidate given twice (compared by value), a parameter value out of its range, a
requirement the fidelity cannot measure or that no design can meet, a planar bridge at kinematic fidelity each
give one line. The spec's own fields (fidelity, search, requirement bounds, range tables,
the candidates that are not parameters, costs) are declared with :mod:`lgcf.fields` and checked by its checker.
"""

from __future__ import annotations

import itertools
import os
from dataclasses import MISSING, dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from ...choices import SEARCHES
from ...errors import LgcfError
from ...fields import INF, build, check, check_keys, choice, declared, num, vec
from ...fileio import read_toml
from ...params import AXES, FacilityParams, ParameterError, load_params, with_values
from ...params.derived import max_accel_mps2
from ...params.schema import flat_keys
from ...paths import STRESS_PATHS, load_path
from ...position.registry import CONTROLLERS, controller_spec, controllers_with
from ...sim.api import (
    DEFAULT_SENSORS,
    FIDELITIES,
    check_drive_ticks,
    check_path_duration,
    check_seed,
    check_sensors,
    ignored_by,
)
from ...sim.rover_sensors import ROVER_SENSORS

SPEC_KEYS = ("base", "costs", "fidelity", "paths", "requirements", "search", "seeds", "variables")
# requirement key -> (label, unit, fidelities that measure it); each an upper bound on the worst run
REQUIREMENTS = {
    "max_error_m": ("max dP", "m", FIDELITIES),
    "rms_error_m": ("RMS dP", "m", FIDELITIES),
    "eps_h": ("eps_h (Eq. 41)", "", FIDELITIES),
    "eps_v": ("eps_v (Eq. 42)", "", FIDELITIES),
    "constraint_violations": ("constraint violations, on the command", "steps", FIDELITIES),
    "constraint_violations_axis": ("limit violations, on the physical axis", "steps", FIDELITIES),
    "thermal_load": ("motor I^2t load, worst motor", "x rated", ("drive",)),
    "max_skew_m": ("bridge skew end to end", "m", ("drive",)),
}
MOTOR_SCALE = "motor_scale"  # "<axis>.motor_scale": rated current and torque of Table 1 times this factor
SPECIAL = ("controller", "sensors")  # variables that are not parameters
MAX_DESIGNS = 100_000
MAX_RANGE_STEPS = 1000
# each requirement's bound: > 0 (no design reaches a worst case of 0); a violation count >= 0 (none at all)
REQUIREMENT_BOUNDS = {key: num(None, 0, INF, unit=unit, lo_open=not key.startswith("constraint_violations")).metadata
                      for key, (_, unit, _) in REQUIREMENTS.items()}


@dataclass(frozen=True)
class CandidateRange:
    """A variable's candidates as a range table ``{low, high, steps}``: ``steps`` values evenly from ``low`` to
    ``high``."""

    low: float = num(MISSING)
    high: float = num(MISSING, lo_field="low", field_open=True)
    steps: int = num(MISSING, 2, MAX_RANGE_STEPS, integer=True)


@dataclass(frozen=True)
class Candidate:
    """What a candidate of a variable that is not a parameter may be (a parameter's is its declaration in
    :mod:`lgcf.params`), and the costs of a variable's candidates (one per candidate)."""

    controller: str = choice("pi", CONTROLLERS)
    motor_scale: float = num(1.0, 0.1, 10)
    costs: tuple = vec((), 0, INF)


CANDIDATE = declared(Candidate)


@dataclass(frozen=True)
class Variable:
    """A design variable: its name (``controller``, ``<axis>.motor_scale`` or a dotted parameter path), its
    candidate values and the cost of each (added to the cost proxy)."""

    name: str
    candidates: tuple
    costs: tuple


@dataclass(frozen=True)
class Design:
    """One combination of candidates: ``index`` in the grid, the values by variable name, the controller,
    the rover's sensors, the parameters (derived limits recomputed) and the cost."""

    index: int
    values: dict
    controller: str
    params: FacilityParams
    cost: float
    sensors: tuple = DEFAULT_SENSORS


@dataclass(frozen=True)
class DesignSpec:
    """A validated spec (see the module docstring)."""

    requirements: dict
    variables: tuple
    paths: tuple
    seeds: tuple
    fidelity: str = choice("kinematic", FIDELITIES)
    search: str = choice("cheapest", SEARCHES)
    base: FacilityParams = field(default_factory=FacilityParams)
    source: dict = field(default_factory=dict)

    def designs(self) -> list[Design]:
        """Every design of the grid, in grid order (the last variable varying fastest), without the
        combinations of sensors beyond the vision with a controller that cannot use them (only the preview
        controllers take the fused rover estimate)."""
        out = []
        for index, combo in enumerate(itertools.product(*(range(len(v.candidates)) for v in self.variables))):
            values = {v.name: v.candidates[i] for v, i in zip(self.variables, combo, strict=True)}
            controller = values.get("controller", "pi")
            sensors = sensor_tuple(values.get("sensors", "vision"))
            if sensors != DEFAULT_SENSORS and not controller_spec(controller).preview:
                continue
            extra = sum(v.costs[i] for v, i in zip(self.variables, combo, strict=True))
            params = design_params(self.base, values)
            out.append(Design(index, values, controller, params,
                              cost_proxy(params) + sum(ROVER_SENSORS[s].cost for s in sensors) + extra, sensors))
        return out

    def pairs(self) -> list[tuple[str, int]]:
        """The (path, seed) pairs every design runs."""
        return [(p, s) for p in self.paths for s in self.seeds]


def motor_power_kw(params: FacilityParams) -> float:
    """Installed motor power: sum over the axes of n_motors x rated torque x rated speed (kW)."""
    return sum(params.axis(a).n_motors * params.axis(a).motor.rated_torque_nm
               * params.axis(a).motor.rated_speed_radps for a in AXES) / 1000.0


def cost_proxy(params: FacilityParams) -> float:
    """The default cost of a design's hardware: its installed motor power in kW (docs/design.md)."""
    return motor_power_kw(params)


def sensor_tuple(text: str) -> tuple:
    """A sensors candidate ("vision,cable-angle") as the simulator's sensor tuple."""
    return check_sensors(tuple(n.strip() for n in text.split(",")), preview=True)


def _max_speed_mps(axis) -> float:
    """The axis speed at the motor's rated speed (Eq. 4-6), m/s."""
    return axis.motor.rated_speed_radps * axis.wheel_radius_m / axis.gear_ratio


def design_params(base: FacilityParams, values: dict) -> FacilityParams:
    """``base`` with a design's values (plant and nominal alike: a design is hardware), the motor scale
    applied to Table 1's rated current and torque, and each axis's position-loop limits (Eq. 17-18) scaled by
    what the change does to the Eq. 10 acceleration and the Eq. 4-6 speed, unless a value sets them."""
    overrides, scales = {}, {}
    for name, value in values.items():
        if name in SPECIAL:
            continue
        axis, _, leaf = name.partition(".")
        if leaf == MOTOR_SCALE:
            scales[axis] = value
        else:
            overrides[name] = value
    for axis, s in scales.items():
        motor = base.axis(axis).motor
        overrides[f"{axis}.motor.rated_current_a"] = motor.rated_current_a * s
        overrides[f"{axis}.motor.rated_torque_nm"] = motor.rated_torque_nm * s
    params = with_values(base, overrides)
    limits = {}
    for a in AXES:
        old, new = base.axis(a), params.axis(a)
        if f"{a}.accel_limit_mps2" not in overrides:
            limits[f"{a}.accel_limit_mps2"] = old.accel_limit_mps2 * (max_accel_mps2(new, params.gravity_mps2)
                                                                      / max_accel_mps2(old, base.gravity_mps2))
        if f"{a}.speed_limit_mps" not in overrides:
            limits[f"{a}.speed_limit_mps"] = old.speed_limit_mps * _max_speed_mps(new) / _max_speed_mps(old)
    return with_values(params, limits)


def _candidates(name: str, raw) -> tuple:
    """A variable's candidates from a list or a range table {low, high, steps}."""
    if isinstance(raw, dict):
        prefix = f"variables.{name}."
        check_keys(prefix, raw, [f.name for f in fields(CandidateRange)], " of a range")
        r = build(CandidateRange, raw, prefix)
        return tuple(float(x) for x in np.linspace(r.low, r.high, r.steps))
    if not isinstance(raw, list):
        raise LgcfError(f"variables.{name}: must be a list of candidates or a range {{low, high, steps}}")
    if not raw:
        raise LgcfError(f"variables.{name}: the candidate list is empty (give at least one value)")
    twice = repeated(raw)
    if twice is not None:
        raise LgcfError(f"variables.{name}: a candidate appears twice ({twice!r}; candidates are compared by value)")
    return tuple(raw)


def _value_key(value):
    """A hashable key equal for equal values: 10 and 10.0 alike, a flag apart from a number, a list by its
    items."""
    if isinstance(value, bool):
        return ("flag", value)
    if isinstance(value, list):
        return ("list", tuple(_value_key(v) for v in value))
    if isinstance(value, dict):
        return ("table", tuple(sorted((k, _value_key(v)) for k, v in value.items())))
    return ("value", value)


def repeated(values: list):
    """The first of ``values`` equal in value to an earlier one (``[10, 10.0]``: 10.0), else None."""
    seen = set()
    for v in values:
        key = _value_key(v)
        if key in seen:
            return v
        seen.add(key)
    return None


def _variable(name: str, raw, costs, base: FacilityParams) -> Variable:
    candidates = _candidates(name, raw)
    if name == "controller":
        for c in candidates:
            check("variables.controller", c, CANDIDATE["controller"])
    elif name == "sensors":
        for c in candidates:
            if not isinstance(c, str):
                raise LgcfError(f"variables.sensors: candidate {c!r} must be a string such as \"vision,cable-angle\"")
            try:
                sensor_tuple(c)
            except LgcfError as exc:
                raise LgcfError(f"variables.{exc}") from None
    else:
        axis, _, leaf = name.partition(".")
        for value in candidates:
            if leaf == MOTOR_SCALE:
                if axis not in AXES:
                    raise LgcfError(f"variables.{name}: unknown variable; a motor scale is crane.{MOTOR_SCALE} or "
                                    f"trolley.{MOTOR_SCALE}")
                check(f"variables.{name}", value, CANDIDATE[MOTOR_SCALE])
            try:
                design_params(base, {name: value})
            except ParameterError as exc:
                raise LgcfError(f"variables.{name}: unknown variable or candidate {value!r} invalid: {exc}") from None
    if costs is None:
        costs = [0.0] * len(candidates)
    return Variable(name, candidates, check(f"costs.{name}", costs, {**CANDIDATE["costs"], "length": len(candidates)}))


def _requirements(raw, fidelity: str, planar: bool) -> dict:
    if not isinstance(raw, dict) or not raw:
        raise LgcfError(f"requirements: give at least one of {', '.join(REQUIREMENTS)}")
    check_keys("requirements.", raw, tuple(REQUIREMENTS), " of a requirement")
    out = {key: check(f"requirements.{key}", bound, REQUIREMENT_BOUNDS[key]) for key, bound in raw.items()}
    for key in out:
        if fidelity not in REQUIREMENTS[key][2]:
            raise LgcfError(f"requirements.{key}: contradicts fidelity = {fidelity!r}, which has no motors to "
                            "measure it; use fidelity = \"drive\"")
        if key == "max_skew_m" and not planar:
            raise LgcfError("requirements.max_skew_m: contradicts the rigid crane, which has no skew; set "
                            "bridge.model = \"planar\" in the base parameters or as a variable (docs/skew.md)")
    if "max_error_m" in out and "rms_error_m" in out and out["rms_error_m"] > out["max_error_m"]:
        raise LgcfError(f"requirements: rms_error_m = {out['rms_error_m']:g} contradicts max_error_m = "
                        f"{out['max_error_m']:g} (an RMS never exceeds the maximum); lower rms_error_m")
    return out


def _paths(raw, params: FacilityParams, spec_dir: Path) -> tuple:
    if not isinstance(raw, list) or not raw or not all(isinstance(p, str) for p in raw):
        raise LgcfError("paths: must be a non-empty list of path names (\"1\"-\"4\", stress path names, "
                        "\"stress\" or CSV files)")
    out = []
    for p in raw:
        for name in (STRESS_PATHS if p == "stress" else (p,)):
            if name.lower().endswith(".csv") and not Path(name).is_absolute():
                name = str(spec_dir / name)
            check_path_duration(load_path(name, params=params), params)
            if name not in out:
                out.append(name)
    return tuple(out)


def load_spec(path: str | os.PathLike) -> DesignSpec:
    """Read and validate a design spec (one LgcfError line naming the field on any problem)."""
    path = Path(path)
    return spec_from_dict(read_toml(path, "design spec"), path.parent)


def changes_nothing(variable: Variable, fidelity: str, base: FacilityParams, reader: FacilityParams) -> bool:
    """Whether ``variable``'s candidates give designs that differ only in parameters a run at ``fidelity``
    ignores (``lgcf.sim.api.ignored_by``, with ``reader``'s bridge model): the limits a design derives from
    its hardware (Eq. 4-10) count as read."""
    designs = [flat_keys(design_params(base, {variable.name: c}).to_dict()) for c in variable.candidates]
    changed = {k for d in designs[1:] for k in set(d) | set(designs[0]) if d.get(k) != designs[0].get(k)}
    return bool(changed) and all(ignored_by(k, fidelity, reader) for k in changed)


def spec_from_dict(data: dict, spec_dir: Path = Path(".")) -> DesignSpec:
    """A validated :class:`DesignSpec` from the spec's table (relative files from ``spec_dir``)."""
    check_keys("", data, SPEC_KEYS, " of a design spec")
    declared_spec = {f.name: f for f in fields(DesignSpec)}
    fidelity, search = (check(key, data.get(key, declared_spec[key].default), declared_spec[key].metadata)
                        for key in ("fidelity", "search"))
    base = FacilityParams()
    if "base" in data:
        if not isinstance(data["base"], str):
            raise LgcfError("base: must be the name of a parameter file")
        file = Path(data["base"])
        base = load_params(file if file.is_absolute() else spec_dir / file)
    seeds = data.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds or repeated(seeds) is not None:
        raise LgcfError("seeds: must be a non-empty list of distinct integers")
    for s in seeds:
        check_seed(s, "seeds")
    variables = data.get("variables")
    if not isinstance(variables, dict) or not variables:
        raise LgcfError("variables: give at least one design variable with its candidates")
    costs = data.get("costs", {})
    if not isinstance(costs, dict) or set(costs) - set(variables):
        extra = sorted(set(costs) - set(variables)) if isinstance(costs, dict) else ["(not a table)"]
        raise LgcfError(f"costs.{extra[0]}: costs are given per design variable, and this is none")
    built = tuple(_variable(k, v, costs.get(k), base) for k, v in variables.items())
    n = int(np.prod([len(v.candidates) for v in built]))
    if n > MAX_DESIGNS:
        raise LgcfError(f"variables: {n} designs in the grid, at most {MAX_DESIGNS}; give fewer candidates")
    planar = base.bridge.model == "planar" or any(v.name == "bridge.model" and "planar" in v.candidates
                                                  for v in built)
    as_planar = with_values(base, {"bridge.model": "planar"}) if planar else base
    for v in built:
        if v.name not in (*SPECIAL, "bridge.model") and changes_nothing(v, fidelity, base, as_planar):  # the
            # bridge model acts or is refused with its fidelity below
            raise LgcfError(f"variables.{v.name}: the {fidelity} fidelity ignores it (its candidates would all give "
                            "the same runs)")
    spec = DesignSpec(_requirements(data.get("requirements"), fidelity, planar), built,
                      _paths(data.get("paths", ["1", "2", "3", "4"]), base, spec_dir), tuple(seeds), fidelity, search,
                      base, data)
    try:
        designs = spec.designs()  # every design's parameters valid before any run
    except ParameterError as exc:
        raise LgcfError(f"variables: a combination of candidates gives invalid parameters: {exc}") from None
    if not designs:
        raise LgcfError("variables: no design: sensors beyond the vision need a preview controller "
                        f"({' or '.join(controllers_with(preview=True))}) among the controller candidates")
    if fidelity == "drive":
        for d in designs:
            check_drive_ticks(d.params)
    elif any(d.params.bridge.planar for d in designs):
        where = "base" if base.bridge.planar else "variables.bridge.model"
        raise LgcfError(f"{where}: bridge.model = \"planar\" contradicts fidelity = {fidelity!r}, which moves the "
                        "crane as one body; use fidelity = \"drive\" (docs/skew.md)")
    return spec


def with_search(spec: DesignSpec, search: str) -> DesignSpec:
    """``spec`` searched another way (``--search``)."""
    return replace(spec, search=check("search", search, declared(DesignSpec)["search"]))
