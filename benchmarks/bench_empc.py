"""Explicit MPC benchmarks (run on demand): build time, compiled and C evaluation time, each with a ratio
against a baseline measured in the same run.

    .venv/bin/python benchmarks/bench_empc.py [--samples N] [--repeats R] [--formulation literal]
    .venv/bin/python benchmarks/bench_empc.py --options   # formulation options compared (docs/empc.md)

- build: mpQP solve + tree per axis (no cache), median of R runs; ratio against PPOPT's fastest algorithm
  on the same exported QP when PPOPT imports (it needs gurobipy; otherwise "PPOPT not installed"), among
  the runs whose partition is complete and agrees with daqp on 2000 of the parameters (the winner named).
- eval: evaluate_law called from the compiled loop evaluate_many, per call, median over batches of 10000
  parameters; ratio against daqp solving the same QP (both the Python call and daqp's own C solve_time).
- C: the export-c source compiled with -O2, timed in C over the same parameters; same daqp ratios.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import daqp
import numpy as np

from lgcf.mpqp.cexport import export_c
from lgcf.mpqp.law import DEFAULT_TOL, evaluate_many
from lgcf.mpqp.problem import QPSolver
from lgcf.params import AXES, FacilityParams
from lgcf.position.empc import build_law
from lgcf.position.formulation import PAPER_LITERAL, axis_formulation, paper_literal


def compiled_eval_s(law, thetas, batch=10_000):
    """Per-call seconds of evaluate_law inside the compiled loop evaluate_many: median over batches."""
    args = law.kernel_args()
    batch = min(batch, len(thetas))
    evaluate_many(thetas[:batch], *args, DEFAULT_TOL)  # compile / load from cache
    times = []
    for i in range(0, len(thetas) - batch + 1, batch):
        chunk = np.ascontiguousarray(thetas[i:i + batch])
        t0 = time.perf_counter()
        evaluate_many(chunk, *args, DEFAULT_TOL)
        times.append((time.perf_counter() - t0) / batch)
    return statistics.median(times)


def daqp_s(problem, thetas):
    """(median Python call time, median daqp C solve_time) per QP, s."""
    blower = np.full(problem.A.shape[0], -1e30)
    calls, inner = [], []
    for theta in thetas:
        f = problem.F.T @ theta
        bu = problem.b + problem.S @ theta
        t0 = time.perf_counter()
        _, _, flag, info = daqp.solve(problem.H, f, problem.A, bu, blower, primal_tol=1e-12, dual_tol=1e-12)
        calls.append(time.perf_counter() - t0)
        inner.append(info["solve_time"])
    return statistics.median(calls), statistics.median(inner)


C_DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "lgcf_empc_AXIS.h"
int main(void) {
    int n; if (scanf("%d", &n) != 1) return 1;
    double *t = malloc(sizeof(double) * 3 * n), acc = 0.0, best = 1e30;
    for (int i = 0; i < 3 * n; ++i) if (scanf("%lf", &t[i]) != 1) return 1;
    for (int rep = 0; rep < 20; ++rep) {
        struct timespec a, b; clock_gettime(CLOCK_MONOTONIC, &a);
        for (int i = 0; i < n; ++i) { double u; if (lgcf_empc_AXIS_eval(&t[3 * i], &u) >= 0) acc += u; }
        clock_gettime(CLOCK_MONOTONIC, &b);
        double s = (b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec);
        if (s < best) best = s;
    }
    printf("%.9e %g\n", best / n, acc);
    return 0;
}
"""


def c_eval_s(law, axis, thetas):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        export_c(law, tmp, f"lgcf_empc_{axis}")
        (Path(tmp) / "bench.c").write_text(C_DRIVER.replace("AXIS", axis))
        exe = Path(tmp) / "bench"
        subprocess.run([cc, "-std=c99", "-O2", "-o", str(exe), str(Path(tmp) / "bench.c"),
                        str(Path(tmp) / f"lgcf_empc_{axis}.c"), "-lm"], check=True)
        text = f"{len(thetas)}\n" + "\n".join(" ".join(f"{x:.17g}" for x in t) for t in thetas)
        out = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True).stdout
        return float(out.split()[0])


def ppopt_build_s(problem, repeats, thetas):
    """(median s, algorithm name) of the fastest PPOPT algorithm whose partition is complete and checked on
    the same mpQP, (None, None) if none is, or None without PPOPT. A run counts only if, at every parameter of
    ``thetas``, its law answers where daqp finds the QP feasible, answers nothing where it is infeasible, and
    agrees with daqp's optimiser (:func:`ppopt_check`): a failed run (no regions, or a part of the feasible
    set missed) is reported but not timed against."""
    try:
        from ppopt.mp_solvers.solve_mpqp import mpqp_algorithm, solve_mpqp
        from ppopt.mpqp_program import MPQP_Program
    except ImportError:
        return None
    d = problem.n_theta
    A_t = np.r_[np.eye(d), -np.eye(d)]
    b_t = np.r_[problem.theta_max, -problem.theta_min].reshape(-1, 1)
    # PPOPT: min 1/2 x'Qx + theta'H'x + c'x s.t. A x <= b + F theta, A_t theta <= b_t
    prog = MPQP_Program(problem.A, problem.b.reshape(-1, 1), np.zeros((problem.n_z, 1)), problem.F.T, problem.H,
                        A_t, b_t, problem.S)
    best, winner = None, None
    for algo in (mpqp_algorithm.combinatorial, mpqp_algorithm.graph, mpqp_algorithm.geometric):
        runs = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            sol = solve_mpqp(prog, algo)
            runs.append(time.perf_counter() - t0)
        dt = statistics.median(runs)
        check = ppopt_check(sol, problem, thetas)
        print(f"    PPOPT {algo.name}: {len(sol.critical_regions)} regions, {dt:.3f} s (median of {repeats}); "
              f"{check['feasible']} feasible of {len(thetas)} checked: {check['uncovered']} uncovered, "
              f"{check['spurious']} answered where infeasible, max error {check['max_error']:.1e} -> "
              + ("complete" if check["complete"] else "incomplete, not timed against"))
        if check["complete"] and (best is None or dt < best):
            best, winner = dt, algo.name
    return best, winner


def ppopt_check(sol, problem, thetas, tol: float = 1e-6) -> dict:
    """PPOPT's solution against daqp at ``thetas``: counts of feasible, uncovered and spurious parameters, the
    largest optimiser error (relative to 1 + |z|), and ``complete`` when none is uncovered or spurious and the
    error is within ``tol``."""
    qp = QPSolver(problem)
    feasible = uncovered = spurious = 0
    err = 0.0
    for theta in thetas:
        ref = qp.solve(theta)
        x = sol.evaluate(theta.reshape(-1, 1))
        if ref is None:
            spurious += x is not None
            continue
        feasible += 1
        if x is None:
            uncovered += 1
            continue
        z = ref[0]
        err = max(err, float(np.max(np.abs(np.ravel(x) - z) / (1.0 + np.abs(z)))))
    return {"feasible": feasible, "uncovered": uncovered, "spurious": spurious, "max_error": err,
            "complete": feasible > 0 and uncovered == 0 and spurious == 0 and err <= tol}


OPTION_SETS = {
    "default (lqr tail, soft x1..xNc, free tail)": {},
    "lqr tail, soft limits on the tail states too": {"tail_state_limits": "soft"},
    "lqr tail, soft tail states and tail moves": {"tail_state_limits": "soft", "tail_input_limits": "soft"},
    "paper literal: Eq. 20 with Q alone, lqr tail, every limit hard": PAPER_LITERAL,
    "every limit hard, Riccati of the stage weight": {"state_limits": "hard", "tail_state_limits": "hard",
                                                      "tail_input_limits": "hard"},
    "move blocking, soft state limits": {"tail": "block", "tail_state_limits": "soft"},
    "move blocking, hard state limits": {"tail": "block", "state_limits": "hard", "tail_state_limits": "hard"},
}


def compare_options(samples: int, seed: int) -> None:
    """Region count, build time, infeasible fraction and path 1-4 max error (empc) per formulation option."""
    from lgcf.errors import LgcfError
    from lgcf.params import with_values
    from lgcf.position.empc import verify_law
    from lgcf.sim.api import simulate

    for label, opts in OPTION_SETS.items():
        params = with_values(FacilityParams(), {f"position_loop.{a}.mpc.{k}": v for a in AXES for k, v in opts.items()})
        cells = []
        for axis in AXES:
            form = axis_formulation(params, axis)
            law = build_law(form)
            ver = verify_law(form, law, samples, seed)
            cells.append(f"{axis} {law.n_regions} regions, {law.meta['build_s']:.2f} s, "
                         f"unresolved {law.meta['unresolved_facets']}, infeasible "
                         f"{ver['infeasible_fraction']:.3f}, err {ver['max_abs_error']:.1e}")
        errors = []
        for path in (1, 2, 3, 4):
            try:
                m = simulate(path, "empc", params=params).metrics
                errors.append(f"{m['max_error_m']:.3f}" + ("" if m["constraint_violations"] == 0 else "(viol)"))
            except LgcfError:
                errors.append("infeasible")
        print(f"{label}: " + "; ".join(cells) + "; path 1-4 max error (m): " + ", ".join(errors))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--options", action="store_true", help="compare the formulation options instead")
    ap.add_argument("--formulation", choices=("default", "literal"), default="default",
                    help="time the default or the paper-literal formulation (Eq. 20 with Q alone, every limit hard)")
    args = ap.parse_args()
    if args.options:
        compare_options(min(args.samples, 20_000), args.seed)
        return 0
    params = FacilityParams()
    if args.formulation == "literal":
        params = paper_literal(params)
    for axis in AXES:
        form = axis_formulation(params, axis)
        p = form.problem
        builds = [build_law(form) for _ in range(args.repeats)]
        build = statistics.median(b.meta["build_s"] for b in builds)
        solve = statistics.median(b.meta["solve_s"] for b in builds)
        law = builds[0]
        print(f"[{axis}] regions {law.n_regions}, tree depth {law.tree_depth}, build {build:.3f} s, of which "
              f"mpQP solve {solve:.3f} s (medians of {args.repeats}; target crane <= 2 s default, <= 10 s literal), "
              f"unresolved facets {law.meta['unresolved_facets']}")
        rng = np.random.default_rng(args.seed)
        thetas = rng.uniform(p.theta_min, p.theta_max, (args.samples, 3))
        half = args.samples // 2
        thetas[half:, 2] = np.clip(thetas[half:, 0] + rng.normal(0, 0.05, args.samples - half), p.theta_min[2],
                                   p.theta_max[2])
        ppopt = ppopt_build_s(p, args.repeats, thetas[:: max(1, args.samples // 2000)])
        if ppopt is None:
            print(f"[{axis}] PPOPT not installed, ratio skipped")
        elif ppopt[0] is None:
            print(f"[{axis}] no PPOPT algorithm gave a complete partition, ratio skipped")
        else:
            print(f"[{axis}] PPOPT fastest complete run: {ppopt[1]} {ppopt[0]:.3f} s -> lgcf solve "
                  f"{ppopt[0] / solve:.1f}x, build incl. tree {ppopt[0] / build:.1f}x faster (target >= 10x)")
        ev = compiled_eval_s(law, thetas)
        call, inner = daqp_s(p, thetas[: min(20_000, args.samples)])
        print(f"[{axis}] compiled eval {ev * 1e9:.0f} ns/call (median of 10000-call batches; target <= 1 us)")
        print(f"[{axis}] daqp online {call * 1e6:.2f} us/call from Python, {inner * 1e6:.2f} us C solve_time "
              f"-> explicit {call / ev:.0f}x / {inner / ev:.0f}x faster (target >= 20x)")
        c = c_eval_s(law, axis, thetas)
        if c is None:
            print(f"[{axis}] no C compiler, C timing skipped")
        else:
            print(f"[{axis}] C export {c * 1e9:.0f} ns/call (best of 20 passes) -> {call / c:.0f}x / "
                  f"{inner / c:.0f}x faster than daqp")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
