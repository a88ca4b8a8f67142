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
empty candidate list, a parameter value out of its range, a requirement the fidelity cannot measure or that no
design can meet each give one line.
"""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ...choices import SEARCHES
from ...errors import LgcfError
from ...fileio import read_toml
from ...params import AXES, FacilityParams, ParameterError, load_params, with_values
from ...params.derived import max_accel_mps2
from ...paths import STRESS_PATHS, load_path
from ...position.registry import CONTROLLERS
from ...sim.api import DEFAULT_SENSORS, FIDELITIES, check_drive_ticks, check_path_duration, check_seed, check_sensors

SPEC_KEYS = ("base", "costs", "fidelity", "paths", "requirements", "search", "seeds", "variables")
# requirement key -> (label, unit, fidelities that measure it); each an upper bound on the worst run
REQUIREMENTS = {
    "max_error_m": ("max dP", "m", FIDELITIES),
    "rms_error_m": ("RMS dP", "m", FIDELITIES),
    "eps_h": ("eps_h (Eq. 41)", "", FIDELITIES),
    "eps_v": ("eps_v (Eq. 42)", "", FIDELITIES),
    "constraint_violations": ("constraint violations", "steps", FIDELITIES),
    "thermal_load": ("motor I^2t load, worst motor", "x rated", ("drive",)),
    "max_skew_m": ("bridge skew end to end", "m", ("drive",)),
}
MOTOR_SCALE = "motor_scale"  # "<axis>.motor_scale": rated current and torque of Table 1 times this factor
# the default grade of each rover sensor in the cost proxy's units (docs/design.md); the spec's costs add to it
SENSOR_COSTS = {"vision": 0.0, "cable-angle": 10.0, "telemetry": 5.0}
SPECIAL = ("controller", "sensors")  # variables that are not parameters
MAX_DESIGNS = 100_000
MAX_RANGE_STEPS = 1000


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
    fidelity: str
    search: str
    base: FacilityParams
    source: dict

    def designs(self) -> list[Design]:
        """Every design of the grid, in grid order (the last variable varying fastest), without the
        combinations of sensors beyond the vision with a controller that cannot use them (only the preview
        controllers take the fused rover estimate)."""
        out = []
        for index, combo in enumerate(itertools.product(*(range(len(v.candidates)) for v in self.variables))):
            values = {v.name: v.candidates[i] for v, i in zip(self.variables, combo, strict=True)}
            controller = values.get("controller", "pi")
            sensors = sensor_tuple(values.get("sensors", "vision"))
            if sensors != DEFAULT_SENSORS and not controller.endswith("preview"):
                continue
            extra = sum(v.costs[i] for v, i in zip(self.variables, combo, strict=True))
            params = design_params(self.base, values)
            out.append(Design(index, values, controller, params,
                              cost_proxy(params) + sum(SENSOR_COSTS[s] for s in sensors) + extra, sensors))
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
        unknown = sorted(set(raw) - {"low", "high", "steps"})
        if unknown or not {"low", "high", "steps"} <= set(raw):
            raise LgcfError(f"variables.{name}: a range needs exactly low, high and steps (got {sorted(raw)})")
        lo, hi, steps = raw["low"], raw["high"], raw["steps"]
        if not all(isinstance(x, int | float) and not isinstance(x, bool) and np.isfinite(x) for x in (lo, hi)):
            raise LgcfError(f"variables.{name}: low and high must be finite numbers")
        if isinstance(steps, bool) or not isinstance(steps, int) or not 2 <= steps <= MAX_RANGE_STEPS:
            raise LgcfError(f"variables.{name}.steps = {steps!r}: must be an integer in [2, {MAX_RANGE_STEPS}]")
        if not lo < hi:
            raise LgcfError(f"variables.{name}: low = {lo!r} must be below high = {hi!r}")
        return tuple(float(x) for x in np.linspace(lo, hi, steps))
    if not isinstance(raw, list):
        raise LgcfError(f"variables.{name}: must be a list of candidates or a range {{low, high, steps}}")
    if not raw:
        raise LgcfError(f"variables.{name}: the candidate list is empty (give at least one value)")
    if len(set(map(repr, raw))) != len(raw):
        raise LgcfError(f"variables.{name}: a candidate appears twice")
    return tuple(raw)


def _variable(name: str, raw, costs, base: FacilityParams) -> Variable:
    candidates = _candidates(name, raw)
    if name == "controller":
        bad = [c for c in candidates if c not in CONTROLLERS]
        if bad:
            raise LgcfError(f"variables.controller: {bad[0]!r} is not a controller; allowed: {', '.join(CONTROLLERS)}")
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
                if isinstance(value, bool) or not isinstance(value, int | float) or not 0.1 <= value <= 10:
                    raise LgcfError(f"variables.{name}: candidate {value!r} must be a number in [0.1, 10]")
            try:
                design_params(base, {name: value})
            except ParameterError as exc:
                raise LgcfError(f"variables.{name}: unknown variable or candidate {value!r} invalid: {exc}") from None
    if costs is None:
        costs = [0.0] * len(candidates)
    if not isinstance(costs, list) or len(costs) != len(candidates) or not all(
            isinstance(c, int | float) and not isinstance(c, bool) and np.isfinite(c) and c >= 0 for c in costs):
        raise LgcfError(f"costs.{name}: must be a list of {len(candidates)} finite numbers >= 0, one per candidate")
    return Variable(name, candidates, tuple(float(c) for c in costs))


def _requirements(raw, fidelity: str, planar: bool) -> dict:
    if not isinstance(raw, dict) or not raw:
        raise LgcfError(f"requirements: give at least one of {', '.join(REQUIREMENTS)}")
    out = {}
    for key, bound in raw.items():
        if key not in REQUIREMENTS:
            raise LgcfError(f"requirements.{key}: unknown requirement; allowed: {', '.join(REQUIREMENTS)}")
        if isinstance(bound, bool) or not isinstance(bound, int | float) or not np.isfinite(bound):
            raise LgcfError(f"requirements.{key} = {bound!r}: must be a finite number (an upper bound)")
        if fidelity not in REQUIREMENTS[key][2]:
            raise LgcfError(f"requirements.{key}: contradicts fidelity = {fidelity!r}, which has no motors to "
                            "measure it; use fidelity = \"drive\"")
        if key == "max_skew_m" and not planar:
            raise LgcfError("requirements.max_skew_m: contradicts the rigid crane, which has no skew; set "
                            "bridge.model = \"planar\" in the base parameters or as a variable (docs/skew.md)")
        if bound < 0 or (bound == 0 and key != "constraint_violations"):
            raise LgcfError(f"requirements.{key} = {bound!r}: no design can meet it (the worst case is > 0); "
                            "must be > 0")
        out[key] = float(bound)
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


def spec_from_dict(data: dict, spec_dir: Path = Path(".")) -> DesignSpec:
    """A validated :class:`DesignSpec` from the spec's table (relative files from ``spec_dir``)."""
    unknown = sorted(set(data) - set(SPEC_KEYS))
    if unknown:
        raise LgcfError(f"design spec: unknown key {unknown[0]!r}; allowed: {', '.join(SPEC_KEYS)}")
    fidelity = data.get("fidelity", "kinematic")
    if fidelity not in FIDELITIES:
        raise LgcfError(f"fidelity = {fidelity!r}: must be one of {', '.join(FIDELITIES)}")
    search = data.get("search", "cheapest")
    if search not in SEARCHES:
        raise LgcfError(f"search = {search!r}: must be one of {', '.join(SEARCHES)}")
    base = FacilityParams()
    if "base" in data:
        if not isinstance(data["base"], str):
            raise LgcfError("base: must be the name of a parameter file")
        file = Path(data["base"])
        base = load_params(file if file.is_absolute() else spec_dir / file)
    seeds = data.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds or len(set(map(repr, seeds))) != len(seeds):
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
    spec = DesignSpec(_requirements(data.get("requirements"), fidelity, planar), built,
                      _paths(data.get("paths", ["1", "2", "3", "4"]), base, spec_dir), tuple(seeds), fidelity, search,
                      base, data)
    try:
        designs = spec.designs()  # every design's parameters valid before any run
    except ParameterError as exc:
        raise LgcfError(f"variables: a combination of candidates gives invalid parameters: {exc}") from None
    if not designs:
        raise LgcfError("variables: no design: sensors beyond the vision need a preview controller "
                        "(empc-preview or mpc-preview) among the controller candidates")
    if fidelity == "drive":
        for d in designs:
            check_drive_ticks(d.params)
    return spec


def with_search(spec: DesignSpec, search: str) -> DesignSpec:
    """``spec`` searched another way (``--search``)."""
    if search not in SEARCHES:
        raise LgcfError(f"search = {search!r}: must be one of {', '.join(SEARCHES)}")
    return replace(spec, search=search)
