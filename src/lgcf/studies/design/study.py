"""``run_design``: a spec in, the recommended design and the study's files out (docs/design.md)."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import lgcf

from ...fileio import json_ready, output_set
from ...params import AXES
from ...position.registry import controller_spec, make_controller
from ..runner import (
    Progress,
    Runner,
    StudyBudget,
    check_execution,
    check_output_folder,
    check_study_folder,
    write_study_meta,
)
from .outputs import FORMAT_VERSION, OUTPUT_FILES, acting_values, closest, simulate_command, write_outputs
from .search import SEARCH, Evaluator, canonical, inactive
from .spec import DesignSpec, load_spec


@dataclass(frozen=True)
class DesignResult:
    """What :func:`run_design` produced: the summary (``design.json``) and the files written."""

    summary: dict
    files: dict


def build_laws(designs) -> None:
    """Build (into the law cache) each distinct explicit law the designs need, once, before the runs."""
    seen = set()
    for d in designs:
        if controller_spec(d.controller).explicit_law:
            for axis in AXES:
                key = (d.controller, axis, d.params.axis(axis), d.params.loop(axis), d.params.position_loop.Ts)
                if key not in seen:
                    seen.add(key)
                    make_controller(d.controller, d.params, axis)


def run_design(spec: DesignSpec | str | os.PathLike, out_dir: str | os.PathLike, workers: int | None = None,
               scheduler: str | None = None, resume: bool = False, progress: bool = True) -> DesignResult:
    """Search ``spec`` (a :class:`DesignSpec` or a spec file) and write the study into ``out_dir``."""
    start = time.perf_counter()
    if not isinstance(spec, DesignSpec):
        spec = load_spec(spec)
    workers = check_execution(workers, scheduler)
    out = Path(out_dir)
    check_output_folder(out, ("spec.json", *OUTPUT_FILES.values()))
    fingerprint = json_ready({"lgcf_version": lgcf.__version__, "spec": spec.source, "base": spec.base.to_dict()})
    check_study_folder(out, "spec.json", "design study", "spec", fingerprint, resume, FORMAT_VERSION)
    designs = spec.designs()
    shared = canonical(designs)
    distinct = len({d.index for d in shared.values()})
    grid_runs = distinct * len(spec.pairs())
    budget = StudyBudget(f"design: up to {grid_runs} runs", grid_runs)
    for d in {d.index: d for d in shared.values()}.values():
        for path, _ in spec.pairs():
            budget.add(path, d.params, spec.fidelity, d.sensors)
    build_laws(designs)
    runner = Runner(out, "design study", "spec", Progress(f"design ({spec.search}, {spec.fidelity})", grid_runs,
                                                          progress, at_most=spec.search != "grid"),
                    workers, scheduler, resume)
    with runner:
        write_study_meta(out, "spec.json", "spec", fingerprint, FORMAT_VERSION)
        evaluator = Evaluator(spec, runner, designs)
        evaluations = SEARCH[spec.search](evaluator, designs)
        searched: dict = {}  # runs per design run (designs that share their runs counted once)
        for e in evaluations:
            key = shared[e.design.index].index
            searched[key] = max(searched.get(key, 0), e.runs)
        search_runs = sum(searched.values())
        complete = {e.design.index: e for e in evaluations if e.complete}
        meeting = sorted((e for e in complete.values() if e.meets), key=lambda e: (e.design.cost, e.design.index))
        answer = meeting[0] if meeting else None
        near = []
        if answer is None:  # the closest designs, over all their runs (of designs sharing runs the cheapest)
            cheapest_of = {}
            for e in sorted(evaluations, key=lambda e: (e.design.cost, e.design.index)):
                cheapest_of.setdefault(shared[e.design.index].index, e)
            done = evaluator.complete([e.design for e, _ in closest(list(cheapest_of.values()), spec.requirements)])
            complete.update({e.design.index: e for e in done})
            near = closest(done, spec.requirements)
        centre = answer or (near[0][0] if near else None)
        sensitivity = []
        if centre is not None:
            for v in (v for v in spec.variables if v.name not in inactive(centre.design)):
                others = [d for d in designs if d.values[v.name] != centre.design.values[v.name]
                          and all(d.values[n] == centre.design.values[n] for n in d.values if n != v.name)]
                for e in evaluator.complete(others):
                    complete[e.design.index] = e
                    sensitivity.append({"variable": v.name, "value": e.design.values[v.name], "index": e.design.index,
                                        "cost": e.design.cost, **{k: e.figures.get(k) for k in spec.requirements},
                                        "meets": e.meets})
    touched = {e.design.index: e for e in evaluations} | complete
    all_evals = sorted(touched.values(), key=lambda e: e.design.index)
    summary = {
        "format_version": FORMAT_VERSION, "lgcf_version": lgcf.__version__, "search": spec.search,
        "fidelity": spec.fidelity, "paths": list(spec.paths), "seeds": list(spec.seeds),
        "requirements": spec.requirements, "n_designs": len(designs), "grid_runs": grid_runs,
        "search_runs": search_runs,
        "sensitivity_runs": sum(len(spec.pairs()) - searched.get(shared[r["index"]].index, 0) for r in sensitivity),
        "distinct_designs": distinct,
        "executed": runner.executed, "reused": runner.reused, "rerun": runner.rerun,
        "evaluated_designs": len(all_evals),
        "meeting_designs": sum(e.meets for e in all_evals), "wall_s": time.perf_counter() - start,
        "recommended": None if answer is None else {
            "index": answer.design.index, "values": acting_values(answer.design),
            "controller": answer.design.controller, "sensors": list(answer.design.sensors),
            "no_effect": inactive(answer.design), "simulate": simulate_command(answer.design, spec.fidelity),
            "cost": answer.design.cost, "figures": answer.figures},
        "closest": [{"index": e.design.index, "values": e.design.values, "cost": e.design.cost, "figures": e.figures,
                     "misses": m} for e, m in near] if answer is None else [],
    }
    keep = ("spec.json", *(p.relative_to(out).as_posix() for p in sorted((out / "runs").glob("*.json"))))
    with output_set(out, "lgcf design", keep) as staged:
        files = write_outputs(staged.staging, spec, summary, all_evals, sensitivity, answer, near)
    return DesignResult(summary, {k: str(staged.final(v)) for k, v in files.items()})
