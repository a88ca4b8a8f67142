"""``lgcf sweep SCENARIO.toml``: a robustness study over distributions of parameters (docs/sweep.md)."""

from __future__ import annotations

from pathlib import Path

from ..fields import RUNS
from .common import add_study_options, declared_option, output_dir, print_json, study_workers


def register(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="robustness study: one scenario over distributions of parameters")
    p.add_argument("scenario", metavar="SCENARIO.toml", help="path, controller, fidelity, runs, distributions")
    p.add_argument("--out", metavar="DIR", help="output folder (default ./sweep_<scenario name>)")
    p.add_argument("--runs", type=declared_option("--runs", RUNS),
                   help="number of runs (overrides the scenario's)")
    add_study_options(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..studies.sweep import load_scenario, run_sweep, with_runs
    from ..studies.sweep.summary import OUTPUT_FILES, param_unit, values_text

    scenario = load_scenario(args.scenario)
    if args.runs is not None:
        scenario = with_runs(scenario, args.runs)
    out = output_dir(args.out or f"sweep_{Path(args.scenario).stem}", files=("sweep.json", *OUTPUT_FILES.values()))
    workers = study_workers(args, scenario.runs)
    result = run_sweep(scenario, out, workers, args.scheduler, args.resume, progress=not args.json)
    s = result.summary
    if args.json:
        print_json({**s, "files": result.files, "executed": result.executed, "reused": result.reused,
                    "rerun": result.rerun, "wall_s": result.wall_s})
        return 0
    print(f"sweep of {s['runs']} runs ({result.executed} run now, {result.reused} resumed) "
          f"in {result.wall_s:.1f} s: {s['ok']} ok, {s['failed']} failed")
    for key, label in (("max_error_m", "max dP"), ("rms_error_m", "RMS dP")):
        st = s["metrics"].get(key)
        if st and st["n"]:
            print(f"  {label:7s} min {st['min']:.4f}  median {st['median']:.4f}  p95 {st['p95']:.4f}  "
                  f"max {st['max']:.4f} m")
    v = s["violations"]
    print(f"  runs with constraint violations {v['runs_with_violations']} (total {v['total']})")
    v = s["violations_axis"]
    print(f"  runs past a limit on the physical axis {v['runs_with_violations']} (total {v['total']})")
    for kind, e in s["events"].items():
        print(f"  runs with event {kind!r}: {e['runs']}")
    units = {d.param: param_unit(scenario, d.param) for d in scenario.distributions}
    for w in s["worst_runs"][:5]:
        dp = "n/a" if w["max_error_m"] is None else f"{w['max_error_m']:.4f} m"
        print(f"  worst: run {w['index']} (seed {w['seed']}) max dP {dp}: {values_text(w['values'], units)}")
    for f in s["failed_runs"][:5]:
        print(f"  failed: run {f['index']} (seed {f['seed']}): {f['error']}")
    print(f"  report: {result.files['report_html']} (and {Path(result.files['report_md']).name}); wrote "
          f"{result.files['summary']}, {result.files['table']}, {result.files['histograms']}, "
          f"{result.files['scatter']}")
    return 0
