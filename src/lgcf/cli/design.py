"""``lgcf design SPEC.toml``: from a tracking specification to the design that meets it (docs/design.md)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..choices import SEARCHES
from .common import add_study_options, output_dir, print_json, study_workers


def register(subparsers) -> None:
    p = subparsers.add_parser("design", help="design study: the cheapest design that meets a tracking specification")
    p.description = ("Requirements, design variables with candidates and costs in SPEC.toml; every design's worst "
                     "case over the spec's paths and seeds; the recommended design as a parameter file, with "
                     "Pareto fronts, maps, sensitivity and a report.")
    p.add_argument("spec", metavar="SPEC.toml", help="requirements, variables, costs, paths, seeds, fidelity")
    p.add_argument("--out", metavar="DIR", help="output folder (default ./design_<spec name>)")
    p.add_argument("--search", choices=list(SEARCHES),
                   help="grid (every design) or cheapest (cost order, each design stopped at its first miss); "
                        "default: the spec's, else cheapest")
    add_study_options(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..studies.design import load_spec, run_design, with_search
    from ..studies.design.outputs import OUTPUT_FILES, miss_text
    from . import EXIT_NO_DESIGN

    spec = load_spec(args.spec)
    if args.search is not None:
        spec = with_search(spec, args.search)
    out = output_dir(args.out or f"design_{Path(args.spec).stem}", files=("spec.json", *OUTPUT_FILES.values()))
    n_runs = len(spec.designs()) * len(spec.pairs())
    workers = study_workers(args, n_runs)
    result = run_design(spec, out, workers, args.scheduler, args.resume, progress=not args.json)
    s = result.summary
    rec = s["recommended"]
    if rec is None:  # on stderr, also with --json: the answer is that there is none
        print(f"lgcf design: no design meets the spec ({s['n_designs']} designs); closest (also in "
              f"{result.files['summary']}):", file=sys.stderr)
        for c in s["closest"]:
            print(f"  design {c['index']} (cost {c['cost']:.4g}: " + ", ".join(f"{k} = {v}" for k, v in
                  c["values"].items()) + f") misses {miss_text(c['misses'])}", file=sys.stderr)
    if args.json:
        print_json({**s, "files": result.files})
        return EXIT_NO_DESIGN if rec is None else 0
    print(f"design study ({s['search']}): {s['n_designs']} designs, {s['search_runs']} runs for the answer "
          f"({s['search_runs'] / s['grid_runs']:.0%} of the grid's {s['grid_runs']}), {s['sensitivity_runs']} for "
          f"the sensitivity ({s['executed']} run now, {s['reused']} resumed), {s['wall_s']:.1f} s")
    if rec:
        print(f"  recommended: design {rec['index']} (cost {rec['cost']:.4g}): "
              + ", ".join(f"{k} = {v}" for k, v in rec["values"].items()))
        for k, why in rec["no_effect"].items():
            print(f"  no effect in it (not a recommendation): {k} ({why})")
        print("  worst case: " + ", ".join(f"{k} {rec['figures'][k]:.4g}" for k in s["requirements"]))
        print(f"  parameters: {result.files['recommended']}; each run: {rec['simulate']} "
              f"(P in {', '.join(s['paths'])}, S in {', '.join(map(str, s['seeds']))})")
    else:
        print(f"  no design meets the spec (exit status {EXIT_NO_DESIGN}): the closest, with what each misses by, "
              f"on stderr and in {result.files['summary']}")
    print(f"  report: {result.files['report_md']} and {result.files['report_html']}")
    return 0 if rec else EXIT_NO_DESIGN
