"""Sweep scenarios: validation of the scenario table and each run's draw.

A scenario (TOML, see ``docs/sweep.md``)::

    path = "1"
    controller = "lqi"
    fidelity = "kinematic"
    runs = 1000
    seed = 7
    [distributions."crane.mass_kg"]
    kind = "uniform_rel"      # base value x (1 + U(low, high))
    low = -0.2
    high = 0.2
    [distributions."sensors.vision_delay_samples"]
    kind = "choice"
    values = [0, 1, 2]

A distribution of a plant quantity (:data:`lgcf.params.schema.PLANT_KEYS`: masses, friction, motor R, L,
psi_f, ...) acts on the true plant only (``target = "plant"``, the default: the controllers keep the nominal
value, so the run measures their robustness) or on plant and nominal alike (``target = "both"``). A rover
sensor's or the cable's quantity (:data:`lgcf.params.schema.SENSING_KEYS`) moves the true sensor and the
estimator's model of it together by default (``"both"``); ``target = "plant"`` varies the true sensor alone.
Any other parameter (tuning, limits) is the same for both and takes ``target = "both"``.

Run ``i`` draws its seed and its parameter values from ``numpy.random.default_rng([seed, i])``, so it gets
the same draw whatever the number of runs, workers or machines.
"""

from __future__ import annotations

import os
from dataclasses import MISSING, dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from ...errors import LgcfError
from ...fields import RUNS, SEED, FieldError, build, check, check_fields, check_keys, choice, flag, num, range_text
from ...fileio import json_ready, read_toml
from ...params import FacilityParams, ParameterError, load_params, with_plant_values, with_values
from ...params.schema import PLANT_KEYS, SENSING_KEYS, Params
from ...paths import STRESS_PATHS, load_path
from ...position.registry import CONTROLLERS
from ...safety.faults import Fault, check_fault_times, check_fidelity, faults_from_tables
from ...sim.api import FIDELITIES, check_path_duration, ignored_by

DISTRIBUTION_KINDS = ("choice", "uniform", "uniform_rel")
DISTRIBUTION_TARGETS = ("plant", "both")
SCENARIO_KEYS = ("base", "controller", "distributions", "faults", "fidelity", "overrides", "path", "runs",
                 "seed", "vary_seed")


@dataclass(frozen=True)
class Distribution:
    """How run values of the parameter ``param`` (dotted path) are drawn.

    ``uniform``: U(low, high); ``uniform_rel``: base x (1 + U(low, high)); ``choice``: one of ``values``,
    each equally likely. ``target``: ``plant`` (the true plant only) or ``both`` (plant and nominal).
    """

    param: str
    kind: str = choice(MISSING, DISTRIBUTION_KINDS)
    low: float = num(0.0)
    high: float = num(0.0, lo_field="low")
    values: tuple = ()
    target: str = choice("plant", DISTRIBUTION_TARGETS)

    def __post_init__(self):
        check_fields(self)

    def draw(self, rng: np.random.Generator, base_value):
        """One value; consumes exactly one draw of ``rng``."""
        if self.kind == "uniform":
            return float(rng.uniform(self.low, self.high))
        if self.kind == "uniform_rel":
            return float(base_value * (1.0 + rng.uniform(self.low, self.high)))
        return self.values[int(rng.integers(len(self.values)))]

    def extremes(self, base_value) -> tuple:
        """The values that bound every draw (to check them against the parameter's allowed range)."""
        if self.kind == "uniform":
            return (self.low, self.high)
        if self.kind == "uniform_rel":
            return (base_value * (1.0 + self.low), base_value * (1.0 + self.high))
        return self.values

    def to_dict(self) -> dict:
        if self.kind == "choice":
            return {"param": self.param, "kind": self.kind, "values": list(self.values), "target": self.target}
        return {"param": self.param, "kind": self.kind, "low": self.low, "high": self.high, "target": self.target}


DISTRIBUTION_FIELDS = {f.name: f.metadata for f in fields(Distribution)}


@dataclass(frozen=True)
class SweepScenario:
    """A validated sweep scenario (the fields and defaults of the scenario file); build it with
    :func:`load_scenario` or :func:`scenario_from_dict`."""

    path: str = "1"
    controller: str = choice("pi", CONTROLLERS)
    fidelity: str = choice("kinematic", FIDELITIES)
    runs: int = field(default=100, metadata=RUNS)
    seed: int = field(default=0, metadata=SEED)
    base: FacilityParams = field(default_factory=FacilityParams)
    distributions: tuple[Distribution, ...] = ()
    vary_seed: bool = flag(True)
    faults: tuple[Fault, ...] = ()

    def __post_init__(self):
        check_fields(self)

    def draw(self, index: int) -> tuple[int, dict]:
        """(seed, {param: value}) of run ``index``: the run seed first, then the parameters by name."""
        rng = np.random.default_rng([self.seed, index])
        run_seed = int(rng.integers(0, 2**31)) if self.vary_seed else self.seed
        values = {d.param: d.draw(rng, target_value(self.base, d)) for d in self.distributions}
        return run_seed, values

    def run_params(self, values: dict) -> FacilityParams:
        """The parameters of a run with the drawn ``values``: each applied to the plant only or to plant and
        nominal, as its distribution's ``target`` says."""
        return apply_draw(self.base, self.distributions, values)

    def fingerprint(self) -> dict:
        """Everything that decides the runs' results except their number (JSON-normalised)."""
        return json_ready({
            "path": self.path, "controller": self.controller, "fidelity": self.fidelity, "seed": self.seed,
            "vary_seed": self.vary_seed, "distributions": [d.to_dict() for d in self.distributions],
            "base": self.base.to_dict(), "faults": [f.label() for f in self.faults],
        })


def param_field(params: Params, dotted: str):
    """(current value, field metadata) of the parameter at ``dotted``; ParameterError if there is none."""
    node, meta, parts = params, None, dotted.split(".")
    for i, name in enumerate(parts):
        where = ".".join(parts[:i]) or "the top level"
        if not isinstance(node, Params):
            raise ParameterError(f"{dotted}: unknown parameter ({where} is not a table)")
        known = {f.name: f for f in fields(node)}
        if name not in known:
            raise ParameterError(f"{dotted}: unknown parameter (allowed at {where}: {', '.join(sorted(known))})")
        meta, node = known[name].metadata, getattr(node, name)
    if isinstance(node, Params):
        raise ParameterError(f"{dotted}: is a table of parameters, name one of them")
    return node, meta


def param_value(params: Params, dotted: str):
    """Current value of the parameter at ``dotted``."""
    return param_field(params, dotted)[0]


def target_value(params: FacilityParams, dist: Distribution):
    """The value ``dist`` varies: the true plant's (``target = "plant"``) or the nominal's."""
    return param_value(params.plant_params() if dist.target == "plant" else params, dist.param)


def apply_draw(base: FacilityParams, distributions, values: dict) -> FacilityParams:
    """``base`` with the drawn ``values`` (by parameter): those of ``target = "both"`` distributions set the
    nominal (and drop any plant override of the same key), the others the plant's overrides."""
    both = {d.param: values[d.param] for d in distributions if d.target == "both"}
    plant_only = {d.param: values[d.param] for d in distributions if d.target == "plant"}
    params = with_values(base, both)
    if both and params.plant:
        params = replace(params, plant=tuple((k, v) for k, v in params.plant if k not in both))
    return with_plant_values(params, plant_only) if plant_only else params


def _flatten(table: dict, prefix: str = "", leaf=lambda v: not isinstance(v, dict)) -> dict:
    """{"a": {"b": 1}} -> {"a.b": 1}; a value for which ``leaf`` holds is not descended into."""
    out = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if leaf(value):
            out[name] = value
        else:
            out.update(_flatten(value, f"{name}.", leaf))
    return out


def _distribution(where: str, param: str, spec, base: FacilityParams) -> Distribution:
    """Validate one ``[distributions."param"]`` table against the parameter it names."""
    name = f'{where}: distributions."{param}"'
    if not isinstance(spec, dict):
        raise FieldError(f"{name} = {spec!r}: must be a table with kind = {' | '.join(DISTRIBUTION_KINDS)}")
    try:
        _, meta = param_field(base, param)
    except ParameterError as exc:
        raise LgcfError(f"{name}: {exc}") from None
    kind = check(f"{name}.kind", spec.get("kind"), DISTRIBUTION_FIELDS["kind"])
    default_target = "plant" if param in PLANT_KEYS and param not in SENSING_KEYS else "both"
    target = check(f"{name}.target", spec.get("target", default_target), DISTRIBUTION_FIELDS["target"])
    if target == "plant" and param not in PLANT_KEYS:
        raise LgcfError(f'{name}.target = "plant": {param} is not a plant quantity (those are: '
                        f'{", ".join(PLANT_KEYS)}); use target = "both"')
    allowed = ("kind", "target", "values") if kind == "choice" else ("kind", "target", "low", "high")
    check_keys(f"{name}.", spec, allowed, f" for kind = {kind!r}")
    if kind == "choice":
        values = spec.get("values")
        if not isinstance(values, list) or not values:
            raise FieldError(f"{name}.values = {values!r}: must be a non-empty list")
        dist = Distribution(param, kind, values=tuple(values), target=target)
    else:
        if "low" not in spec or "high" not in spec:
            missing = "low" if "low" not in spec else "high"
            raise FieldError(f"{name}.{missing}: missing, must be {range_text(DISTRIBUTION_FIELDS[missing])}")
        if "lo" not in meta or meta.get("vector") or meta.get("integer"):
            what = "an integer" if meta.get("integer") else "not a number"
            raise LgcfError(f"{name}: {param} is {what}, kind = {kind!r} draws real numbers; "
                            "use kind = \"choice\"")
        dist = build(Distribution, {"param": param, **spec, "target": target}, f"{name}.")
    for value in dist.extremes(target_value(base, dist)):
        try:
            apply_draw(base, (dist,), {param: value})
        except ParameterError as exc:
            raise LgcfError(f"{name}: {exc}") from None
    return dist


def _base_params(where: str, data: dict, root: Path) -> FacilityParams:
    """The base parameter file (relative to ``root``) with the ``overrides`` table applied (its ``plant.*``
    keys to the true plant only)."""
    base = FacilityParams()
    if "base" in data:
        if not isinstance(data["base"], str):
            raise LgcfError(f"{where}: base = {data['base']!r}: must be the name of a parameter file (TOML)")
        try:
            base = load_params(root / data["base"])
        except ParameterError as exc:
            raise LgcfError(f"{where}: base: {exc}") from None
    overrides = data.get("overrides", {})
    if not isinstance(overrides, dict):
        raise LgcfError(f"{where}: overrides = {overrides!r}: must be a table of dotted parameter paths")
    flat = _flatten(overrides)
    plant = {k.removeprefix("plant."): v for k, v in flat.items() if k.startswith("plant.")}
    nominal = {k: v for k, v in flat.items() if not k.startswith("plant.")}
    for param in nominal:
        try:
            param_field(base, param)
        except ParameterError as exc:
            raise LgcfError(f"{where}: overrides.{exc}") from None
    try:
        return with_plant_values(with_values(base, nominal), plant)
    except ParameterError as exc:
        raise LgcfError(f"{where}: overrides: {exc}") from None


def _path_spec(where: str, value, root: Path, base: FacilityParams, faults) -> str:
    """A built-in path (1-4 or a stress path's name), or a CSV file resolved against ``root``; it must load,
    outlast the vision delay and end after every fault's start."""
    if isinstance(value, bool) or not isinstance(value, int | str):
        raise LgcfError(f"{where}: path = {value!r}: must be 1, 2, 3, 4, {', '.join(STRESS_PATHS)} "
                        "or the name of a .csv file")
    spec = str(value).strip()
    if spec.lower().endswith(".csv"):
        spec = str((root / spec).resolve())
    try:
        desired = load_path(spec, seed=0, params=base)
        check_path_duration(desired, base)
        check_fault_times(faults, desired)
    except LgcfError as exc:
        raise LgcfError(f"{where}: path: {exc}") from None
    return spec


def scenario_from_dict(data: dict, where: str = "scenario", root: str | os.PathLike = ".") -> SweepScenario:
    """Validate a scenario table; file names in it are relative to ``root``. Raises LgcfError naming the key."""
    if not isinstance(data, dict):
        raise FieldError(f"{where}: must be a table, got {data!r}")
    check_keys(f"{where}: ", data, SCENARIO_KEYS)
    root = Path(root)
    declared = {f.name: f for f in fields(SweepScenario)}
    controller, fidelity, runs, seed, vary_seed = (
        check(f"{where}: {key}", data[key], declared[key].metadata) if key in data else declared[key].default
        for key in ("controller", "fidelity", "runs", "seed", "vary_seed"))
    base = _base_params(where, data, root)
    faults = faults_from_tables(data.get("faults", []), where, base)
    check_fidelity(faults, fidelity)
    path = _path_spec(where, data.get("path", declared["path"].default), root, base, faults)
    tables = data.get("distributions", {})
    if not isinstance(tables, dict):
        raise LgcfError(f"{where}: distributions = {tables!r}: must be a table of tables by parameter path")
    specs = _flatten(tables, leaf=lambda v: not isinstance(v, dict) or "kind" in v)
    dists = tuple(_distribution(where, p, specs[p], base) for p in sorted(specs))
    for d in dists:
        if ignored_by(d.param, fidelity, base):
            raise LgcfError(f'{where}: distributions."{d.param}": the {fidelity} fidelity ignores it (its draws '
                            "would all give the same runs)")
    return SweepScenario(path, controller, fidelity, runs, seed, base, dists, vary_seed, faults)


def load_scenario(file: str | os.PathLike) -> SweepScenario:
    """Read and validate a sweep scenario TOML file; file names in it are relative to its folder."""
    p = Path(file)
    data = read_toml(p)
    return scenario_from_dict(data, str(p), p.parent)


def with_runs(scenario: SweepScenario, runs: int) -> SweepScenario:
    """``scenario`` with another number of runs (run i keeps its draw)."""
    return replace(scenario, runs=runs)
