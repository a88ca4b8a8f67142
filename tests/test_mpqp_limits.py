"""The mpQP solver's limits: a solve beyond its regions or its time stops with one line; progress is reported."""

import pytest

from lgcf.errors import LgcfError
from lgcf.mpqp.solver import solve_mpqp
from lgcf.params import FacilityParams
from lgcf.position.formulation import axis_formulation


def test_a_solve_beyond_the_region_limit_stops_with_one_line(monkeypatch):
    problem = axis_formulation(FacilityParams(), "trolley").problem
    full = len(solve_mpqp(problem).regions)
    monkeypatch.setenv("LGCF_MPQP_MAX_REGIONS", str(full // 2))
    with pytest.raises(LgcfError, match=rf"more than {full // 2} critical regions \(set LGCF_MPQP_MAX_REGIONS"):
        solve_mpqp(problem)
    monkeypatch.setenv("LGCF_MPQP_MAX_REGIONS", str(full))
    assert len(solve_mpqp(problem).regions) == full


def test_a_solve_beyond_the_time_limit_stops_with_one_line(monkeypatch):
    monkeypatch.setenv("LGCF_MPQP_MAX_SECONDS", "1e-9")
    with pytest.raises(LgcfError, match=r"stopped after 1e-09 s .* \(set LGCF_MPQP_MAX_SECONDS"):
        solve_mpqp(axis_formulation(FacilityParams(), "trolley").problem)


def test_progress_sees_every_region_in_order():
    calls = []
    partition = solve_mpqp(axis_formulation(FacilityParams(), "trolley").problem,
                           progress=lambda done, found: calls.append((done, found)))
    assert [d for d, _ in calls] == list(range(len(partition.regions)))
    assert all(d < f <= len(partition.regions) for d, f in calls)
    assert calls[-1][1] == len(partition.regions)


def test_a_bad_limit_is_one_line(monkeypatch):
    monkeypatch.setenv("LGCF_MPQP_MAX_REGIONS", "many")
    with pytest.raises(LgcfError, match="LGCF_MPQP_MAX_REGIONS = 'many': must be a number > 0"):
        solve_mpqp(axis_formulation(FacilityParams(), "trolley").problem)
