"""PPOPT's mpQP test problems (tests/data/ppopt, converted from its test fixtures with the equalities kept as
equalities), each law checked against quadprog at random parameters."""

import json
from pathlib import Path

import numpy as np
import pytest
import quadprog

from lgcf.mpqp import MPQP, law_from_partition, solve_mpqp

DATA = Path(__file__).parent / "data" / "ppopt"
# region counts that PPOPT's own tests assert (tests/other_tests/test_solve_mpqp.py)
PPOPT_ASSERTS = {"qp_problem": 4}


def reference(p: MPQP, theta):
    """quadprog's optimiser at theta (equalities first, as its meq takes them), or None if infeasible."""
    eq = list(p.equality_indices)
    order = eq + [i for i in range(len(p.b)) if i not in set(eq)]
    try:
        return quadprog.solve_qp(p.H, -(p.F.T @ theta + p.c), -p.A[order].T, -(p.b + p.S @ theta)[order], len(eq))[0]
    except ValueError:
        return None


@pytest.mark.parametrize("name", sorted(f.stem for f in DATA.glob("*.json")))
def test_ppopt_problem_solves_and_agrees_with_quadprog(name):
    p = MPQP.load(DATA / f"{name}.json")
    part = solve_mpqp(p, strict=True)  # as lgcf mpqp solve does
    assert part.stats["complete"] and part.stats["refinements"] == 0
    if name in PPOPT_ASSERTS:
        assert len(part.regions) == PPOPT_ASSERTS[name]
    law = law_from_partition(part)
    rng = np.random.default_rng(5)
    thetas = rng.uniform(p.theta_min, p.theta_max, (1500, p.n_theta))
    _, region = law.evaluate_many(thetas)
    n_feasible = 0
    for theta, r in zip(thetas, region, strict=True):
        ref = reference(p, theta)
        if ref is None:
            assert r < 0, theta  # nothing spurious
            continue
        n_feasible += 1
        assert r >= 0, theta  # nothing uncovered
        z = law.z_F[r] @ theta + law.z_g[r]
        assert np.max(np.abs(z - ref)) <= 1e-9 * (1.0 + np.max(np.abs(ref))), theta
    assert n_feasible > 100


def test_data_names_their_origin():
    for f in DATA.glob("*.json"):
        assert "TAMUparametric/PPOPT" in json.loads(f.read_text())["source"]


def _factory(**changes) -> MPQP:
    data = json.loads((DATA / "qp_problem.json").read_text())
    return MPQP.from_dict({**data, **changes})


def _active_sets(p: MPQP) -> list:
    part = solve_mpqp(p)
    assert part.stats["complete"]
    return sorted(r.active for r in part.regions)


def test_parameter_scaling_gives_the_same_partition():
    """theta -> s theta (the box scaled with it), s from 1e-6 to 1e6: the same critical regions."""
    p = _factory()
    base = _active_sets(p)
    assert len(base) == 4
    for s in (1e-6, 1e-3, 1e3, 1e6):
        scaled = MPQP(p.H, p.F / s, p.A, p.b, p.S / s, p.theta_min * s, p.theta_max * s, p.c)
        assert _active_sets(scaled) == base, s


def _rescaled(p: MPQP, D, T, k: float) -> MPQP:
    """``p`` in the parameters theta' = D theta and variables z' = T z (D, T diagonal, as vectors), its cost times
    k: the same problem in other units, z'(theta') = T z(theta' / D)."""
    D, T = np.asarray(D, dtype=float), np.asarray(T, dtype=float)
    return MPQP(k * p.H / T[:, None] / T, k * p.F / D[:, None] / T, p.A / T, p.b, p.S / D, p.theta_min * D,
                p.theta_max * D, k * p.c / T, p.equality_indices)


SCALES = (1e-6, 1e-3, 1.0, 1e3, 1e6)
UNITS = {"parameters": lambda s: ([s, s], [1.0] * 4, s * s),  # theta -> s theta, the cost with it
         "each parameter": lambda s: ([s, 1.0 / s], [1.0] * 4, 1.0),  # theta_1 -> s theta_1, theta_2 -> theta_2 / s
         "variables": lambda s: ([1.0, 1.0], [s] * 4, 1.0),  # z -> s z (H / s^2: 3e14 at s = 1e-6)
         "cost": lambda s: ([1.0, 1.0], [1.0] * 4, s)}


@pytest.mark.parametrize("units", sorted(UNITS))
@pytest.mark.parametrize("box", [(0.0, 1e3), (-1e3, 1e3)])
def test_a_problem_in_other_units_gives_the_same_partition_and_law(units, box):
    """The factory problem (4 regions in its box [0, 1e3]^2, 9 in [-1e3, 1e3]^2, where the feasible set reaches
    the box's edge) in other units, each scale from 1e-6 to 1e6: a strict solve gives as many regions, complete
    and unrefined, and the law agrees with quadprog at random parameters (none uncovered, none spurious,
    optimiser to 1e-9). quadprog solves the problem in its own units (z = z'/T at theta = theta'/D): its
    absolute tolerances fail on the rescaled data (a cost times 1e6: 'constraints are inconsistent')."""
    base = _factory(theta_min=[box[0]] * 2, theta_max=[box[1]] * 2)
    rng = np.random.default_rng(4)
    thetas = rng.uniform(base.theta_min, base.theta_max, (300, 2))
    refs = [reference(base, theta) for theta in thetas]
    assert sum(r is not None for r in refs) > 100
    for s in SCALES:
        D, T, k = UNITS[units](s)
        part = solve_mpqp(_rescaled(base, D, T, k), strict=True)
        assert part.stats["complete"] and part.stats["refinements"] == 0, s
        assert len(part.regions) == (4 if box[0] == 0.0 else 9), s
        law = law_from_partition(part)
        _, region = law.evaluate_many(thetas * D)
        for theta, ref, r in zip(thetas * D, refs, region, strict=True):
            assert (r >= 0) == (ref is not None), (s, theta)
            if ref is not None:
                z = (law.z_F[r] @ theta + law.z_g[r]) / T
                assert np.max(np.abs(z - ref)) <= 1e-9 * (1.0 + np.max(np.abs(ref))), (s, theta)


@pytest.mark.parametrize("units", sorted(UNITS))
def test_a_solve_in_the_given_units_is_complete_only_when_it_is(units):
    """Without ``strict`` the problem is explored in the units given, where some of the rescaled factory problems
    are lost (daqp finds feasible QPs infeasible at a cost curvature of 3e14); the completeness check solves its
    QPs in its own units, so each is refused, reported incomplete, or complete and right (quadprog)."""
    from lgcf.errors import LgcfError

    base = _factory(theta_min=[-1e3] * 2, theta_max=[1e3] * 2)
    thetas = np.random.default_rng(4).uniform(base.theta_min, base.theta_max, (300, 2))
    refs = [reference(base, theta) for theta in thetas]
    for s in (1e-6, 1e6):
        D, T, k = UNITS[units](s)
        try:
            part = solve_mpqp(_rescaled(base, D, T, k))
        except LgcfError:
            continue
        if not part.stats["complete"]:
            continue
        _, region = law_from_partition(part).evaluate_many(thetas * D)
        assert [r >= 0 for r in region] == [ref is not None for ref in refs], s


def test_a_box_wider_than_the_feasible_set_keeps_the_partition_or_refuses():
    """The factory's feasible set lies in [0, 950]^2: a box [0, w]^2 up to w = 1e12 gives the same partition."""
    base = _active_sets(_factory())
    for w in (1e3, 1e6, 1e10, 1e12):
        assert _active_sets(_factory(theta_max=[w, w])) == base, w


def _checked_against_quadprog(part, w: float) -> None:
    """No feasible parameter uncovered, none spurious, the optimiser to 1e-9, near the regions 1e3 wide around
    the origin and along the strips that run from them to the box's edge."""
    law = law_from_partition(part)
    rng = np.random.default_rng(1)
    thetas = np.r_[rng.uniform(-2000.0, 2000.0, (600, 2)), np.c_[rng.uniform(-50.0, 1000.0, 300), rng.uniform(-w, 0.0, 300)],
                   np.c_[rng.uniform(-w, 0.0, 300), rng.uniform(-50.0, 1000.0, 300)]]
    _, region = law.evaluate_many(thetas)
    for theta, r in zip(thetas, region, strict=True):
        ref = reference(part.problem, theta)
        assert (r >= 0) == (ref is not None), theta
        if ref is not None:
            assert np.max(np.abs(law.z_F[r] @ theta + law.z_g[r] - ref)) <= 1e-9 * (1.0 + np.max(np.abs(ref))), theta


def test_a_feasible_set_as_wide_as_a_wide_box_is_solved_at_every_width_or_refused():
    """A box [-w, w]^2: the feasible set is as wide as the box (feasible on the whole negative side) while its
    regions near the origin are 1e3 wide, and strips 950 wide run from them to the box's edge. A refined solve
    gives the 9 regions of w = 1e3 up to w = 1e12, checked against quadprog; beyond, where the containment
    tolerance would reach the float resolution of theta, the same partition or one reported incomplete."""
    base = _active_sets(_factory(theta_min=[-1e3, -1e3], theta_max=[1e3, 1e3]))
    assert len(base) == 9
    for w in (1e10, 1e11, 1e12):
        part = solve_mpqp(_factory(theta_min=[-w, -w], theta_max=[w, w]), strict=True)
        assert part.stats["complete"], w
        assert sorted(r.active for r in part.regions) == base, w
        _checked_against_quadprog(part, w)
    for w in (1e13, 1e14):
        part = solve_mpqp(_factory(theta_min=[-w, -w], theta_max=[w, w]), strict=True)
        assert sorted(r.active for r in part.regions) == base or not part.stats["complete"], w


@pytest.mark.parametrize("w", [1e10, 1e12, 1e14])
def test_a_strip_narrower_than_the_tolerances_is_never_reported_complete(w):
    """Without refinement the box's length scale makes the tolerances wider than the strips (at 1e12 a step of
    2e4 jumps the 950-wide strip, and 1000 parameters sampled in the box all miss it): the check beyond the
    facets found on the feasible set's boundary reports the partition incomplete."""
    part = solve_mpqp(_factory(theta_min=[-w, -w], theta_max=[w, w]))
    assert len(part.regions) < 9 and not part.stats["complete"], w


def test_the_command_line_solves_a_wide_box_and_refuses_one_beyond_the_float_resolution(tmp_path, capsys):
    from lgcf.cli import main

    data = json.loads((DATA / "qp_problem.json").read_text())
    for w, code in ((1e12, 0), (1e14, 2)):
        path = tmp_path / f"wide-{w:g}.json"
        path.write_text(json.dumps({**data, "theta_min": [-w, -w], "theta_max": [w, w]}))
        out = tmp_path / f"wide-{w:g}.npz"
        assert main(["mpqp", "solve", str(path), "--json", "--out", str(out)]) == code, w
        captured = capsys.readouterr()
        if code == 0:
            assert json.loads(captured.out)["n_regions"] == 9 and out.exists()
        else:
            assert not out.exists()
            assert captured.err.count("\n") == 1 and "the partition is incomplete" in captured.err


def test_unknown_key_is_refused():
    from lgcf.errors import LgcfError

    data = json.loads((DATA / "qp_problem.json").read_text())
    with pytest.raises(LgcfError, match="equality_index: unknown key"):
        MPQP.from_dict({**data, "equality_index": [0]})


@pytest.mark.parametrize("k", [1.0, 0.1, 3.0, 2.9e4])
def test_equalities_as_opposite_inequality_pairs_solve(k):
    """PPOPT's portfolio model with each equality written as a row and its opposite scaled by k (not exactly
    opposite after rounding): the twin that the active row determines cancels to the data's rounding, which
    must count as zero, not as a cut; the law is the equalities' law (quadprog on the equality form)."""
    data = json.loads((DATA / "portfolio_modeler.json").read_text())
    eq = MPQP.from_dict(data)
    A, b, S = (np.asarray(data[key], dtype=float) for key in ("A", "b", "S"))
    pairs = MPQP(eq.H, eq.F, np.r_[A[:2], -k * A[:2], A[2:]], np.r_[b[:2], -k * b[:2], b[2:]],
                 np.r_[S[:2], -k * S[:2], S[2:]], eq.theta_min, eq.theta_max)
    part = solve_mpqp(pairs, strict=True)
    assert part.stats["complete"] and len(part.regions) == 19  # the equalities' 17, two split where a multiplier changes sign
    law = law_from_partition(part)
    thetas = np.random.default_rng(2).uniform(eq.theta_min, eq.theta_max, (500, 1))
    z, region = law.evaluate_many(thetas)
    for theta, r in zip(thetas, region, strict=True):
        assert r >= 0, theta
        ref = reference(eq, theta)
        assert np.max(np.abs(law.z_F[r] @ theta + law.z_g[r] - ref)) <= 1e-9, theta


def test_open_bounds_are_closed_beyond_a_bounded_feasible_set(tmp_path, capsys):
    """The factory's feasible set lies in [0, 950]^2: with theta_max open (null in the file) the box is closed a
    quarter of the set's side beyond it, and the law covers the whole feasible set: as many regions as in PPOPT's
    box, none uncovered or spurious against quadprog up to 3x beyond it, the optimiser to 1e-9."""
    from lgcf.cli import main

    data = json.loads((DATA / "qp_problem.json").read_text())
    path, out = tmp_path / "open.json", tmp_path / "law.npz"
    path.write_text(json.dumps({**data, "theta_max": [None, None]}))
    p = MPQP.load(path)
    assert p.open_bounds == ["theta_max[0]", "theta_max[1]"] and MPQP.from_dict(p.to_dict()).open_bounds == p.open_bounds
    part = solve_mpqp(p, strict=True)
    assert part.stats["complete"] and len(part.regions) == 4
    closed = part.stats["closed_bounds"]
    assert sorted(closed) == ["theta_max[0]", "theta_max[1]"] and all(950.0 < x < 1e4 for x in closed.values())
    law = law_from_partition(part)
    thetas = np.random.default_rng(6).uniform(0.0, 3000.0, (1000, 2))
    _, region = law.evaluate_many(thetas)
    for theta, r in zip(thetas, region, strict=True):
        ref = reference(p, theta)
        assert (r >= 0) == (ref is not None), theta
        if ref is not None:
            assert np.max(np.abs(law.z_F[r] @ theta + law.z_g[r] - ref)) <= 1e-9 * (1.0 + np.max(np.abs(ref))), theta
    assert main(["mpqp", "solve", str(path), "--json", "--out", str(out)]) == 0 and out.exists()
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_regions"] == 4 and summary["closed_bounds"] == closed


@pytest.mark.parametrize("bounds", [([None, 0.0], [1e3, 1e3]), ([None, None], [None, None])])
def test_an_unbounded_feasible_set_is_refused_in_one_line_naming_the_bound(bounds, tmp_path, capsys):
    """The factory's QP is feasible for every theta_1 <= 0: with theta_min[0] open the feasible set is unbounded,
    which is refused naming the bound and what to give."""
    from lgcf.cli import main

    data = json.loads((DATA / "qp_problem.json").read_text())
    path, out = tmp_path / "unbounded.json", tmp_path / "law.npz"
    path.write_text(json.dumps({**data, "theta_min": bounds[0], "theta_max": bounds[1]}))
    assert main(["mpqp", "solve", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("lgcf: error: theta_min[0]: null (unbounded), but the feasible "
                                                   "parameter set is unbounded below along theta[0]")
    assert err.rstrip().endswith("give a finite theta_min[0]")
    assert not out.exists()


def test_a_bound_may_be_open_only_outwards():
    from lgcf.errors import LgcfError

    p = _factory()
    with pytest.raises(LgcfError, match=r"theta_min: every entry must be a finite number or -inf \(unbounded\)"):
        MPQP(p.H, p.F, p.A, p.b, p.S, [np.inf, 0.0], p.theta_max, p.c)
    with pytest.raises(LgcfError, match="b: every entry must be a finite number$"):
        MPQP(p.H, p.F, p.A, np.r_[np.inf, p.b[1:]], p.S, p.theta_min, p.theta_max, p.c)


def test_the_exploration_shows_the_completeness_check_its_boundary_facets_and_samples():
    """Explorer's view for the completeness check, against quadprog on the factory problem: just beyond each
    facet it reports on the feasible set's boundary the QP is infeasible, just beyond every other facet explored
    (not the box's) it is feasible; every facet has a neighbour; its samples lie in the box around the feasible
    set ([0, 950]^2) and its feasibility is quadprog's."""
    from lgcf.mpqp.explorer import Explorer
    from lgcf.mpqp.partition import ROW_BOX

    p = _factory()
    ex = Explorer(p, 1e-9, 1e-8, 0)
    ex.run()
    boundary = {(id(R), j) for R, j in ex.boundary_facets()}
    assert boundary and ex.facets_without_neighbor() == 0
    for R in ex.regions:
        for j in range(len(R.g)):
            if R.origin[j, 0] == ROW_BOX:
                continue
            on = R.vertices[np.abs(R.vertices @ R.G[j] - R.g[j]) <= 1e-7]
            beyond = on.mean(axis=0) + 1e-3 * R.G[j]
            assert (reference(p, beyond) is None) == ((id(R), j) in boundary), (R.active, j)
    thetas = ex.sample(300)
    assert np.all(thetas >= -1e-6) and np.all(thetas <= 950.0 + 1e-6)
    assert [ex.feasible(t) for t in thetas] == [reference(p, t) is not None for t in thetas]
