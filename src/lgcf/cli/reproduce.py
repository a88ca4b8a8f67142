"""``lgcf reproduce``: the paper's Section 5 in one command (paths 1-4 x PI, LQI, explicit MPC)."""

from __future__ import annotations

from ..choices import FIDELITIES
from ..fields import SEED, WORKERS
from ..position.registry import CONTROLLERS, controllers_with
from .common import add_config_option, capped_workers, declared_option, output_dir, params_from_args, print_json


def register(subparsers) -> None:
    p = subparsers.add_parser("reproduce", help="reproduce the paper's comparison: figures, table, report")
    p.description = ("Paths 1-4 x PI, LQI, explicit MPC (the paper's Sec. 5) and lgcf's preview MPC, and the paper's "
                     "claims measured again with one assumption changed at a time (docs/assumptions.md).")
    p.add_argument("--out", default="reproduction", metavar="DIR", help="output directory (default ./reproduction)")
    p.add_argument("--fidelity", default="kinematic", choices=list(FIDELITIES),
                   help="kinematic (ideal speed loop) or drive (the full three-loop servo); default kinematic")
    p.add_argument("--seed", type=declared_option("--seed", SEED), default=0,
                   help="seed of path noise and sensors (default 0)")
    defaults = controllers_with(study="reproduce")
    p.add_argument("--controllers", nargs="+", default=list(defaults), choices=list(CONTROLLERS),
                   help=f"controllers to compare (default: {' '.join(defaults)})")
    p.add_argument("--workers", type=declared_option("--workers", WORKERS), default=None,
                   help="parallel runs (default: one per core; at most one per run and one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on the Dask cluster of this scheduler (tcp://host:port); give only a scheduler you "
                        "trust: Dask exchanges pickled data, which can run code")
    p.add_argument("--resume", action="store_true",
                   help="reuse the run files DIR/runs holds of the same runs (an interrupted reproduction keeps "
                        "those it finished), run only the others")
    add_config_option(p)
    p.add_argument("--json", action="store_true",
                   help="print the table, the claim checks and the assumptions table as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..studies.reproduce import PATHS, output_names, reproduce

    params = params_from_args(args)
    workers = args.workers if args.scheduler else capped_workers(args.workers, len(PATHS) * len(args.controllers))
    out = output_dir(args.out, files=output_names(tuple(args.controllers)))
    result = reproduce(out, args.fidelity, args.seed, params, tuple(args.controllers), workers,
                       progress=not args.json, scheduler=args.scheduler, resume=args.resume)
    if args.json:
        print_json({"rows": result.rows, "claims": result.claims, "assumptions": result.assumptions,
                    "files": result.files, "executed": result.executed, "reused": result.reused,
                    "rerun": result.rerun})
        return 0
    print(f"reproduction of {result.executed + result.reused} runs ({result.executed} run now, {result.reused} "
          "reused)")
    for c in result.claims:
        print(f"  [{'holds' if c['holds'] else 'FAILS'}] {c['claim']}")
    print(f"report: {result.files['report_md']} and {result.files['report_html']}; table: {result.files['results']}")
    return 0
