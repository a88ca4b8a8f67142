"""Explicit MPC against online MPC (daqp) and quadprog; cache, C export, CLI, closed loop."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import quadprog

from lgcf.cli import main
from lgcf.errors import LgcfError
from lgcf.params import FacilityParams, with_values
from lgcf.position.empc import ExplicitMPC, explicit_law, verify_law
from lgcf.position.formulation import axis_formulation, paper_literal
from lgcf.position.model import lag_step
from lgcf.position.mpc import OnlineMPC
from lgcf.position.registry import controllers_with, make_controller


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LGCF_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


@pytest.mark.slow
@pytest.mark.parametrize("axis", ["crane", "trolley"])
def test_explicit_equals_online_on_1e5_parameters(axis):
    form = axis_formulation(FacilityParams(), axis)
    out = verify_law(form, explicit_law(form), 100_000, seed=1)
    assert out["uncovered_feasible"] == 0
    assert out["max_abs_error"] < 1e-8
    assert out["infeasible_fraction"] == 0.0  # the default formulation is feasible on the whole box


def test_hard_variant_reports_infeasible_parameters():
    params = with_values(FacilityParams(), {"position_loop.trolley.mpc.state_limits": "hard"})
    form = axis_formulation(params, "trolley")
    out = verify_law(form, explicit_law(form), 20_000, seed=2)
    assert out["infeasible_fraction"] > 0.01
    assert out["uncovered_feasible"] == 0 and out["answered_infeasible"] == 0
    assert out["max_abs_error"] < 1e-8


def literal_params():
    return paper_literal(FacilityParams())


@pytest.mark.parametrize("axis", ["crane", "trolley"])
def test_paper_literal_law_is_complete(axis):
    """Eq. 19-20 as printed (every limit hard over Np): near a travel end at rest the hard position limits of
    all predicted states are nearly parallel; the partition must still have no unresolved facet and leave
    no feasible parameter uncovered."""
    form = axis_formulation(literal_params(), axis)
    law = explicit_law(form)
    assert law.meta["unresolved_facets"] == 0
    out = verify_law(form, law, 20_000, seed=3)
    assert out["uncovered_feasible"] == 0 and out["answered_infeasible"] == 0
    assert out["max_abs_error"] < 1e-8
    assert 0.01 < out["infeasible_fraction"] < 0.2
    # at the travel end at rest, where the nearly parallel rows meet; quadprog as a second reference
    p = form.problem
    travel = p.theta_max[0] - form.options["theta_margin_m"]
    rng = np.random.default_rng(4)
    thetas = np.c_[travel + rng.normal(0, 1e-4, 2000), rng.normal(0, 0.02, 2000), travel + rng.normal(0, 0.05, 2000)]
    u_law, region = law.evaluate_many(thetas)
    n_feasible = 0
    for theta, u, r in zip(thetas, u_law, region, strict=True):
        try:
            ref = quadprog.solve_qp(p.H, -(p.F.T @ theta), -p.A.T, -(p.b + p.S @ theta), 0)[0][0]
        except ValueError:  # infeasible
            assert r < 0, theta
            continue
        n_feasible += 1
        assert r >= 0 and abs(ref - u) < 1e-8, theta
    assert n_feasible > 500


LAW_FINGERPRINT = """
import json
import threadpoolctl
from lgcf.params import FacilityParams
from lgcf.position.empc import build_law
from lgcf.position.formulation import axis_formulation, paper_literal
from lgcf.position.preview import preview_formulation
from lgcf.mpqp.solver import solve_mpqp
out = {"blas": [i.get("architecture") for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"]}
build = {"default": lambda a: axis_formulation(FacilityParams(), a), "preview": lambda a: preview_formulation(FacilityParams(), a),
         "literal": lambda a: axis_formulation(paper_literal(FacilityParams()), a)}
for kind, formulation in build.items():
    for axis in ("crane", "trolley"):
        part = solve_mpqp(formulation(axis).problem)
        out[kind + "-" + axis] = {"unresolved_facets": part.stats["unresolved_facets"],
                                  "regions": sorted([list(r.active), r.radius] for r in part.regions)}
print(json.dumps(out))
"""


def blas_kernels_this_cpu_runs() -> list:
    """OPENBLAS_CORETYPE settings whose instructions this CPU has (from /proc/cpuinfo's flags)."""
    with open("/proc/cpuinfo") as fh:
        flags = set(next((line.split(":", 1)[1].split() for line in fh if line.startswith(("flags", "Features"))), []))
    wanted = {"Haswell": {"avx2", "fma"}, "Sandybridge": {"avx"}, "Prescott": {"pni"}, "ARMV8": {"asimd"}}
    return [name for name, need in wanted.items() if need <= flags]


@pytest.mark.slow
def test_every_shipped_law_is_the_same_under_every_blas_kernel(tmp_path):
    """The partition (each region's active set and Chebyshev radius) of every shipped law, default, preview and
    literal, is the same under the machine's own BLAS choice and under each OPENBLAS_CORETYPE this CPU runs, with
    no unresolved facet: the region rows are exact (lgcf.mpqp.exact), so the kernels' rounding of the QP data
    (last bits) cannot steer it."""
    settings = [None, *blas_kernels_this_cpu_runs()]
    assert len(settings) >= 2
    runs = {}
    for setting in settings:
        env = {**os.environ, "LGCF_CACHE_DIR": str(tmp_path / f"cache-{setting}")}
        if setting is not None:
            env["OPENBLAS_CORETYPE"] = setting
        done = subprocess.run([sys.executable, "-c", LAW_FINGERPRINT], env=env, capture_output=True, text=True,
                              timeout=300, check=True)
        runs[setting] = json.loads(done.stdout)
    forced = [runs[s]["blas"][0] for s in settings[1:]]
    assert len(set(forced)) == len(forced), forced  # each setting did select other kernels
    reference = runs[None]
    for setting, run in runs.items():
        for name in reference:
            if name != "blas":
                assert run[name]["unresolved_facets"] == 0, (setting, name)
                ours, theirs = run[name]["regions"], reference[name]["regions"]
                assert [r[0] for r in ours] == [r[0] for r in theirs], (setting, name)  # the same active sets
                assert np.allclose([r[1] for r in ours], [r[1] for r in theirs], rtol=1e-6), (setting, name)


def test_paper_literal_law_outside_its_feasible_set_takes_the_safe_law():
    p = literal_params()
    ctrl = make_controller("empc", p, "trolley")
    a, Ts = p.trolley.accel_limit_mps2, p.position_loop.Ts
    assert ctrl.step(9.99, 3.0, 9.99) == pytest.approx(3.0 - a * Ts)  # x_1 beyond the travel end, whatever u
    assert ctrl.last_region == -1 and ctrl.outside_feasible() == (1, 0)


def test_explicit_law_matches_quadprog():
    form = axis_formulation(FacilityParams(), "crane")
    p, law = form.problem, explicit_law(form)
    # rescale the slack (weight 1e9) to unit weight so that quadprog is well conditioned; u0 is unchanged
    D = np.diag(1.0 / np.sqrt(np.diag(p.H)))
    H, F, A = D @ p.H @ D, p.F @ D, p.A @ D
    rng = np.random.default_rng(9)
    for theta in rng.uniform(p.theta_min, p.theta_max, (500, 3)):
        theta[2] = theta[0] + rng.normal(0, 0.02)
        ref = D @ quadprog.solve_qp(H, -(F.T @ theta), -A.T, -(p.b + p.S @ theta), 0)[0]
        u, r = law.evaluate(theta)
        assert r >= 0 and abs(u - ref[0]) < 1e-7


def test_cache_reuses_build(cache):
    form = axis_formulation(FacilityParams(), "trolley")
    first = explicit_law(form)
    assert not first.meta["cached"] and len(list(cache.glob("empc-*.npz"))) == 1
    second = explicit_law(form)
    assert second.meta["cached"]
    assert np.array_equal(first.region_G, second.region_G)
    other = axis_formulation(with_values(FacilityParams(), {"position_loop.trolley.mpc.r_input": 0.1}), "trolley")
    explicit_law(other)
    assert len(list(cache.glob("empc-*.npz"))) == 2
    (next(cache.glob("empc-*.npz"))).write_bytes(b"broken")  # a damaged entry is rebuilt, not trusted
    assert explicit_law(form).n_regions == first.n_regions


def test_cli_build_writes_the_file_the_cache_reads(cache, capsys, monkeypatch):
    """The file name carries the solver version, whatever it is: a new version is a new cache entry."""
    import lgcf.position.empc as empc

    monkeypatch.setattr(empc, "SOLVER_VERSION", 99)
    assert main(["empc", "build", "--axis", "trolley", "--json"]) == 0
    written = json.loads(capsys.readouterr().out)["file"]
    assert written == str(cache / f"empc-{axis_formulation(FacilityParams(), 'trolley').key}-s99.npz")
    assert explicit_law(axis_formulation(FacilityParams(), "trolley")).meta["cached"]


def test_outside_the_feasible_set_the_safe_law_brakes_and_counts():
    p = FacilityParams()
    ctrl = make_controller("empc", p, "trolley")
    a, Ts = p.trolley.accel_limit_mps2, p.position_loop.Ts
    ctrl.step(0.0, 0.0, 0.01)
    assert ctrl.last_region >= 0 and ctrl.outside_feasible() == (0, -1)
    assert ctrl.step(0.0, 10.0, 0.0) == 10.0 - a * Ts  # speed beyond the parameter box: brake at a_max
    assert ctrl.step(0.0, 10.0, 0.0) == 10.0 - a * Ts
    assert ctrl.last_region == -1 and ctrl.outside_feasible() == (2, 1)
    with pytest.raises(LgcfError, match="outside the feasible set"):
        ctrl.first_move(0.0, 10.0, 0.0)
    u, r = ctrl.law.evaluate(np.array([0.0, 10.0, 0.0]))
    assert r == -1 and np.isnan(u)
    ctrl.reset()
    assert ctrl.outside_feasible() == (0, -1)


@pytest.mark.parametrize("name", controllers_with(explicit_law=True))
def test_a_non_finite_measurement_takes_the_safe_law(name):
    """NaN or inf in theta lies outside every region: the compiled step brakes and counts it, never NaN."""
    p = FacilityParams()
    ctrl = make_controller(name, p, "crane")
    a, Ts = p.crane.accel_limit_mps2, p.position_loop.Ts
    for k, (x, r) in enumerate([(np.nan, 0.0), (0.0, np.inf), (-np.inf, 0.0)]):
        assert ctrl.step(x, 1.0, r) == 1.0 - a * Ts
        assert ctrl.outside_feasible() == (k + 1, 0)
    for theta in ([0.0, 0.0], np.zeros(ctrl.law.n_theta + 1), np.zeros((2, ctrl.law.n_theta))):
        with pytest.raises(LgcfError, match="theta has shape"):
            ctrl.law.evaluate(theta)
    with pytest.raises(LgcfError, match="theta has shape"):
        ctrl.law.evaluate_many(np.zeros((3, ctrl.law.n_theta - 1)))


@pytest.mark.parametrize("axis", ["crane", "trolley"])
def test_closed_loop_trajectories_identical(axis):
    """Own kinematic loop (ideal speed loop) on a 1 m/s ramp to 0.5 m with a small wobble: online == explicit.

    (Moves of metres overshoot by about as much: the 10 ms of free moves and the unconstrained LQR tail
    do not see the braking distance; see docs/empc.md.)"""
    params = FacilityParams()
    Ts = params.position_loop.Ts
    runs = {}
    for name in ("mpc", "empc"):
        ctrl = make_controller(name, params, axis)
        assert isinstance(ctrl, OnlineMPC if name == "mpc" else ExplicitMPC)
        x, v, xs = -0.5, 0.0, []
        for k in range(2000):
            t = k * Ts
            ref = min(1.0 * t, 0.5) - 0.5 + 0.01 * np.sin(40 * t) * (t < 4.0)
            v_cmd = ctrl.step(x, v, ref)
            x, v = lag_step(x, v, v_cmd, Ts, 0.0)
            xs.append(x)
            assert abs(v) <= params.axis(axis).speed_limit_mps + 1e-12
        runs[name] = np.array(xs)
    assert np.max(np.abs(runs["mpc"] - runs["empc"])) < 1e-9
    assert abs(runs["empc"][-1]) < 1e-3


def test_simulate_path1_empc_no_worse_than_mpc_and_within_limits():
    from lgcf.sim.api import simulate

    res = {c: simulate(1, c).metrics for c in ("mpc", "empc")}
    assert res["empc"]["max_error_m"] <= res["mpc"]["max_error_m"] + 1e-9
    assert res["empc"]["constraint_violations"] == 0


def test_c_export_matches_python(tmp_path):
    """The exported C law answers as the Python law, non-finite parameters included (outside: -1, NAN)."""
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    assert cc is not None, "the C export test needs a C compiler (cc, gcc or clang) on PATH"
    form = axis_formulation(FacilityParams(), "crane")
    law = explicit_law(form)
    assert main(["empc", "export-c", "--axis", "crane", "--out", str(tmp_path / "c")]) == 0
    driver = tmp_path / "c" / "main.c"
    driver.write_text(
        '#include <stdio.h>\n#include "lgcf_empc_crane.h"\n'
        "int main(void) { double t[3], u; while (scanf(\"%lf %lf %lf\", &t[0], &t[1], &t[2]) == 3) {\n"
        '  int r = lgcf_empc_crane_eval(t, &u); printf("%d %.17g\\n", r, u); } return 0; }\n'
    )
    exe = tmp_path / "c" / "law"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Werror", "-o", str(exe), str(driver),
                    str(tmp_path / "c" / "lgcf_empc_crane.c"), "-lm"], check=True)
    p = form.problem
    rng = np.random.default_rng(12)
    thetas = rng.uniform(p.theta_min * 1.02, p.theta_max * 1.02, (10_000, 3))
    thetas[::2, 2] = thetas[::2, 0] + rng.normal(0, 0.05, 5000)
    thetas[:6] = [[np.nan, 0, 0], [0, np.nan, 0.01], [0, 0, np.inf], [-np.inf, 0, 0], [0.0, 0.0, 0.01], [0, 0, 0]]
    text = "\n".join(" ".join(f"{x:.17g}" for x in t) for t in thetas)
    out = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True).stdout.split()
    regions = np.array(out[0::2], dtype=int)
    u_c = np.array([float(x) for x in out[1::2]])
    u_py, r_py = law.evaluate_many(thetas)
    assert np.array_equal(regions, r_py)
    assert np.all(regions[:4] == -1) and np.all(regions[4:6] >= 0)
    assert np.any(regions < 0) and np.all(np.isnan(u_c[regions < 0]))
    assert np.max(np.abs(u_c[regions >= 0] - u_py[regions >= 0])) < 1e-12


def test_cli_build_eval_verify_plot(tmp_path, capsys):
    assert main(["empc", "build", "--axis", "trolley", "--json"]) == 0
    built = json.loads(capsys.readouterr().out)
    assert built["n_regions"] > 1 and built["build_s"] > 0 and built["tree_depth"] >= 1
    rows = tmp_path / "p.csv"
    rows.write_text("X_u,v_prev,X_ref\n0,0,0.05\n1,0.5,1.2\n0,9,0\n")
    for extra, name in (([], "u.csv"), (["--online"], "u_online.csv")):
        assert main(["empc", "eval", "--axis", "trolley", "--input", str(rows), "--output",
                     str(tmp_path / name), *extra]) == 0
    explicit = np.genfromtxt(tmp_path / "u.csv", skip_header=1)
    online = np.genfromtxt(tmp_path / "u_online.csv", skip_header=1)
    assert np.isnan(explicit[2])  # speed 9 m/s lies outside the law's parameter box
    assert np.max(np.abs(explicit[:2] - online[:2])) < 1e-8
    assert main(["empc", "verify", "--axis", "trolley", "--samples", "2000", "--json"]) == 0
    ver = json.loads(capsys.readouterr().out)
    assert ver["max_abs_error"] < 1e-8 and ver["uncovered_feasible"] == 0
    assert main(["empc", "plot", "--axis", "trolley", "--out", str(tmp_path / "f.png"), "--window", "0.2"]) == 0
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_errors_are_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["empc", "verify", "--axis", "crane", "--samples", "0"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "argument --samples: '0': must be an integer >= 1" in err
    bad = tmp_path / "p.csv"
    bad.write_text("1,2\n")
    assert main(["empc", "eval", "--axis", "crane", "--input", str(bad), "--output", str(tmp_path / "u.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "line 1" in err
    assert not (tmp_path / "u.csv").exists()
