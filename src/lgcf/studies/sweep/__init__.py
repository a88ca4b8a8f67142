"""Robustness studies: one scenario run over distributions of parameters and seeds, in parallel.

A sweep scenario (TOML, see ``docs/sweep.md``) names a path, a position controller, a fidelity, the base
parameters (a parameter file and/or dotted-path overrides), the number of runs, a master seed and
distributions of parameters by dotted path. :mod:`.scenario` validates it and draws each run's values,
:mod:`.execution` runs the jobs (local processes or Dask, resumable) and :mod:`.summary` summarises the run
records (``summary.json``, ``runs.csv``, figures).
"""

from ...limits import MAX_RUNS
from .execution import SweepSummary, run_sweep
from .scenario import SweepScenario, load_scenario, scenario_from_dict, with_runs

__all__ = ["MAX_RUNS", "SweepScenario", "SweepSummary", "load_scenario", "run_sweep", "scenario_from_dict",
           "with_runs"]
