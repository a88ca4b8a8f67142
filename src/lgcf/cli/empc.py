"""``lgcf empc build|eval|verify|export-qp|export-c|plot``: the explicit position-loop MPC of one axis."""

from __future__ import annotations

import argparse

from ..errors import LgcfError
from ..fields import SEED
from ..limits import QP_SOLVE_STEPS, check_budget
from ..params import AXES
from .common import (
    add_config_option,
    declared_option,
    interruptible,
    output_dir,
    output_file,
    params_from_args,
    print_summary,
    region_progress,
)

VERIFY_BYTES = 80  # per sample: the parameter (3 floats), the law's answer and region, temporaries


def _int_at_least(lo: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = lo - 1
        if value < lo:
            raise argparse.ArgumentTypeError(f"{text!r}: must be an integer >= {lo}")
        return value

    return parse


def register(subparsers) -> None:
    p = subparsers.add_parser("empc", help="explicit MPC of the position loop (Sec. 3)")
    sub = p.add_subparsers(dest="empc_command", required=True)

    def cmd(name, help_text, func):
        s = sub.add_parser(name, help=help_text, description=help_text)
        s.add_argument("--axis", required=True, choices=AXES, help="the axis whose law is meant")
        add_config_option(s)
        s.set_defaults(func=func)
        return s

    s = cmd("build", "solve the mpQP (and store it in the cache)", run_build)
    s.add_argument("--json", action="store_true", help="print JSON: n_regions, build_s, tree_depth")
    s = cmd("eval", "first moves for the parameter rows of a CSV file", run_eval)
    s.add_argument("--input", required=True, metavar="P.csv", help="rows X_u (m), v_prev (m/s), X_ref (m)")
    s.add_argument("--output", required=True, metavar="U.csv",
                   help="one first move u0 (m/s^2) a row, nan if infeasible")
    s.add_argument("--online", action="store_true", help="solve the QP (daqp) instead of the explicit law")
    s = cmd("verify", "explicit vs online first moves at random parameters", run_verify)
    s.add_argument("--samples", type=_int_at_least(1), default=100000,
                   help="random parameters compared (default 100000)")
    s.add_argument("--seed", type=declared_option("--seed", SEED), default=0,
                   help="seed of the random parameters (default 0)")
    s.add_argument("--json", action="store_true", help="print JSON: max_abs_error, uncovered_feasible, ...")
    s = cmd("export-qp", "write the QP matrices (H, F, A, b, S, theta box) as JSON", run_export_qp)
    s.add_argument("--out", required=True, metavar="F.json", help="the JSON file to write")
    s = cmd("export-c", "write a C99 header and source evaluating the law", run_export_c)
    s.add_argument("--out", required=True, metavar="DIR", help="folder for <prefix>.h and <prefix>.c")
    s = cmd("plot", "critical regions on the slice X_ref = const (Fig. 8)", run_plot)
    s.add_argument("--out", required=True, metavar="F.png", help="the PNG figure to write")
    s.add_argument("--reference", type=float, default=0.0, help="X_ref of the slice (m), default 0")
    s.add_argument("--window", type=float, default=None,
                   help="half-width of the X_u range around X_ref (m), default the whole travel")


def _formulation(args):
    from ..position.formulation import axis_formulation

    return axis_formulation(params_from_args(args), args.axis)


def run_build(args) -> int:
    from ..position.empc import build_law, law_file

    formulation = _formulation(args)
    law = interruptible(lambda stop: build_law(formulation, progress=region_progress(f"empc build {args.axis}",
                                                                                      stop=stop)))
    explicit_path = law_file(formulation)
    law.save(explicit_path)
    out = {"axis": args.axis, "n_regions": law.n_regions, "build_s": law.meta["build_s"],
           "tree_depth": law.tree_depth, "solve_s": law.meta["solve_s"], "n_qp": law.meta["n_qp"],
           "unresolved_facets": law.meta["unresolved_facets"], "key": formulation.key, "file": str(explicit_path)}
    print_summary(out, args.json)
    return 0


def run_eval(args) -> int:
    import numpy as np

    from ..fileio import atomic_write_text, read_csv_table
    from ..position.empc import explicit_law

    formulation = _formulation(args)
    output = output_file(args.output, "--output")
    thetas, _ = read_csv_table(args.input, "--input", ("X_u", "v_prev", "X_ref"), header_required=False)
    if args.online:
        from ..mpqp.problem import QPSolver

        qp = QPSolver(formulation.problem)
        sols = [qp.solve(t) for t in thetas]
        u = np.array([np.nan if s is None else s[0][0] for s in sols])
    else:
        u, _ = explicit_law(formulation).evaluate_many(thetas)
    lines = ["u0_mps2\n", *("nan\n" if np.isnan(x) else f"{x:.17g}\n" for x in u)]
    atomic_write_text(output, "".join(lines))
    return 0


def run_verify(args) -> int:
    from ..position.empc import explicit_law, verify_law

    check_budget(f"empc verify: {args.samples} samples", args.samples * QP_SOLVE_STEPS, args.samples * VERIFY_BYTES)
    formulation = _formulation(args)
    out = {"axis": args.axis, **verify_law(formulation, explicit_law(formulation), args.samples, args.seed)}
    print_summary(out, args.json)
    return 0


def run_export_qp(args) -> int:
    formulation = _formulation(args)
    formulation.problem.save(output_file(args.out), {k: v for k, v in formulation.export_dict().items()
                                        if k in ("description", "options", "riccati")})
    return 0


def run_export_c(args) -> int:
    from ..mpqp.cexport import export_c
    from ..position.empc import explicit_law

    formulation = _formulation(args)
    prefix = f"lgcf_empc_{args.axis}"
    folder = output_dir(args.out, files=(f"{prefix}.h", f"{prefix}.c"))
    header, source = export_c(explicit_law(formulation), folder, prefix)
    print(header)
    print(source)
    return 0


def run_plot(args) -> int:
    from ..mpqp.plot import plot_slice
    from ..position.empc import explicit_law

    formulation = _formulation(args)
    out = output_file(args.out)
    p = formulation.problem
    lo, hi = p.theta_min[:2].copy(), p.theta_max[:2].copy()
    if args.window is not None:
        if not args.window > 0:
            raise LgcfError(f"--window = {args.window}: must be a number > 0 (m)")
        lo[0], hi[0] = max(lo[0], args.reference - args.window), min(hi[0], args.reference + args.window)
    if not p.theta_min[2] <= args.reference <= p.theta_max[2]:
        raise LgcfError(f"--reference = {args.reference}: must be in [{p.theta_min[2]}, {p.theta_max[2]}] m")
    n = plot_slice(explicit_law(formulation), out, {2: args.reference}, lo, hi,
                   labels=("X_u (m)", "v(k-1) (m/s)"),
                   title=f"{args.axis}: critical regions at X_ref = {args.reference:g} m")
    print(f"{n} regions on the slice -> {args.out}")
    return 0
