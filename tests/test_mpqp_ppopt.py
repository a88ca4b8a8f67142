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
    part = solve_mpqp(p)
    assert part.stats["unresolved_facets"] == 0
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


def test_a_box_wider_than_the_feasible_set_keeps_the_partition_or_refuses():
    """The factory's feasible set lies in [0, 950]^2: a box [0, w]^2 up to w = 1e12 gives the same partition;
    a box [-w, w]^2 (feasible on the whole negative side) gives it too or a refusal, never an incomplete law
    reported complete."""
    base = _active_sets(_factory())
    for w in (1e3, 1e6, 1e10, 1e12):
        assert _active_sets(_factory(theta_max=[w, w])) == base, w
    for w in (1e3, 1e10):
        part = solve_mpqp(_factory(theta_min=[-w, -w], theta_max=[w, w]))
        law = law_from_partition(part)
        thetas = np.random.default_rng(1).uniform(-1000.0, 1000.0, (400, 2))
        covered = all(law.evaluate(t)[1] >= 0 for t in thetas if reference(part.problem, t) is not None)
        assert covered or not part.stats["complete"], w


def test_unknown_key_is_refused():
    from lgcf.errors import LgcfError

    data = json.loads((DATA / "qp_problem.json").read_text())
    with pytest.raises(LgcfError, match="equality_index: unknown key"):
        MPQP.from_dict({**data, "equality_index": [0]})
