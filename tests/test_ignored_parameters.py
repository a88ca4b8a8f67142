"""The parameters a fidelity ignores: listed in a run's metrics, warned about on the command line, refused as
design or sweep variables; each one listed as ignored at kinematic fidelity changes nothing there."""

from dataclasses import fields, is_dataclass

import numpy as np
import pytest

from lgcf.cli import main
from lgcf.params import FacilityParams, with_values
from lgcf.params.schema import flat_keys
from lgcf.sim.api import IGNORED_AT, ignored_by, ignored_parameters, simulate


def declared_keys(obj, prefix=""):
    """Every declared parameter of ``obj`` as (dotted key, declaration, value)."""
    for f in fields(obj):
        value = getattr(obj, f.name)
        if is_dataclass(value):
            yield from declared_keys(value, f"{prefix}{f.name}.")
        elif f.metadata:
            yield f"{prefix}{f.name}", f.metadata, value


def another_value(m, value):
    """A valid value other than ``value`` for the declaration ``m``."""
    if "choices" in m:
        return next(c for c in m["choices"] if c != value)
    if m.get("flag"):
        return not value
    if value is None:
        return 0.5 * (m["lo"] + min(m["hi"], 2 * m["lo"] + 1000.0))
    def real(x):
        if x == 0:
            return 0.5 * (m["lo"] + m["hi"]) if m["hi"] < float("inf") else 1.0
        return x * 1.1 if x * 1.1 <= m["hi"] else x * 0.9

    scalar = (lambda x: x + 1 if x + 1 <= m["hi"] else x - 1) if m.get("integer") else real
    return tuple(scalar(v) for v in value) if m.get("vector") else scalar(value)


KINEMATIC_IGNORED = [(k, m, v) for k, m, v in declared_keys(FacilityParams())
                     if ignored_by(k, "kinematic", FacilityParams()) and k != "bridge.model"]


def test_the_ignored_keys_name_parameters():
    keys = set(flat_keys(FacilityParams().to_dict())) | {"bridge.cable_force_n"}
    for fidelity, ignored in IGNORED_AT.items():
        for k in ignored:
            assert k in keys or any(key.startswith(k) for key in keys if k.endswith(".")), (fidelity, k)
    assert len(KINEMATIC_IGNORED) > 40


def test_each_parameter_ignored_at_kinematic_fidelity_changes_nothing_there():
    base = simulate(3, "lqi", "kinematic", seed=1)
    for key, m, value in KINEMATIC_IGNORED:
        params = with_values(FacilityParams(), {key: another_value(m, value)})
        run = simulate(3, "lqi", "kinematic", params, seed=1)
        assert run.metrics["ignored_parameters"] == [key], key
        assert {k: v for k, v in run.metrics.items() if k != "ignored_parameters"} == \
            {k: v for k, v in base.metrics.items() if k != "ignored_parameters"}, key
        for name, signal in base.signals.items():
            assert np.array_equal(run.signals[name], signal), (key, name)


def test_a_parameter_that_is_read_is_not_listed_and_changes_the_run():
    params = with_values(FacilityParams(), {"crane.accel_limit_mps2": 1.2, "crane.mass_kg": 14000.0})
    assert ignored_parameters(params, "kinematic") == ["crane.mass_kg"]
    assert ignored_parameters(params, "drive") == []
    assert ignored_parameters(with_values(FacilityParams(), {"bridge.sync": "independent"}), "drive") == \
        ["bridge.sync"]  # the rigid crane has no trucks to synchronise


def test_the_command_line_lists_and_warns(tmp_path, capsys):
    cfg = tmp_path / "p.toml"
    cfg.write_text("[crane]\nmass_kg = 14000.0\n")
    assert main(["simulate", "--path", "3", "--controller", "pi", "--config", str(cfg), "--json",
                 "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr()
    import json

    assert json.loads(out.out)["ignored_parameters"] == ["crane.mass_kg"]
    warnings = [line for line in out.err.splitlines() if line.startswith("lgcf: warning:")]
    assert warnings == ["lgcf: warning: kinematic fidelity ignores crane.mass_kg (set, they change nothing)"]


def test_a_design_variable_whose_limits_follow_from_it_is_read_at_kinematic_fidelity():
    """A design's crane mass sets its acceleration limit (Eq. 10), which the kinematic position loop reads."""
    from lgcf.studies.design.spec import spec_from_dict

    spec = spec_from_dict({"fidelity": "kinematic", "paths": ["3"], "requirements": {"max_error_m": 1.0},
                           "variables": {"crane.mass_kg": [12000.0, 14000.0]}})
    assert len(spec.designs()) == 2


@pytest.mark.parametrize("study", ["design", "sweep"])
def test_a_study_variable_the_fidelity_ignores_is_refused_before_any_run(tmp_path, capsys, study):
    spec = tmp_path / "s.toml"
    if study == "design":
        spec.write_text('fidelity = "kinematic"\npaths = ["3"]\n[requirements]\nmax_error_m = 1.0\n'
                        '[variables]\ncontroller = ["pi"]\n"crane.motor.resistance_ohm" = [0.3, 0.4]\n')
        key = "crane.motor.resistance_ohm"
    else:
        spec.write_text('path = "3"\ncontroller = "pi"\nfidelity = "kinematic"\nruns = 2\n'
                        '[distributions]\n"crane.mass_kg" = {kind = "uniform", low = 11000.0, high = 13000.0}\n')
        key = "crane.mass_kg"
    out = tmp_path / "out"
    assert main([study, str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lgcf: error: ") and key in err[0]
    assert "kinematic fidelity ignores it" in err[0]
    assert not out.exists()
