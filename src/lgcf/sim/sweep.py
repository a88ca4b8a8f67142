"""Robustness studies: one scenario run over distributions of parameters and seeds, in parallel.

A sweep scenario (TOML, see ``docs/sweep.md``) names a path, a position controller, a fidelity, the base
parameters (a parameter file and/or dotted-path overrides), the number of runs, a master seed and
distributions of parameters by dotted path::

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

Run ``i`` draws its seed and its parameter values from ``numpy.random.default_rng([seed, i])``, so it gets
the same draw whatever the number of runs, workers or machines. Runs go to a local process pool (one worker
per core by default) or to an existing Dask cluster (``scheduler="tcp://host:8786"``). Each finished run is
written atomically to ``OUT/runs/NNNNN.json`` by the calling process; ``resume=True`` runs only the missing
ones. The summary (``summary.json``, ``runs.csv``, ``sweep_hist.png``, ``sweep_scatter.png``) is computed
from the run records alone, so it is the same serial, parallel, through Dask or resumed.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

import lgcf

from ..errors import LgcfError
from ..fileio import atomic_write, atomic_write_text, read_toml
from ..params import FacilityParams, ParameterError, load_params, with_values
from ..params.schema import Params
from ..paths import STRESS_PATHS, PathWarning, load_path
from ..position.registry import CONTROLLERS
from ..safety.faults import Fault, check_fidelity, make_fault
from .api import FIDELITIES, simulate

KINDS = ("choice", "uniform", "uniform_rel")
SCENARIO_KEYS = ("base", "controller", "distributions", "faults", "fidelity", "overrides", "path", "runs",
                 "seed", "vary_seed")
MAX_RUNS = 1_000_000
RUN_FORMAT_VERSION = 1
SWEEP_FORMAT_VERSION = 1
SUMMARY_FORMAT_VERSION = 1
RUN_FILE = re.compile(r"^(\d{5,})\.json$")
N_WORST = 10
N_MARKED = 5


@dataclass(frozen=True)
class Distribution:
    """How run values of the parameter ``param`` (dotted path) are drawn.

    ``uniform``: U(low, high); ``uniform_rel``: base x (1 + U(low, high)); ``choice``: one of ``values``,
    each equally likely.
    """

    param: str
    kind: str
    low: float = 0.0
    high: float = 0.0
    values: tuple = ()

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
            return {"param": self.param, "kind": self.kind, "values": list(self.values)}
        return {"param": self.param, "kind": self.kind, "low": self.low, "high": self.high}


@dataclass(frozen=True)
class Scenario:
    """A validated sweep scenario; build it with :func:`load_scenario` or :func:`scenario_from_dict`."""

    path: str
    controller: str
    fidelity: str
    runs: int
    seed: int
    base: FacilityParams
    distributions: tuple[Distribution, ...] = ()
    vary_seed: bool = True
    faults: tuple[Fault, ...] = ()

    def draw(self, index: int) -> tuple[int, dict]:
        """(seed, {param: value}) of run ``index``: the run seed first, then the parameters by name."""
        rng = np.random.default_rng([self.seed, index])
        run_seed = int(rng.integers(0, 2**31)) if self.vary_seed else self.seed
        values = {d.param: d.draw(rng, param_value(self.base, d.param)) for d in self.distributions}
        return run_seed, values

    def fingerprint(self) -> dict:
        """Everything that decides the runs' results except their number (JSON-normalised)."""
        return _normalise({
            "path": self.path, "controller": self.controller, "fidelity": self.fidelity, "seed": self.seed,
            "vary_seed": self.vary_seed, "distributions": [d.to_dict() for d in self.distributions],
            "base": self.base.to_dict(), "faults": [f.label() for f in self.faults],
        })


@dataclass(frozen=True)
class RunJob:
    """Everything one worker needs for run ``index``."""

    index: int
    seed: int
    values: dict
    params: FacilityParams
    path: str
    controller: str
    fidelity: str
    faults: tuple = ()


@dataclass(frozen=True)
class SweepSummary:
    """What :func:`run_sweep` produced. ``summary`` is the content of ``summary.json`` (independent of how
    and where the runs were executed); ``records`` the run records by index; ``files`` absolute paths;
    ``executed`` the runs simulated by this call (the others were resumed); ``wall_s`` its wall time."""

    summary: dict
    records: tuple
    files: dict
    executed: int
    wall_s: float


# ---------------------------------------------------------------------------------------------- scenario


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


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _check_int(where: str, key: str, value, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise LgcfError(f"{where}: {key} = {value!r}: must be an integer in [{lo}, {hi}]")
    return value


def _check_choice(where: str, key: str, value, allowed) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise LgcfError(f"{where}: {key} = {value!r}: must be one of {', '.join(allowed)}")
    return value


def _distribution(where: str, param: str, spec, base: FacilityParams) -> Distribution:
    """Validate one ``[distributions."param"]`` table against the parameter it names."""
    name = f'distributions."{param}"'
    if not isinstance(spec, dict):
        raise LgcfError(f"{where}: {name} = {spec!r}: must be a table with kind = {' | '.join(KINDS)}")
    try:
        base_value, meta = param_field(base, param)
    except ParameterError as exc:
        raise LgcfError(f"{where}: {name}: {exc}") from None
    kind = _check_choice(where, f"{name}.kind", spec.get("kind"), KINDS)
    allowed = ("kind", "values") if kind == "choice" else ("kind", "low", "high")
    unknown = sorted(set(spec) - set(allowed))
    if unknown:
        raise LgcfError(f"{where}: {name}.{unknown[0]}: unknown key for kind = {kind!r} (allowed: "
                        f"{', '.join(allowed)})")
    if kind == "choice":
        values = spec.get("values")
        if not isinstance(values, list) or not values:
            raise LgcfError(f"{where}: {name}.values = {values!r}: must be a non-empty list")
        dist = Distribution(param, kind, values=tuple(values))
    else:
        for key in ("low", "high"):
            if not _is_number(spec.get(key)):
                raise LgcfError(f"{where}: {name}.{key} = {spec.get(key)!r}: must be a finite number")
        low, high = float(spec["low"]), float(spec["high"])
        if low > high:
            raise LgcfError(f"{where}: {name}: low = {low!r} > high = {high!r}, must be low <= high")
        if "lo" not in meta or meta.get("vector") or meta.get("integer"):
            what = "an integer" if meta.get("integer") else "not a number"
            raise LgcfError(f"{where}: {name}: {param} is {what}, kind = {kind!r} draws real numbers; "
                            "use kind = \"choice\"")
        dist = Distribution(param, kind, low, high)
    for value in dist.extremes(base_value):
        try:
            with_values(base, {param: value})
        except ParameterError as exc:
            raise LgcfError(f"{where}: {name}: {exc}") from None
    return dist


def _base_params(where: str, data: dict, root: Path) -> FacilityParams:
    """The base parameter file (relative to ``root``) with the ``overrides`` table applied."""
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
    for param in flat:
        try:
            param_field(base, param)
        except ParameterError as exc:
            raise LgcfError(f"{where}: overrides.{exc}") from None
    try:
        return with_values(base, flat)
    except ParameterError as exc:
        raise LgcfError(f"{where}: overrides: {exc}") from None


def _path_spec(where: str, value, root: Path, base: FacilityParams) -> str:
    """A built-in path (1-4 or a stress path's name), or a CSV file resolved against ``root``; it must load."""
    if isinstance(value, bool) or not isinstance(value, int | str):
        raise LgcfError(f"{where}: path = {value!r}: must be 1, 2, 3, 4, {', '.join(STRESS_PATHS)} "
                        "or the name of a .csv file")
    spec = str(value).strip()
    if spec.lower().endswith(".csv"):
        spec = str((root / spec).resolve())
    try:
        load_path(spec, seed=0, params=base)
    except LgcfError as exc:
        raise LgcfError(f"{where}: path: {exc}") from None
    return spec


def scenario_from_dict(data: dict, where: str = "scenario", root: str | os.PathLike = ".") -> Scenario:
    """Validate a scenario table; file names in it are relative to ``root``. Raises LgcfError naming the key."""
    if not isinstance(data, dict):
        raise LgcfError(f"{where}: must be a table, got {data!r}")
    unknown = sorted(set(data) - set(SCENARIO_KEYS))
    if unknown:
        raise LgcfError(f"{where}: {unknown[0]}: unknown key (allowed: {', '.join(SCENARIO_KEYS)})")
    root = Path(root)
    controller = _check_choice(where, "controller", data.get("controller", "pi"), tuple(CONTROLLERS))
    fidelity = _check_choice(where, "fidelity", data.get("fidelity", "kinematic"), FIDELITIES)
    runs = _check_int(where, "runs", data.get("runs", 100), 1, MAX_RUNS)
    seed = _check_int(where, "seed", data.get("seed", 0), 0, 2**63 - 1)
    vary_seed = data.get("vary_seed", True)
    if not isinstance(vary_seed, bool):
        raise LgcfError(f"{where}: vary_seed = {vary_seed!r}: must be true or false")
    base = _base_params(where, data, root)
    path = _path_spec(where, data.get("path", "1"), root, base)
    tables = data.get("distributions", {})
    if not isinstance(tables, dict):
        raise LgcfError(f"{where}: distributions = {tables!r}: must be a table of tables by parameter path")
    specs = _flatten(tables, leaf=lambda v: not isinstance(v, dict) or "kind" in v)
    dists = tuple(_distribution(where, p, specs[p], base) for p in sorted(specs))
    tables = data.get("faults", [])
    if not isinstance(tables, list):
        raise LgcfError(f"{where}: faults must be an array of tables ([[faults]])")
    faults = tuple(make_fault(t, f"{where}: faults[{i}]", base) for i, t in enumerate(tables))
    check_fidelity(faults, fidelity)
    return Scenario(path, controller, fidelity, runs, seed, base, dists, vary_seed, faults)


def load_scenario(file: str | os.PathLike) -> Scenario:
    """Read and validate a sweep scenario TOML file; file names in it are relative to its folder."""
    p = Path(file)
    data = read_toml(p)
    return scenario_from_dict(data, str(p), p.parent)


# ---------------------------------------------------------------------------------------------- running


def _normalise(obj):
    """JSON round trip (tuples -> lists, NaN/inf -> None), so in-memory and on-disk records compare equal."""
    return json.loads(json.dumps(_finite(obj)))


def _finite(obj):
    if isinstance(obj, dict):
        return {str(k): _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def run_one(job: RunJob) -> dict:
    """Simulate one run; ``{"status": "ok", "metrics": ...}`` or ``{"status": "error", "error": "..."}``."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PathWarning)  # shown once when the scenario was loaded
            result = simulate(job.path, job.controller, job.fidelity, job.params, job.seed, job.faults)
        return {"status": "ok", "metrics": _finite(result.metrics)}
    except Exception as exc:  # noqa: BLE001 - a robustness study records every failing run and goes on
        text = f"{type(exc).__name__}: {exc}".strip().splitlines()[0]
        return {"status": "error", "error": text}


def run_file(out: Path, index: int) -> Path:
    return out / "runs" / f"{index:05d}.json"


def _record(job: RunJob, outcome: dict) -> dict:
    return _normalise({"format_version": RUN_FORMAT_VERSION, "index": job.index, "seed": job.seed,
                       "values": job.values, **outcome})


def _read_versioned(file: Path, what: str, label: str, version: int, hint: str = "") -> dict:
    """A JSON object written by lgcf with ``format_version`` == ``version``; else one LgcfError line."""
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise LgcfError(f"{file}: not an lgcf {what} ({exc}){hint}") from None
    if not isinstance(data, dict) or data.get("format_version") != version:
        found = data.get("format_version") if isinstance(data, dict) else None
        raise LgcfError(f"{file}: {label} format_version = {found!r}, this lgcf reads {version}")
    return data


def _load_record(file: Path, expected: dict) -> dict:
    """A run file written earlier; it must be whole and hold the draw the scenario gives its index."""
    record = _read_versioned(file, "sweep run file", "run", RUN_FORMAT_VERSION, "; delete it to run it again")
    if record.get("status") not in ("ok", "error"):
        raise LgcfError(f"{file}: status = {record.get('status')!r}: must be ok or error")
    for key in ("index", "seed", "values"):
        if record.get(key) != expected[key]:
            raise LgcfError(f"{file}: {key} = {record.get(key)!r} is not this scenario's draw "
                            f"({expected[key]!r}); the folder holds a different sweep")
    return record


def _check_folder(out: Path, fingerprint: dict, resume: bool) -> None:
    """Refuse to overwrite an earlier sweep without ``resume``, or to resume a different scenario."""
    meta_file = out / "sweep.json"
    has_runs = (out / "runs").is_dir() and any(RUN_FILE.match(p.name) for p in (out / "runs").iterdir())
    if not resume:
        if meta_file.exists() or has_runs:
            raise LgcfError(f"{out}: already holds a sweep; pass --resume (resume=True) to complete it, "
                            "or choose another output folder")
        return
    if not meta_file.exists():
        return
    meta = _read_versioned(meta_file, "sweep file", "sweep", SWEEP_FORMAT_VERSION)
    old = meta.get("scenario", {})
    for key, value in fingerprint.items():
        if old.get(key) != value:
            raise LgcfError(f"{meta_file}: a sweep of a different scenario ({key} differs); "
                            "choose another output folder")


def _jobs(scenario: Scenario) -> list[RunJob]:
    """Every run's job, built (and so validated) before anything is written."""
    jobs = []
    for i in range(scenario.runs):
        seed, values = scenario.draw(i)
        try:
            params = with_values(scenario.base, values)
        except ParameterError as exc:
            raise LgcfError(f"run {i} (seed {seed}): drawn parameters are invalid: {exc}") from None
        jobs.append(RunJob(i, seed, values, params, scenario.path, scenario.controller, scenario.fidelity,
                           scenario.faults))
    return jobs


def _execute_local(workers: int):
    """A runner of jobs in a process pool (in this process for one worker): ``execute(jobs, done)`` calls
    ``done(job, outcome)`` as each run finishes."""

    def execute(jobs: list[RunJob], done) -> None:
        if min(workers, len(jobs)) <= 1:
            for job in jobs:
                done(job, run_one(job))
            return
        pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)))
        try:
            futures = {pool.submit(run_one, job): job for job in jobs}
            for future in as_completed(futures):
                done(futures[future], future.result())
        except BrokenProcessPool:
            raise LgcfError("a worker process died; the finished runs are saved, rerun with --resume") from None
        finally:
            pool.shutdown(wait=True, cancel_futures=True)

    return execute


@contextmanager
def _executor(workers: int | None, scheduler: str | None):
    """The runner of jobs: local processes, or the Dask cluster at ``scheduler`` (connected on entry, so
    an unreachable scheduler fails before anything is written)."""
    if scheduler is None:
        yield _execute_local(workers or os.cpu_count() or 1)
        return
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:
        raise LgcfError("scheduler: needs the 'distributed' package (pip install distributed)") from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise LgcfError(f"scheduler = {scheduler!r}: cannot connect ({exc})") from None

    def execute(jobs: list[RunJob], done) -> None:
        futures = client.map(run_one, jobs, pure=False)
        by_future = dict(zip(futures, jobs, strict=True))
        for future in dask_completed(futures):
            done(by_future[future], future.result())

    with client:
        yield execute


def _check_execution(workers, scheduler) -> None:
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise LgcfError(f"workers = {workers!r}: must be an integer >= 1")
    if scheduler is not None:
        if not isinstance(scheduler, str) or not scheduler.strip():
            raise LgcfError(f"scheduler = {scheduler!r}: must be a scheduler address such as tcp://host:8786")
        if workers is not None:
            raise LgcfError("workers: not used with a Dask scheduler (the cluster's workers run the sweep)")


def run_sweep(
    scenario: Scenario | str | os.PathLike,
    out_dir: str | os.PathLike,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
) -> SweepSummary:
    """Run ``scenario`` (a :class:`Scenario` or a scenario TOML file) into ``out_dir``.

    ``workers``: local processes (default one per core); ``scheduler``: address of an existing Dask
    scheduler instead; ``resume``: keep the run files already in ``out_dir`` and run only the missing ones.
    A run that raises is recorded as failed; the sweep goes on. Returns the :class:`SweepSummary`.
    """
    start = time.perf_counter()
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    _check_execution(workers, scheduler)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise LgcfError(f"{out}: output folder is a file")
    fingerprint = scenario.fingerprint()
    _check_folder(out, fingerprint, resume)
    jobs = _jobs(scenario)
    records = {}
    if resume and (out / "runs").is_dir():
        for job in jobs:
            if run_file(out, job.index).exists():
                expected = _normalise({"index": job.index, "seed": job.seed, "values": job.values})
                records[job.index] = _load_record(run_file(out, job.index), expected)
    todo = [job for job in jobs if job.index not in records]

    def done(job: RunJob, outcome: dict) -> None:
        record = _record(job, outcome)
        atomic_write_text(run_file(out, job.index), _dumps(record))
        records[job.index] = record
        bar.update(1)

    with _executor(workers, scheduler) as execute:
        atomic_write_text(out / "sweep.json", _dumps({"format_version": SWEEP_FORMAT_VERSION,
                                                      "lgcf_version": lgcf.__version__, "scenario": fingerprint}))
        with tqdm(total=len(jobs), initial=len(records), disable=not progress, unit="run",
                  desc=f"sweep ({scenario.controller}, {scenario.fidelity})") as bar:
            execute(todo, done)
    ordered = tuple(records[i] for i in range(scenario.runs))
    summary = summarize(ordered, scenario)
    files = write_outputs(out, ordered, summary, scenario)
    return SweepSummary(summary, ordered, files, len(todo), time.perf_counter() - start)


# ---------------------------------------------------------------------------------------------- summary


def _dumps(obj) -> str:
    return json.dumps(obj, indent=1, sort_keys=True) + "\n"


def scalar_metrics(records) -> list[str]:
    """Names of the top-level numeric metrics of the successful runs (sorted)."""
    names = set()
    for r in records:
        if r["status"] == "ok":
            names.update(k for k, v in r["metrics"].items() if v is None or _is_number(v))
    return sorted(names)


def statistics(values) -> dict:
    """min, median, p95, mean, max and count of the finite ``values`` (None where there are none)."""
    x = np.array([v for v in values if v is not None], dtype=float)
    if x.size == 0:
        return {"n": 0, "min": None, "median": None, "p95": None, "mean": None, "max": None}
    return {"n": int(x.size), "min": float(x.min()), "median": float(np.median(x)),
            "p95": float(np.percentile(x, 95)), "mean": float(x.mean()), "max": float(x.max())}


def event_kinds(record: dict) -> list[str]:
    """Kinds of the time-stamped events of a run (supervisor trip and standstill, faults), sorted."""
    events = record.get("metrics", {}).get("events") or []
    return sorted({str(e["event"]) for e in events if isinstance(e, dict) and "event" in e})


def event_runs(records) -> dict:
    """{event kind: {"runs": count, "indices": [...]}} over the successful runs."""
    out: dict = {}
    for r in records:
        if r["status"] == "ok":
            for kind in event_kinds(r):
                out.setdefault(kind, []).append(r["index"])
    return {k: {"runs": len(v), "indices": v} for k, v in sorted(out.items())}


def _or_inf(value) -> float:
    """A metric for ranking: a non-finite one (stored as None) ranks as the worst."""
    return math.inf if value is None else value


def summarize(records, scenario: Scenario) -> dict:
    """The content of ``summary.json`` from the run records (ordered by index) alone."""
    ok = [r for r in records if r["status"] == "ok"]
    failed = [{"index": r["index"], "seed": r["seed"], "error": r["error"]} for r in records
              if r["status"] == "error"]
    metrics = {name: statistics([r["metrics"].get(name) for r in ok]) for name in scalar_metrics(records)}
    violating = [r for r in ok if (r["metrics"].get("constraint_violations") or 0) > 0]
    ranked = sorted(ok, key=lambda r: (-_or_inf(r["metrics"]["max_error_m"]), r["index"]))
    worst = [{"index": r["index"], "seed": r["seed"], "max_error_m": r["metrics"]["max_error_m"],
              "rms_error_m": r["metrics"]["rms_error_m"],
              "constraint_violations": r["metrics"].get("constraint_violations"), "values": r["values"]}
             for r in ranked[:N_WORST]]
    fp = scenario.fingerprint()
    return {
        "format_version": SUMMARY_FORMAT_VERSION,
        "lgcf_version": lgcf.__version__,
        "scenario": {k: fp[k] for k in ("path", "controller", "fidelity", "seed", "vary_seed", "distributions")},
        "runs": len(records),
        "ok": len(ok),
        "failed": len(failed),
        "failed_runs": failed,
        "metrics": metrics,
        "violations": {"runs_with_violations": len(violating),
                       "total": int(sum(r["metrics"].get("constraint_violations") or 0 for r in ok)),
                       "runs": [r["index"] for r in violating]},
        "events": event_runs(records),
        "worst_runs": worst,
        "files": {"summary": "summary.json", "table": "runs.csv", "histograms": "sweep_hist.png",
                  "scatter": "sweep_scatter.png", "runs": "runs/"},
    }


def runs_table(records, params: list[str], metrics: list[str]) -> str:
    """CSV text: one row per run (index, seed, status, drawn values, scalar metrics, event kinds, error)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["index", "seed", "status", *params, *metrics, "events", "error"])
    for r in records:
        m = r.get("metrics", {})
        writer.writerow([r["index"], r["seed"], r["status"], *(r["values"][p] for p in params),
                         *("" if m.get(k) is None else repr(m[k]) for k in metrics), ";".join(event_kinds(r)),
                         r.get("error", "")])
    return buf.getvalue()


def write_outputs(out: Path, records, summary: dict, scenario: Scenario) -> dict:
    """summary.json, runs.csv and the two figures, each atomically; {name: absolute path}."""
    params = [d.param for d in scenario.distributions]
    atomic_write_text(out / "runs.csv", runs_table(records, params, scalar_metrics(records)))
    plot_histograms(records, summary, out / "sweep_hist.png")
    plot_scatter(records, summary, scenario.distributions, out / "sweep_scatter.png")
    atomic_write_text(out / "summary.json", _dumps(summary))
    return {k: str((out / v).resolve()) for k, v in summary["files"].items()}


def _title(summary: dict) -> str:
    s = summary["scenario"]
    return (f"sweep: path {Path(s['path']).name}, {s['controller']}, {s['fidelity']}, {summary['ok']} of "
            f"{summary['runs']} runs ok")


def plot_histograms(records, summary: dict, png: Path) -> None:
    """Histograms of max dP and RMS dP over the successful runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, label in zip(axes, ("max_error_m", "rms_error_m"), ("max dP (m)", "RMS dP (m)"), strict=True):
        x = [r["metrics"][key] for r in records if r["status"] == "ok" and r["metrics"][key] is not None]
        ax.hist(x, bins=max(5, min(50, int(math.sqrt(len(x) or 1)) * 2)), color="tab:blue", alpha=0.8)
        st = summary["metrics"].get(key)
        if st and st["n"]:
            for q, style in (("median", "-"), ("p95", "--"), ("max", ":")):
                ax.axvline(st[q], color="k", ls=style, lw=1, label=f"{q} {st[q]:.4f} m")
            ax.legend(fontsize=8)
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        ax.grid(alpha=0.3)
    fig.suptitle(_title(summary))
    fig.tight_layout()
    atomic_write(png, lambda tmp: fig.savefig(tmp, format="png", dpi=100))
    plt.close(fig)


def plot_scatter(records, summary: dict, distributions, png: Path) -> None:
    """max dP against each swept parameter and the run seed, the worst runs marked and numbered."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in records if r["status"] == "ok" and r["metrics"]["max_error_m"] is not None]
    panels = [*distributions, None]
    cols = min(3, len(panels))
    rows = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.5 * cols, 3.5 * rows), squeeze=False)
    worst = {w["index"] for w in summary["worst_runs"][:N_MARKED]}
    y = np.array([r["metrics"]["max_error_m"] for r in ok])
    marked = np.array([r["index"] in worst for r in ok], dtype=bool)
    for ax, dist in zip(axes.flat, panels, strict=False):
        x = np.array([_abscissa(r, dist) for r in ok], dtype=float)
        ax.scatter(x[~marked], y[~marked], s=8, alpha=0.6, color="tab:blue")
        ax.scatter(x[marked], y[marked], s=18, color="tab:red", label=f"worst {N_MARKED}")
        for r, xi, yi in zip(ok, x, y, strict=True):
            if r["index"] in worst:
                ax.annotate(str(r["index"]), (xi, yi), fontsize=7, xytext=(3, 3), textcoords="offset points")
        if dist is not None and not all(_is_number(v) for v in dist.values or (0,)):
            ax.set_xticks(range(len(dist.values)), [str(v) for v in dist.values])
        ax.set_xlabel("run seed" if dist is None else dist.param)
        ax.set_ylabel("max dP (m)")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=8)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.suptitle(_title(summary))
    fig.tight_layout()
    atomic_write(png, lambda tmp: fig.savefig(tmp, format="png", dpi=100))
    plt.close(fig)


def _abscissa(record: dict, dist: Distribution | None) -> float:
    """The run's seed (``dist`` None) or drawn value; a non-numeric choice is placed at its index."""
    if dist is None:
        return float(record["seed"])
    value = record["values"][dist.param]
    return float(value) if _is_number(value) else float(dist.values.index(value))


def with_runs(scenario: Scenario, runs: int) -> Scenario:
    """``scenario`` with another number of runs (run i keeps its draw)."""
    _check_int("scenario", "runs", runs, 1, MAX_RUNS)
    return replace(scenario, runs=runs)
