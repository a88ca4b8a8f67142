"""One-command reproduction of the paper's Section 5: paths 1-4 x {PI, LQI, explicit MPC}.

:func:`reproduce` runs every (path, controller) pair (in parallel on the local cores), writes the paper's
figures (Fig. 4-7 paths, Fig. 9-12 comparisons), the results table ``results.json`` and a report
(``report.md``, ``report.html``) that sets each number beside the paper's claim.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

import lgcf

from ..errors import LgcfError
from ..params import FacilityParams
from ..paths import builtin_path, plot_path
from ..position.registry import make_controller
from ..sim.api import check_run_args, simulate
from .figures import plot_runs
from .report import claims, results_table, write_report

PATHS = (1, 2, 3, 4)
CONTROLLERS = ("pi", "lqi", "empc")
RESULTS_FORMAT_VERSION = 1


@dataclass(frozen=True)
class Reproduction:
    """What :func:`reproduce` produced: the table rows, the paper-claim checks and the files written."""

    rows: list
    claims: list
    files: dict = field(default_factory=dict)


def _run(job):
    path, controller, fidelity, params, seed = job
    result = simulate(path, controller, fidelity, params, seed)
    return path, controller, result


def reproduce(
    out_dir: str | os.PathLike = "reproduction",
    fidelity: str = "kinematic",
    seed: int = 0,
    params: FacilityParams | None = None,
    controllers: tuple[str, ...] = CONTROLLERS,
    workers: int | None = None,
    progress: bool = True,
) -> Reproduction:
    """Run paths 1-4 with each controller, write figures, ``results.json`` and the report into ``out_dir``."""
    params = params or FacilityParams()
    check_run_args(fidelity, seed)
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise LgcfError(f"workers = {workers!r}: must be an integer >= 1")
    for c in controllers:
        make_controller(c, params, "crane")  # refuses an unknown name before anything is written
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(p, c, fidelity, params, seed) for p in PATHS for c in controllers]
    workers = workers or min(len(jobs), os.cpu_count() or 1)
    runs: dict = {}
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for path, controller, result in tqdm(pool.map(_run, jobs), total=len(jobs), disable=not progress,
                                             desc=f"reproduce ({fidelity})", unit="run"):
            runs[(path, controller)] = result
    files = {}
    for i, p in enumerate(PATHS):
        desired = builtin_path(p, seed=seed, params=params)
        files[f"fig{4 + i}"] = str(plot_path(desired, out / f"fig{4 + i}_path{p}.png", params))
        fig = out / f"fig{9 + i}_path{p}_comparison.png"
        plot_runs({c: runs[(p, c)].signals for c in controllers}, fig, title=f"path {p}: " + ", ".join(controllers))
        files[f"fig{9 + i}"] = str(fig)
    rows = results_table(runs)
    checks = claims(rows, controllers)
    meta = {"format_version": RESULTS_FORMAT_VERSION, "lgcf_version": lgcf.__version__, "fidelity": fidelity,
            "seed": seed, "controllers": list(controllers), "params": params.to_dict()}
    files.update(write_report(out, rows, checks, meta, files))
    return Reproduction(rows, checks, files)
