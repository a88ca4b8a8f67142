"""``lgcf mpqp solve F.json``: solve any mpQP in the export-qp format (keys H, F, A, b, S, theta_min/max)."""

from __future__ import annotations

from ..mpqp.law import law_from_partition
from ..mpqp.problem import MPQP
from ..mpqp.solver import solve_mpqp
from .common import output_file, print_summary


def register(subparsers) -> None:
    p = subparsers.add_parser("mpqp", help="multi-parametric QP solver")
    sub = p.add_subparsers(dest="mpqp_command", required=True)
    s = sub.add_parser("solve", help="partition the parameter box of an mpQP file into critical regions")
    s.add_argument("problem", metavar="F.json", help="min 1/2 z'Hz + theta'Fz s.t. A z <= b + S theta")
    s.add_argument("--out", metavar="PARTITION", help="write the explicit law (.npz, see docs/empc.md)")
    s.add_argument("--json", action="store_true", help="print JSON: n_regions, solve_s, n_qp, ...")
    s.set_defaults(func=run)


def run(args) -> int:
    problem = MPQP.load(args.problem)
    out = output_file(args.out) if args.out else None  # checked before the (long) solve
    partition = solve_mpqp(problem)
    law = law_from_partition(partition, {"source": str(args.problem)})
    if out is not None:
        law.save(out)
    out = {"n_regions": len(partition.regions), "solve_s": partition.solve_s, "tree_depth": law.tree_depth,
           **partition.stats}
    print_summary(out, args.json)
    return 0
