"""Evaluating designs and searching them: the full grid, or the cheapest design that meets the requirements.

A design's figures are the worst case over its runs (every path x seed of the spec). Run ``k`` of design ``d``
has the index ``d * len(pairs) + k`` and its record is written to ``OUT/runs/NNNNN.json`` as it finishes, so a
search is resumable and its figures are the same whatever the workers, the order or the cluster. A variable
that does not act in a design (:func:`inactive`) does not make it another design to run: designs that differ
only in such variables share the runs of the first of them in grid order (:func:`canonical`).

``cheapest``: designs in order of cost (then grid index), in batches of :data:`BATCH`; each batch runs one
(path, seed) pair per round for the designs still standing, pairs that failed designs so far first, and a
design falls at its first run that misses a requirement. The first batch with a design that meets every
requirement ends the search: all cheaper designs have fallen, so its cheapest meeting design is the grid's.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from ...fileio import json_ready
from ...sim.api import DEFAULT_SENSORS
from ...sim.rover_sensors import ROVER_SENSORS
from ..runner import Job, Runner, simulation_record
from .spec import Design, DesignSpec

BATCH = 4


@dataclass(frozen=True)
class Evaluation:
    """A design's worst-case figures over the runs done (``complete``: all of them), whether each
    requirement holds, and the run that made it fall (if one did)."""

    design: Design
    figures: dict
    complete: bool
    meets: bool
    failed_at: tuple | None
    runs: int


def inactive(design: Design) -> dict:
    """The variables that do not act in ``design``, each with why: a parameter of a rover sensor's section
    (``cable_angle.*``, ``telemetry.*``) in a design without that sensor, or of the fusion estimator
    (``fusion.*``) in a design on the vision alone."""
    out = {}
    for name in design.values:
        section = name.partition(".")[0]
        sensor = next((s for s in ROVER_SENSORS if s.replace("-", "_") == section), None)
        if sensor is not None and sensor not in design.sensors:
            out[name] = f"no {sensor} sensor in this design"
        elif section == "fusion" and design.sensors == DEFAULT_SENSORS:
            out[name] = "no fusion estimator in this design (the vision alone)"
    return out


def canonical(designs) -> dict:
    """{grid index: the design whose runs it takes}: the first design in grid order with the same controller,
    sensors and values of the variables that act (:func:`inactive`)."""
    first: dict = {}
    out = {}
    for d in sorted(designs, key=lambda d: d.index):
        off = inactive(d)
        key = (d.controller, d.sensors, repr(sorted((k, v) for k, v in d.values.items() if k not in off)))
        out[d.index] = first.setdefault(key, d)
    return out


def run_figures(record: dict) -> dict:
    """The requirement figures of one run record (None for a failed run)."""
    if record["status"] != "ok":
        return {}
    m = record["metrics"]
    out = {k: m[k] for k in ("max_error_m", "rms_error_m", "eps_h", "eps_v", "constraint_violations",
                             "constraint_violations_axis")}
    loads = [x for a in ("crane", "trolley") for x in m[a].get("motor_thermal_load", [])]
    if loads:
        out["thermal_load"] = max(loads)
    if m.get("bridge", {}).get("max_skew_m") is not None:
        out["max_skew_m"] = m["bridge"]["max_skew_m"]
    return out


def misses(figures: dict, requirements: dict) -> dict:
    """By how much each requirement is missed (figure minus bound, > 0), over the figures given."""
    out = {}
    for key, bound in requirements.items():
        value = figures.get(key)
        if value is None or value > bound:
            out[key] = float("inf") if value is None else value - bound
    return out


class Evaluator:
    """Runs the (path, seed) pairs of ``designs`` (the spec's) through ``runner``
    (:class:`lgcf.studies.runner.Runner`: the run files in the study folder, resumed or run), keeping every
    run record (``records``, by run index)."""

    def __init__(self, spec: DesignSpec, runner: Runner, designs):
        self.spec, self.runner = spec, runner
        self.records: dict = {}
        self.pairs = spec.pairs()
        self.canonical = canonical(designs)

    def run_index(self, design: Design, k: int) -> int:
        """The index of run ``k`` of ``design``: that of the design whose runs it takes (:func:`canonical`)."""
        return self.canonical[design.index].index * len(self.pairs) + k

    def job(self, design: Design, k: int) -> Job:
        path, seed = self.pairs[k]
        design = self.canonical[design.index]
        index = self.run_index(design, k)
        return Job(f"{index:05d}", simulation_record,
                   (path, design.controller, self.spec.fidelity, design.params, seed, (), design.sensors),
                   {"index": index, "seed": seed, "values": json_ready(design.values)})

    def run(self, wanted: list[tuple[Design, int]]) -> None:
        """Run the (design, pair index) runs not yet recorded."""
        indices = [self.run_index(d, k) for d, k in wanted]
        jobs = [self.job(d, k) for d, k in wanted]
        records = self.runner.run(jobs)
        self.records.update({i: records[job.key] for i, job in zip(indices, jobs, strict=True)})

    def complete(self, designs: list[Design]) -> list[Evaluation]:
        """Every run of ``designs``, then their evaluations over all runs (figures of every run)."""
        self.run([(d, k) for d in designs for k in range(len(self.pairs))])
        return [self.full(d) for d in designs]

    def full(self, design: Design) -> Evaluation:
        """The worst case over every run of a completely run design."""
        figures: dict = {}
        first_miss = None
        for k in range(len(self.pairs)):
            one = run_figures(self.records[self.run_index(design, k)])
            if first_miss is None and misses(one, self.spec.requirements):
                first_miss = self.pairs[k]
            for key, value in one.items():
                figures[key] = max(figures.get(key, value), value)
        return Evaluation(design, figures, True, first_miss is None and not misses(figures, self.spec.requirements),
                          first_miss, len(self.pairs))


def grid(evaluator: Evaluator, designs: list[Design]) -> list[Evaluation]:
    """Every run of every design."""
    return evaluator.complete(designs)


def cheapest(evaluator: Evaluator, designs: list[Design]) -> list[Evaluation]:
    """The cost-ordered search of the module docstring; the evaluations of every design it touched."""
    order = sorted(designs, key=lambda d: (d.cost, d.index))
    n_pairs = len(evaluator.pairs)
    failures: Counter = Counter()
    touched: list[Evaluation] = []
    for start in range(0, len(order), BATCH):
        standing = order[start:start + BATCH]
        done_pairs: dict[int, set] = {d.index: set() for d in standing}
        fallen: dict[int, tuple] = {}
        while True:
            alive = [d for d in standing if d.index not in fallen and len(done_pairs[d.index]) < n_pairs]
            if not alive:
                break
            rank = sorted(range(n_pairs), key=lambda k: (-failures[k], k))
            wanted = [(d, next(k for k in rank if k not in done_pairs[d.index])) for d in alive]
            evaluator.run(wanted)
            for d, k in wanted:
                done_pairs[d.index].add(k)
                record = evaluator.records[evaluator.run_index(d, k)]
                if misses(run_figures(record), evaluator.spec.requirements):
                    fallen[d.index] = evaluator.pairs[k]
                    failures[k] += 1
        batch = []
        for d in standing:
            figures: dict = {}
            for k in done_pairs[d.index]:
                for key, value in run_figures(evaluator.records[evaluator.run_index(d, k)]).items():
                    figures[key] = max(figures.get(key, value), value)
            ok = d.index not in fallen
            batch.append(Evaluation(d, figures, ok, ok, fallen.get(d.index), len(done_pairs[d.index])))
        touched += batch
        if any(e.meets for e in batch):
            break
    return touched


SEARCH = {"grid": grid, "cheapest": cheapest}
