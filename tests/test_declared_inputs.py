"""Inputs declared with lgcf.fields beyond the parameters: ``lgcf drive``'s options, the worker counts and the
design spec's fields. A bad value of each is refused by the one checker with one line naming the field and
its allowed range, before any work and with nothing written (docs/limits.md, "Options and studies")."""

import pytest

from lgcf.cli import main
from lgcf.cli.drive import DriveOptions
from lgcf.errors import LgcfError
from lgcf.fields import check, declared, num, within
from lgcf.studies.design import run_design, spec_from_dict, with_search
from lgcf.studies.design.spec import REQUIREMENTS
from lgcf.studies.reproduce import reproduce
from lgcf.studies.sweep import SweepScenario, run_sweep
from lgcf.studies.workers import check_workers


def refused(capsys, argv, out, message):
    """``argv`` ends with status 2, one error line holding ``message`` and nothing in ``out``."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("lgcf: error: ") and err.count("\n") == 1, err
    assert message in err, err
    assert not out.exists()


DRIVE_CASES = [
    ("--duration", "0", "--duration = 0.0: out of range, must be a number in (0, 3600] s"),
    ("--duration", "3601", "--duration = 3601.0: out of range, must be a number in (0, 3600] s"),
    ("--load-torque", "-20000", "--load-torque = -20000.0: out of range, must be a number in [-10000, 10000] N m"),
    ("--load-torque", "inf", "--load-torque = inf: not finite, must be a number in [-10000, 10000] N m"),
    ("--window", "-0.5", "--window = -0.5: out of range, must be a number in (0, 3600] s"),
    ("--window", "nan", "--window = nan: not finite, must be a number in (0, 3600] s"),
]


@pytest.mark.parametrize("flag, value, message", DRIVE_CASES)
def test_drive_options_out_of_range(capsys, tmp_path, flag, value, message):
    out = tmp_path / "o"
    refused(capsys, ["drive", "--duration", "0.01", flag, value, "--out", out], out, message)


def test_every_declared_drive_option_has_a_case():
    assert {flag for flag, _, _ in DRIVE_CASES} == {"--" + n.replace("_", "-") for n in declared(DriveOptions)}


def test_drive_load_beyond_the_motors_hold_names_the_narrowed_range(capsys, tmp_path):
    out = tmp_path / "o"
    refused(capsys, ["drive", "--duration", "0.01", "--load-torque", "-130", "--out", out], out,
            "--load-torque = -130.0: out of range, must be a number in [-127.3, 127.3] N m (the most a crane motor "
            "holds at its drive's current limit; a larger load overruns the axis)")


@pytest.mark.parametrize("command", [["reproduce"], ["sweep", "s.toml"], ["design", "d.toml"]])
@pytest.mark.parametrize("value, message", [
    ("0", "--workers = 0: out of range, must be an integer in [1, 1024]"),
    ("1025", "--workers = 1025: out of range, must be an integer in [1, 1024]"),
    ("2.5", "--workers = 2.5: must be an integer in [1, 1024]"),
    ("two", "--workers = 'two': wrong type, must be an integer in [1, 1024]"),
])
def test_workers_option_out_of_range(capsys, tmp_path, command, value, message):
    out = tmp_path / "o"
    refused(capsys, [*command, "--workers", value, "--out", out], out, message)


def test_library_worker_counts_share_the_declaration(tmp_path):
    spec = spec_from_dict({"paths": ["3"], "requirements": {"max_error_m": 1.0}, "variables": {"controller": ["pi"]}})
    with pytest.raises(LgcfError, match=r"^workers = 0: out of range, must be an integer in \[1, 1024\]$"):
        run_sweep(SweepScenario(runs=1), tmp_path / "s", workers=0, progress=False)
    with pytest.raises(LgcfError, match=r"^workers = 2000: out of range, must be an integer in \[1, 1024\]$"):
        run_design(spec, tmp_path / "d", workers=2000, progress=False)
    with pytest.raises(LgcfError, match=r"^workers = 2.5: must be an integer in \[1, 1024\]$"):
        reproduce(tmp_path / "r", workers=2.5, progress=False)
    with pytest.raises(LgcfError, match=r"^workers = True: wrong type, must be an integer in \[1, 1024\]$"):
        reproduce(tmp_path / "r", workers=True, progress=False)
    assert not any(tmp_path.iterdir())
    assert check_workers(None) is None
    assert check_workers(3.0) == 3 and type(check_workers(3.0)) is int


def spec(**changes):
    """A small valid spec with ``changes`` to its top-level tables."""
    data = {"paths": ["3"], "requirements": {"max_error_m": 0.5},
            "variables": {"controller": ["pi", "lqi"], "crane.gear_ratio": [10.0]}}
    data.update(changes)
    return data


REQUIREMENT_CASES = {
    "max_error_m": (-1, "requirements.max_error_m = -1.0: out of range, must be a number in (0, inf) m"),
    "rms_error_m": (0, "requirements.rms_error_m = 0.0: out of range, must be a number in (0, inf) m"),
    "eps_h": ("small", "requirements.eps_h = 'small': wrong type, must be a number in (0, inf)"),
    "eps_v": (float("inf"), "requirements.eps_v = inf: not finite, must be a number in (0, inf)"),
    "constraint_violations": (-1, "requirements.constraint_violations = -1.0: out of range, must be a number in "
                                  "[0, inf) steps"),
    "constraint_violations_axis": (-1, "requirements.constraint_violations_axis = -1.0: out of range, must be a "
                                       "number in [0, inf) steps"),
    "thermal_load": (0.0, "requirements.thermal_load = 0.0: out of range, must be a number in (0, inf) x rated"),
    "max_skew_m": (-0.1, "requirements.max_skew_m = -0.1: out of range, must be a number in (0, inf) m"),
}


@pytest.mark.parametrize("key", sorted(REQUIREMENT_CASES))
def test_requirement_bounds(key):
    value, message = REQUIREMENT_CASES[key]
    data = spec(requirements={key: value}, fidelity="drive")
    data["variables"]["bridge.model"] = ["planar"]
    with pytest.raises(LgcfError) as exc:
        spec_from_dict(data)
    assert str(exc.value) == message


def test_every_requirement_has_a_case():
    assert set(REQUIREMENT_CASES) == set(REQUIREMENTS)


@pytest.mark.parametrize("changes, message", [
    ({"fidelity": "fast"}, "fidelity = 'fast': must be one of kinematic, drive"),
    ({"search": "random"}, "search = 'random': must be one of grid, cheapest"),
    ({"speed": 1}, "speed: unknown key of a design spec (allowed: base, costs, fidelity, paths, requirements, "
                   "search, seeds, variables)"),
    ({"requirements": {"max_error": 1}}, "requirements.max_error: unknown key of a requirement (allowed: "
                                         "max_error_m, rms_error_m, eps_h, eps_v, constraint_violations, "
                                         "constraint_violations_axis, thermal_load, max_skew_m)"),
    ({"variables": {"controller": ["pi", "pid"]}}, "variables.controller = 'pid': must be one of pi, lqi, "),
    ({"variables": {"crane.motor_scale": [1.0, 0.05]}},
     "variables.crane.motor_scale = 0.05: out of range, must be a number in [0.1, 10]"),
    ({"variables": {"trolley.motor_scale": [11]}},
     "variables.trolley.motor_scale = 11.0: out of range, must be a number in [0.1, 10]"),
    ({"costs": {"controller": [-1, 0]}}, "costs.controller[0] = -1.0: out of range, must be a number in [0, inf)"),
    ({"costs": {"controller": [1]}}, "costs.controller = [1]: must be a list of 2 numbers"),
    ({"costs": {"controller": [0, float("nan")]}}, "costs.controller[1] = nan: not finite, must be a number in "
                                                   "[0, inf)"),
])
def test_spec_fields(changes, message):
    """(The controllers' list is the registry's, whose length is not this test's business: a prefix.)"""
    with pytest.raises(LgcfError) as exc:
        spec_from_dict(spec(**changes))
    assert str(exc.value) == message or message.endswith(", ") and str(exc.value).startswith(message)


GEAR = "variables.crane.gear_ratio"


@pytest.mark.parametrize("table, message", [
    ({"low": 12, "high": 8, "steps": 3}, f"{GEAR}.high = 8.0: out of range, must be a number in (low = 12.0, inf)"),
    ({"low": 8, "high": 8, "steps": 3}, f"{GEAR}.high = 8.0: out of range, must be a number in (low = 8.0, inf)"),
    ({"low": 8, "high": 12, "steps": 1}, f"{GEAR}.steps = 1: out of range, must be an integer in [2, 1000]"),
    ({"low": 8, "high": 12, "steps": 2.5}, f"{GEAR}.steps = 2.5: must be an integer in [2, 1000]"),
    ({"low": 8, "high": 12, "steps": 1001}, f"{GEAR}.steps = 1001: out of range, must be an integer in [2, 1000]"),
    ({"low": "8", "high": 12, "steps": 3}, f"{GEAR}.low = '8': wrong type, must be a number in (-inf, inf)"),
    ({"low": 8, "high": float("inf"), "steps": 3}, f"{GEAR}.high = inf: not finite, must be a number in (-inf, inf)"),
    ({"low": 8, "high": 12}, f"{GEAR}.steps: missing"),
    ({"low": 8, "high": 12, "step": 3}, f"{GEAR}.step: unknown key of a range (allowed: low, high, steps)"),
])
def test_candidate_ranges(table, message):
    with pytest.raises(LgcfError) as exc:
        spec_from_dict(spec(variables={"crane.gear_ratio": table}))
    assert str(exc.value) == message


def test_a_valid_range_gives_its_candidates_and_search_is_checked_when_changed():
    s = spec_from_dict(spec(variables={"crane.gear_ratio": {"low": 8, "high": 12, "steps": 3}}))
    assert s.variables[0].candidates == (8.0, 10.0, 12.0)
    assert with_search(s, "grid").search == "grid"
    with pytest.raises(LgcfError, match=r"^search = 'best': must be one of grid, cheapest$"):
        with_search(s, "best")


def test_within_narrows_a_declaration_and_keeps_the_tighter_bound():
    m = num(0.0, -10, 10, unit="N m").metadata
    narrowed = within(m, -2.5, 25.0, "what holds")
    assert (narrowed["lo"], narrowed["hi"]) == (-2.5, 10)
    assert check("x", 9.5, narrowed) == 9.5
    with pytest.raises(LgcfError) as exc:
        check("x", -3, narrowed)
    assert str(exc.value) == "x = -3.0: out of range, must be a number in [-2.5, 10] N m (what holds)"
