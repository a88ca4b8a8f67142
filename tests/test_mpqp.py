"""mpQP solver on problems that are not the paper's, checked against quadprog (an independent QP solver)."""

import json

import numpy as np
import pytest
import quadprog

from lgcf.cli import main
from lgcf.errors import LgcfError
from lgcf.mpqp import MPQP, evaluate_law, law_from_partition, locate_sequential, solve_mpqp
from lgcf.mpqp.law import DEFAULT_TOL


def quadprog_u(p: MPQP, theta):
    """Optimiser by quadprog, or None if infeasible (reference solver, not used by lgcf)."""
    try:
        return quadprog.solve_qp(p.H, -(p.F.T @ theta), -p.A.T, -(p.b + p.S @ theta), 0)[0]
    except ValueError:
        return None


def condensed_mpc(A, B, N, Q, R, umax, xmax):
    """Regulator mpQP with theta = x0: min sum x'Qx + u'Ru + x_N'Q x_N, |u| <= umax, |x_1..N| <= xmax."""
    n, m = B.shape
    Phi = [np.linalg.matrix_power(A, i) for i in range(N + 1)]
    Gam = [np.zeros((n, N * m)) for _ in range(N + 1)]
    for i in range(1, N + 1):
        for j in range(i):
            Gam[i][:, j * m:(j + 1) * m] = Phi[i - 1 - j] @ B
    H = 2 * np.kron(np.eye(N), R)
    F = np.zeros((n, N * m))
    rows, rhs, S = [], [], []
    for i in range(1, N + 1):
        H += 2 * Gam[i].T @ Q @ Gam[i]
        F += 2 * Phi[i].T @ Q @ Gam[i]
        for sign in (1, -1):
            rows.append(sign * Gam[i])
            rhs.append(np.full(n, xmax))
            S.append(-sign * Phi[i])
    for sign in (1, -1):
        rows.append(sign * np.eye(N * m))
        rhs.append(np.full(N * m, umax))
        S.append(np.zeros((N * m, n)))
    return MPQP(H, F, np.vstack(rows), np.concatenate(rhs), np.vstack(S), -np.full(n, xmax), np.full(n, xmax))


def double_integrator():
    return condensed_mpc(np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[0.5], [1.0]]), 4, np.eye(2),
                         np.array([[0.1]]), 1.0, 5.0)


def four_state(seed=3):
    rng = np.random.default_rng(seed)
    A = np.eye(4) + 0.1 * rng.standard_normal((4, 4))
    B = rng.standard_normal((4, 1))
    return condensed_mpc(A, B, 2, np.eye(4), np.array([[1.0]]), 1.0, 2.0)


def degenerate():
    """Primal degenerate (three constraints through one vertex in 2-D), duplicated and redundant rows."""
    H = np.array([[2.0, 0.3], [0.3, 1.0]])
    F = np.array([[-1.0, 0.5], [0.2, -1.0]])
    A = np.array([[1, 0], [0, 1], [1, 1], [1, 1], [1, 0], [-1, 0], [0, -1], [2, 2]], dtype=float)
    b = np.array([0.0, 0.0, 0.0, 0.0, 5.0, 1.0, 1.0, 10.0])
    S = np.array([[1, 0], [0, 1], [1, 1], [1, 1], [0, 0], [0, 0], [0, 0], [0, 0]], dtype=float)
    return MPQP(H, F, A, b, S, np.array([-2.0, -2.0]), np.array([2.0, 2.0]))


def one_parameter():
    H = np.array([[1.0, 0.2], [0.2, 2.0]])
    F = np.array([[1.0, -0.5]])
    A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    b = np.array([0.5, 0.5, 0.3, 0.2])
    S = np.array([[0.0], [0.0], [0.1], [-0.4]])
    return MPQP(H, F, A, b, S, np.array([-3.0]), np.array([3.0]))


PROBLEMS = {"double_integrator": double_integrator, "four_state": four_state, "degenerate": degenerate,
            "one_parameter": one_parameter}


@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_partition_matches_quadprog(name):
    p = PROBLEMS[name]()
    part = solve_mpqp(p)
    law = law_from_partition(part)
    rng = np.random.default_rng(11)
    thetas = rng.uniform(p.theta_min, p.theta_max, (3000, p.n_theta))
    u, region = law.evaluate_many(thetas)
    feasible = 0
    for theta, u0, r in zip(thetas, u, region, strict=True):
        ref = quadprog_u(p, theta)
        if ref is None:
            assert r < 0 or np.max(p.A @ law.z_F[r] @ theta + p.A @ law.z_g[r] - p.b - p.S @ theta) < 1e-7
            continue
        feasible += 1
        assert r >= 0, f"feasible theta {theta} left uncovered"
        assert abs(u0 - ref[0]) < 1e-8
        z = law.z_F[r] @ theta + law.z_g[r]
        assert np.max(np.abs(z - ref)) < 1e-7
    assert feasible > 100
    assert len(part.regions) > 1


def test_degenerate_problem_has_expected_structure():
    part = solve_mpqp(degenerate())
    # every region's active set is linearly independent and no two regions share an active set
    actives = [r.active for r in part.regions]
    assert len(set(actives)) == len(actives)
    for r in part.regions:
        if r.active:
            assert np.linalg.matrix_rank(degenerate().A[list(r.active)]) == len(r.active)
    # the duplicated row 3 and the redundant row 7 never appear together with their twins
    for a in actives:
        assert not ({2, 3} <= set(a))


def test_regions_are_irredundant_and_adjacency_is_symmetric():
    p = double_integrator()
    part = solve_mpqp(p)
    for i, r in enumerate(part.regions):
        assert r.radius > 0
        for j in range(len(r.g)):
            others = np.delete(np.arange(len(r.g)), j)
            # a facet row: some vertex of the region lies on it, and dropping it enlarges the region
            assert np.any(np.abs(r.vertices @ r.G[j] - r.g[j]) < 1e-7)
            assert np.all(r.vertices @ r.G[others].T <= r.g[others] + 1e-7)
        for nbrs in r.neighbors:
            for k in nbrs:
                if k >= 0:
                    assert any(i in n for n in part.regions[k].neighbors)


def test_tree_location_equals_sequential_search():
    p = four_state()
    law = law_from_partition(solve_mpqp(p))
    rng = np.random.default_rng(5)
    args = law.kernel_args()
    for theta in rng.uniform(p.theta_min, p.theta_max, (400, p.n_theta)):
        u, r = evaluate_law(theta, *args, DEFAULT_TOL)
        seq = locate_sequential(theta, law.region_start, law.region_G, law.region_g, DEFAULT_TOL)
        assert (seq < 0) == (r < 0)
        if r >= 0:
            assert abs(law.law_F[seq] @ theta + law.law_g[seq] - u) < 1e-9


def test_law_file_roundtrip(tmp_path):
    law = law_from_partition(solve_mpqp(double_integrator()))
    law.save(tmp_path / "law.npz")
    back = type(law).load(tmp_path / "law.npz")
    theta = np.array([1.0, -0.5])
    assert back.evaluate(theta) == law.evaluate(theta)
    assert back.meta["n_regions"] == law.n_regions
    (tmp_path / "bad.npz").write_bytes(b"nonsense")
    with pytest.raises(LgcfError, match="not an explicit-law file"):
        type(law).load(tmp_path / "bad.npz")


def test_problem_file_validation(tmp_path):
    p = double_integrator()
    p.save(tmp_path / "p.json")
    back = MPQP.load(tmp_path / "p.json")
    assert np.array_equal(back.H, p.H) and np.array_equal(back.S, p.S)
    data = p.to_dict()
    del data["S"]
    with pytest.raises(LgcfError, match="^S: missing key"):
        MPQP.from_dict(data)
    data = p.to_dict()
    data["H"] = [[1.0, 0.0, 0.0]]
    with pytest.raises(LgcfError, match="^H: shape"):
        MPQP.from_dict(data)
    bad = p.to_dict()
    bad["H"] = (-np.eye(len(p.H))).tolist()
    with pytest.raises(LgcfError, match="^H: must be positive definite"):
        MPQP.from_dict(bad)
    (tmp_path / "x.json").write_text("{")
    with pytest.raises(LgcfError, match="not valid JSON"):
        MPQP.load(tmp_path / "x.json")


def test_cli_mpqp_solve(tmp_path, capsys):
    double_integrator().save(tmp_path / "p.json")
    assert main(["mpqp", "solve", str(tmp_path / "p.json"), "--json", "--out", str(tmp_path / "part.npz")]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["n_regions"] == len(solve_mpqp(double_integrator()).regions)
    assert data["solve_s"] > 0
    assert (tmp_path / "part.npz").exists()
    assert main(["mpqp", "solve", str(tmp_path / "missing.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "missing.json" in err


def test_infeasible_everywhere_is_reported():
    p = MPQP(np.eye(1), np.zeros((1, 1)), np.array([[1.0], [-1.0]]), np.array([-1.0, -1.0]), np.zeros((2, 1)),
             np.array([-1.0]), np.array([1.0]))
    with pytest.raises(LgcfError, match="infeasible for every theta"):
        solve_mpqp(p)


def test_feasible_set_smaller_than_the_box():
    # z <= theta - 0.5, z >= 0: feasible for theta >= 0.5 only, z* = 0 there
    p = MPQP(np.eye(1), np.ones((1, 1)), np.array([[1.0], [-1.0]]), np.array([-0.5, 0.0]), np.array([[1.0], [0.0]]),
             np.array([-1.0]), np.array([1.0]))
    law = law_from_partition(solve_mpqp(p))
    assert law.evaluate(np.array([0.4]))[1] == -1
    u, r = law.evaluate(np.array([0.75]))
    assert r >= 0 and u == 0.0


@pytest.mark.parametrize("d", [2, 3, 4])
def test_facet_rows_match_the_svd_rank_test(d):
    """The compiled facet test equals its definition (d - 1 singular values of the vertex differences above
    tol), on polytopes with touching planes through a vertex and rows a hair off a facet."""
    from scipy.spatial import HalfspaceIntersection

    from lgcf.mpqp.geometry import facet_rows

    rng = np.random.default_rng(d)
    cube = np.r_[np.eye(d), -np.eye(d)]  # degenerate: qhull repeats its vertices, ridges hold >= d of them
    for i in range(100):
        G = cube if i == 0 else rng.standard_normal((12, d))
        G = G / np.linalg.norm(G, axis=1)[:, None]
        g = np.ones(len(G))
        V = HalfspaceIntersection(np.c_[G, -g], np.zeros(d)).intersections
        n = np.r_[1.0, 1.0, np.zeros(d - 2)] / np.sqrt(2) if i == 0 else rng.standard_normal(d)
        n /= np.linalg.norm(n)
        off = rng.uniform(0.5e-10, 4e-10)  # near the tol below: the undecided branch too
        G2 = np.r_[G, n[None], G[:1]]
        g2 = np.r_[g, np.max(V @ n), g[0] + off]
        for tol in (1e-10, 1e-9):
            want = [j for j in range(len(g2))
                    if np.count_nonzero(on := np.abs(V @ G2[j] - g2[j]) <= tol) >= d
                    and np.linalg.matrix_rank(V[on][1:] - V[on][0], tol=tol) >= d - 1]
            assert facet_rows(G2, g2, V, tol).tolist() == want
