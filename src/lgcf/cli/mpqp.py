"""``lgcf mpqp solve F.json``: solve any mpQP in the export-qp format (keys H, F, A, b, S, theta_min/max)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import LgcfError
from .common import interruptible, output_file, print_summary, region_progress

if TYPE_CHECKING:
    from ..mpqp.problem import MPQP

MAX_THETA, MAX_Z, MAX_CONSTRAINTS = 8, 20, 100


def register(subparsers) -> None:
    p = subparsers.add_parser("mpqp", help="multi-parametric QP solver")
    sub = p.add_subparsers(dest="mpqp_command", required=True)
    s = sub.add_parser("solve", help="partition the parameter box of an mpQP file into critical regions")
    s.add_argument("problem", metavar="F.json", help="min 1/2 z'Hz + theta'Fz s.t. A z <= b + S theta")
    s.add_argument("--out", metavar="PARTITION", help="write the explicit law (.npz, see docs/empc.md)")
    s.add_argument("--json", action="store_true", help="print JSON: n_regions, solve_s, n_qp, ...")
    s.add_argument("--allow-large", action="store_true",
                   help=f"solve beyond {MAX_THETA} parameters, {MAX_Z} variables or {MAX_CONSTRAINTS} constraints "
                        "(the partition may take hours and much memory)")
    s.set_defaults(func=run)


def check_size(problem: MPQP, where: str) -> None:
    """Refuse an mpQP whose partition is out of practical reach: the number of critical regions grows
    exponentially with the constraints and the parameters (a 3-parameter law of 8 moves has 2000 regions)."""
    for what, n, limit in (("parameters", problem.n_theta, MAX_THETA), ("variables", problem.n_z, MAX_Z),
                           ("constraints", problem.A.shape[0], MAX_CONSTRAINTS)):
        if n > limit:
            raise LgcfError(f"{where}: {n} {what}, beyond the {limit} an explicit solution is practical for "
                            "(pass --allow-large to solve it anyway)")


def run(args) -> int:
    from ..mpqp.law import law_from_partition
    from ..mpqp.problem import MPQP
    from ..mpqp.solver import solve_mpqp

    problem = MPQP.load(args.problem)
    if not args.allow_large:
        check_size(problem, f"mpQP file {args.problem}")
    out = output_file(args.out) if args.out else None  # checked before the (long) solve
    partition = interruptible(lambda stop: solve_mpqp(problem, progress=region_progress("mpQP", stop=stop),
                                                     strict=True))
    st = partition.stats
    if not st["complete"]:
        raise LgcfError(f"mpQP file {args.problem}: the partition is incomplete ({st['unresolved_facets']} facets "
                        f"unresolved, {st['facets_without_neighbor']} without a neighbour, {st['sampled_uncovered']} "
                        f"of {st['sampled_feasible']} sampled feasible parameters uncovered, "
                        f"{st['boundary_uncovered']} of {st['boundary_facets']} boundary facets with feasible "
                        f"parameters uncovered beyond; the tolerances are relative to {st['length_scale']:g}, "
                        f"{st['refinements']} times refined, the finest the float resolution of theta allows): "
                        "nothing written")
    law = law_from_partition(partition, {"source": str(args.problem)})
    if out is not None:
        law.save(out)
    out = {"n_regions": len(partition.regions), "solve_s": partition.solve_s, "tree_depth": law.tree_depth,
           **partition.stats}
    print_summary(out, args.json)
    return 0
