"""Running a sweep's jobs through :mod:`lgcf.studies.runner`: local processes or an existing Dask cluster,
with resume.

Runs go to a local process pool (one worker per core by default) or to an existing Dask cluster
(``scheduler="tcp://host:8786"``). ``OUT/sweep.json`` is written first; each finished run is written
atomically to ``OUT/runs/NNNNN.json`` by the calling process; ``resume=True`` runs only the missing ones, so
an interrupted sweep is resumable. The summary (:mod:`.summary`) is computed from the run records alone, so it
is the same serial, parallel, through Dask or resumed; it is written as one output set
(:func:`lgcf.fileio.output_set`) whose manifest also lists ``sweep.json`` and every run file.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

from ...errors import LgcfError
from ...fileio import output_set
from ...params import FacilityParams, ParameterError
from ...sim.api import DEFAULT_SENSORS
from ..runner import (
    Job,
    Progress,
    Runner,
    StudyBudget,
    check_execution,
    check_output_folder,
    check_study_folder,
    run_file,
    simulation_record,
    write_study_meta,
)
from .scenario import SweepScenario, load_scenario
from .summary import OUTPUT_FILES, summarize, write_outputs

SWEEP_FORMAT_VERSION = 1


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
    sensors: tuple = DEFAULT_SENSORS

    def job(self) -> Job:
        """This run as a job of :mod:`lgcf.studies.runner` (its run file ``runs/NNNNN.json``)."""
        return Job(f"{self.index:05d}", simulation_record,
                   (self.path, self.controller, self.fidelity, self.params, self.seed, self.faults, self.sensors),
                   {"index": self.index, "seed": self.seed, "values": self.values})


@dataclass(frozen=True)
class SweepSummary:
    """What :func:`run_sweep` produced. ``summary`` is the content of ``summary.json`` (independent of how
    and where the runs were executed); ``records`` the run records by index; ``files`` absolute paths;
    ``executed`` the runs simulated by this call, ``reused`` those read back from the run files of an earlier
    one (resumed), ``rerun`` those of its run files that failed their check and were simulated again
    (:func:`lgcf.studies.records.verified_record`); ``wall_s`` its wall time."""

    summary: dict
    records: tuple
    files: dict
    executed: int
    wall_s: float
    reused: int = 0
    rerun: int = 0


def _jobs(scenario: SweepScenario) -> list[RunJob]:
    """Every run's job, built (and so validated) and costed (:class:`lgcf.studies.runner.StudyBudget`) before
    anything is written."""
    jobs, budget = [], StudyBudget(f"sweep: {scenario.runs} runs", scenario.runs)
    for i in range(scenario.runs):
        seed, values = scenario.draw(i)
        try:
            params = scenario.run_params(values)
        except ParameterError as exc:
            raise LgcfError(f"run {i} (seed {seed}): drawn parameters are invalid: {exc}") from None
        budget.add(scenario.path, params, scenario.fidelity)
        jobs.append(RunJob(i, seed, values, params, scenario.path, scenario.controller, scenario.fidelity,
                           scenario.faults))
    return jobs


def run_sweep(
    scenario: SweepScenario | str | os.PathLike,
    out_dir: str | os.PathLike,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
) -> SweepSummary:
    """Run ``scenario`` (a :class:`SweepScenario` or a scenario TOML file) into ``out_dir``.

    ``workers``: local processes (default one per core); ``scheduler``: address of an existing Dask
    scheduler instead; ``resume``: keep the run files already in ``out_dir`` and run only the missing ones.
    A run that raises is recorded as failed; the sweep goes on. Returns the :class:`SweepSummary`.
    """
    start = time.perf_counter()
    if not isinstance(scenario, SweepScenario):
        scenario = load_scenario(scenario)
    workers = check_execution(workers, scheduler)
    out = Path(out_dir)
    check_output_folder(out, ("sweep.json", *OUTPUT_FILES.values()))
    fingerprint = scenario.fingerprint()
    check_study_folder(out, "sweep.json", "sweep", "scenario", fingerprint, resume, SWEEP_FORMAT_VERSION)
    runner = Runner(out, "sweep", "scenario", Progress(f"sweep ({scenario.controller}, {scenario.fidelity})",
                                                        scenario.runs, progress), workers, scheduler, resume)
    jobs = [run.job() for run in _jobs(scenario)]
    runner.reuse(jobs)  # the run files kept are checked before anything is written
    with runner:
        write_study_meta(out, "sweep.json", "scenario", fingerprint, SWEEP_FORMAT_VERSION)
        records = runner.run(jobs)
    ordered = tuple(records[job.key] for job in jobs)
    summary = summarize(ordered, scenario)
    keep = ("sweep.json", *(run_file(out, job.key).relative_to(out).as_posix() for job in jobs))
    with output_set(out, "lgcf sweep", keep) as staged:
        write_outputs(staged.staging, ordered, summary, scenario)
    files = {k: str((out / v).resolve()) for k, v in summary["files"].items()}
    return SweepSummary(summary, ordered, files, runner.executed, time.perf_counter() - start, runner.reused,
                        runner.rerun)
