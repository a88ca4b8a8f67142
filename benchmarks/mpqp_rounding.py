"""Measurements of docs/empc.md ("The solver as a general tool"): what the strict solve's rounding rule, a
constraint row that cancels below 2^-40 of its terms counts as zero (and active rows dependent to 2^-40
violate LICQ), would change if the explicit-MPC laws were built with it.

    .venv/bin/python benchmarks/mpqp_rounding.py laws [--samples 20000]   # the six shipped laws, about 1 min
    .venv/bin/python benchmarks/mpqp_rounding.py golden                   # the golden runs, about 10 min

``laws`` builds each shipped law (default, preview, paper-literal; crane and trolley) as it is built and with the
rule (one exploration, no rescaling, no step cut to the feasible set, no refinement: only the rule), and
prints per law the regions, the active sets lost and gained, completeness and the largest first-move
difference between the two laws at uniform parameters both cover. ``golden`` reruns each golden run of
``tests/golden`` twice, every law built afresh as built and with the rule, and prints whether the two runs
are identical (their largest relative deviation, and that from the stored record).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from lgcf.mpqp import explorer, solver
from lgcf.mpqp.law import law_from_partition
from lgcf.mpqp.partition import Partition
from lgcf.mpqp.problem import feasible_scale
from lgcf.params import FacilityParams
from lgcf.position.formulation import axis_formulation, paper_literal
from lgcf.position.preview import preview_formulation

GOLDEN = Path(__file__).resolve().parents[1] / "tests" / "golden"
LAWS = {"default": lambda axis: axis_formulation(FacilityParams(), axis),
        "preview": lambda axis: preview_formulation(FacilityParams(), axis),
        "literal": lambda axis: axis_formulation(paper_literal(FacilityParams()), axis)}


class RoundingExplorer(explorer.Explorer):
    """An exploration whose critical regions are built with the strict solve's rounding rule, all else as built."""

    def region(self, active):
        self.strict = True
        try:
            return super().region(active)
        finally:
            self.strict = False


def with_rule(problem) -> Partition:
    """One exploration of ``problem`` with the rule, its completeness checked as :func:`solver.solve_mpqp` does."""
    ex = RoundingExplorer(problem, 1e-9, 1e-8, 0, None, feasible_scale(problem), 0, False)
    t0 = time.perf_counter()
    ex.run()
    figures = solver.coverage(ex)
    complete = (ex.unresolved == 0 and figures["sampled_uncovered"] == 0 and figures["facets_without_neighbor"] == 0
                and figures["boundary_uncovered"] == 0)
    return Partition(problem, ex.regions, time.perf_counter() - t0,
                     {"unresolved_facets": ex.unresolved, **figures, "complete": complete, "length_scale": ex.scale})


def laws(samples: int) -> None:
    print("| law | regions as built / with the rule | active sets lost, gained | complete | max abs(du0) (m/s^2) |")
    print("| --- | --- | --- | --- | --- |")
    for kind, formulation in LAWS.items():
        for axis in ("crane", "trolley"):
            p = formulation(axis).problem
            built, ruled = solver.solve_mpqp(p), with_rule(p)
            thetas = np.random.default_rng(0).uniform(p.theta_min, p.theta_max, (samples, p.n_theta))
            u_built, r_built = law_from_partition(built).evaluate_many(thetas)
            u_ruled, r_ruled = law_from_partition(ruled).evaluate_many(thetas)
            both = (r_built >= 0) & (r_ruled >= 0)
            a, b = {r.active for r in built.regions}, {r.active for r in ruled.regions}
            du = float(np.max(np.abs(u_built - u_ruled)[both])) if both.any() else math.nan
            print(f"| {kind} {axis} | {len(a)} / {len(b)} | {len(a - b)}, {len(b - a)} | "
                  f"{built.stats['complete']} / {ruled.stats['complete']} | {du:.3g} "
                  f"({int(both.sum())} of {samples}) |", flush=True)


def _deviation(ref, new) -> float:
    """The largest relative deviation between two records' numbers (inf where their structure differs)."""
    if isinstance(ref, dict) and isinstance(new, dict):
        if set(ref) != set(new):
            return math.inf
        return max((_deviation(ref[k], new[k]) for k in ref), default=0.0)
    if isinstance(ref, list) and isinstance(new, list):
        if len(ref) != len(new):
            return math.inf
        return max((_deviation(a, b) for a, b in zip(ref, new, strict=True)), default=0.0)
    if isinstance(ref, bool) or isinstance(new, bool) or not all(isinstance(x, int | float) for x in (ref, new)):
        return 0.0 if ref == new else math.inf
    scale = max(abs(ref), abs(new))
    return 0.0 if scale == 0.0 else abs(new - ref) / scale


def golden() -> None:
    spec = importlib.util.spec_from_file_location("golden_regenerate", GOLDEN / "regenerate.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    caches = {explorer.Explorer: tempfile.mkdtemp(prefix="lgcf-built-"),
              RoundingExplorer: tempfile.mkdtemp(prefix="lgcf-rounding-")}  # each law built afresh either way
    for file in sorted((GOLDEN / "runs").glob("*.json")):
        record = json.loads(file.read_text())
        runs = []
        for kind, cache in caches.items():
            solver.Explorer, os.environ["LGCF_CACHE_DIR"] = kind, cache
            runs.append(json.loads(json.dumps(gen.rerun(record), allow_nan=False)))
        built, ruled = runs
        print(f"{file.stem}: with the rule {'identical to' if ruled == built else 'differs from'} as built "
              f"(largest relative deviation {_deviation(built, ruled):.3g}; from the stored record "
              f"{_deviation(record, ruled):.3g})", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    sub.add_parser("laws").add_argument("--samples", type=int, default=20000)
    sub.add_parser("golden")
    args = parser.parse_args()
    laws(args.samples) if args.what == "laws" else golden()


if __name__ == "__main__":
    main()
