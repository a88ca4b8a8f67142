"""The input layer's limits (docs/limits.md): bounded reads and nesting, strict numbers, physical ranges, the
work budget, worker caps, and inputs that used to end in a traceback or be accepted silently.

Every CLI case must end with status 2, one ``lgcf: error:`` line, no traceback and nothing written.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lgcf.cli import main
from lgcf.errors import LgcfError
from lgcf.fileio import read_csv_table, read_json, read_toml
from lgcf.limits import worker_count
from lgcf.mpqp.problem import MPQP
from lgcf.params import FacilityParams
from lgcf.position.empc import explicit_law, law_file
from lgcf.position.formulation import axis_formulation
from lgcf.safety.faults import parse_fault

QP = {"H": [[1.0]], "F": [[0.0]], "A": [[1.0], [-1.0]], "b": [1.0, 1.0], "S": [[0.0], [0.0]],
      "theta_min": [-1.0], "theta_max": [1.0]}


def files_in(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*")) if folder.exists() else []


def refused(argv, capsys, folder: Path, fragment: str) -> str:
    before = files_in(folder)
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, (argv, code, err)
    assert err.startswith("lgcf: error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    assert fragment in err, (fragment, err)
    assert files_in(folder) == before
    return err


# Bounded reads, bounded nesting, strict numbers ---------------------------------------------------------


def test_an_endless_file_is_refused_at_once(capsys, tmp_path):
    refused(["info", "--config", "/dev/zero"], capsys, tmp_path, "/dev/zero: larger than 64 MiB")


def test_a_file_beyond_the_size_limit_is_refused_and_the_limit_can_be_raised(tmp_path, monkeypatch):
    f = tmp_path / "p.toml"
    f.write_text("[crane]\nmass_kg = 12000\n" + "# padding\n" * 20)
    monkeypatch.setenv("LGCF_MAX_INPUT_BYTES", "100")
    with pytest.raises(LgcfError, match=r"larger than 100 B, .*LGCF_MAX_INPUT_BYTES"):
        read_toml(f)
    monkeypatch.setenv("LGCF_MAX_INPUT_BYTES", "1000")
    assert read_toml(f)["crane"]["mass_kg"] == 12000
    monkeypatch.setenv("LGCF_MAX_INPUT_BYTES", "lots")
    with pytest.raises(LgcfError, match="LGCF_MAX_INPUT_BYTES = 'lots': must be a number > 0"):
        read_toml(f)


DEEP = {
    "toml_arrays": ("deep.toml", "a = " + "[" * 100_000 + "]" * 100_000 + "\n"),
    "toml_inline_tables": ("deep.toml", "a = " + "{b = " * 100_000 + "1" + "}" * 100_000 + "\n"),
    "toml_dotted_key": ("deep.toml", ".".join(["a"] * 100_000) + " = 1\n"),
    "toml_tables_and_keys": ("deep.toml", "[" + ".".join(["a"] * 40) + "]\n" + ".".join(["b"] * 40) + " = 1\n"),
    "json_arrays": ("deep.json", "[" * 100_000 + "]" * 100_000),
    "json_objects": ("deep.json", '{"a": ' * 100_000 + "1" + "}" * 100_000),
}


@pytest.mark.parametrize("case", sorted(DEEP))
def test_deep_nesting_is_refused_without_recursion(tmp_path, case):
    name, text = DEEP[case]
    f = tmp_path / name
    f.write_text(text)
    reader = read_json if name.endswith(".json") else read_toml
    with pytest.raises(LgcfError, match="nested deeper than 64 levels"):
        reader(f)


def test_nesting_within_the_limit_and_brackets_in_strings_are_read(tmp_path):
    f = tmp_path / "ok.toml"
    f.write_text('s = "' + "[" * 100 + '"\n# ' + "{" * 100 + "\na = " + "[" * 60 + "]" * 60 + "\n")
    assert read_toml(f)["s"] == "[" * 100
    g = tmp_path / "ok.json"
    g.write_text(json.dumps({"s": "[" * 100, "a": [[[1]]]}))
    assert read_json(g)["a"] == [[[1]]]


def test_deep_files_through_the_cli(tmp_path, capsys):
    (tmp_path / "deep.toml").write_text("a = " + "[" * 100_000 + "]" * 100_000 + "\n")
    (tmp_path / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    refused(["info", "--config", tmp_path / "deep.toml"], capsys, tmp_path, "nested deeper than 64 levels")
    refused(["sweep", tmp_path / "deep.toml", "--out", tmp_path / "o"], capsys, tmp_path, "nested deeper")
    refused(["mpqp", "solve", tmp_path / "deep.json"], capsys, tmp_path, "nested deeper")


@pytest.mark.parametrize("text", ["1_0", "１０", "0x10", "1e", "--1", "", "\x1f0", "0\x0b", "\x1c1"])
def test_csv_numbers_are_strict(tmp_path, text):
    f = tmp_path / "p.csv"
    f.write_text(f"t,x,y\n0,0,0\n1,{text},0\n2,0,0\n")
    with pytest.raises(LgcfError, match=r"line 3: x = .*: must be a number"):
        read_csv_table(f, "path file", ("t", "x", "y"))


def test_csv_numbers_that_stay_numbers(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("t,x,y\n0, 1.5 ,-2\n1,+3e-2,.5\n2,1.,1E3\n")
    data, _ = read_csv_table(f, "path file", ("t", "x", "y"))
    assert data.tolist() == [[0, 1.5, -2], [1, 0.03, 0.5], [2, 1.0, 1000.0]]


@pytest.mark.parametrize("entry, fragment", [
    ('"1.0"', "b[0] = '1.0'"), ("true", "b[0] = True"), ("null", "b[0] = None"), ("NaN", "NaN is not JSON"),
    ("1" * 5000, "not valid JSON"), ("1" + "0" * 400, "b: every entry must be a finite number"),
])
def test_mpqp_numbers_are_strict(tmp_path, capsys, entry, fragment):
    f = tmp_path / "qp.json"
    f.write_text(json.dumps({**QP, "b": ["X", 1.0]}).replace('"X"', entry))
    refused(["mpqp", "solve", f], capsys, tmp_path, fragment)


def test_mpqp_file_beyond_the_practical_size_needs_allow_large(tmp_path, capsys, monkeypatch):
    import lgcf.mpqp.solver

    d = 50
    qp = {"H": [[1.0]], "F": [[0.0]] * d, "A": [[1.0], [-1.0]], "b": [1.0, 1.0], "S": [[0.0] * d] * 2,
          "theta_min": [-1.0] * d, "theta_max": [1.0] * d}
    f = tmp_path / "qp.json"
    f.write_text(json.dumps(qp))
    monkeypatch.setattr(lgcf.mpqp.solver, "solve_mpqp", lambda problem: pytest.fail("solved a 50-parameter mpQP"))
    refused(["mpqp", "solve", f], capsys, tmp_path, "50 parameters, beyond the 8 an explicit solution is practical "
                                                    "for (pass --allow-large")
    assert MPQP.load(f).n_theta == d


# Ranges ---------------------------------------------------------------------------------------------------

RANGES = {
    "ts": ("[position_loop]\nTs = 1e-7\n", "position_loop.Ts = 1e-07: out of range, must be a number in [0.001, 1] s"),
    "drive_period_small": ("[sensors]\ndrive_period_s = 1e-9\n", "sensors.drive_period_s = 1e-09: out of range"),
    "drive_period_large": ("[sensors]\ndrive_period_s = 1\n", "must be a number in [1e-05, 0.001] s"),
    "horizons": ("[position_loop.crane.mpc]\nprediction_horizon = 200\ncontrol_horizon = 200\n",
                 "control_horizon = 200: out of range, must be an integer in [1, 8]"),
    "gear_large": ("[trolley]\ngear_ratio = 1e300\n", "trolley.gear_ratio = 1e+300: out of range"),
    "gear_small": ("[trolley]\ngear_ratio = 1e-300\n", "trolley.gear_ratio = 1e-300: out of range"),
}


@pytest.mark.parametrize("case", sorted(RANGES))
def test_impractical_parameters_are_refused_naming_the_range(tmp_path, capsys, case):
    text, fragment = RANGES[case]
    f = tmp_path / "p.toml"
    f.write_text(text)
    refused(["drive", "--axis", "trolley", "--duration", "0.01", "--config", f, "--out", tmp_path / "o"], capsys,
            tmp_path, fragment)


def test_every_parameter_has_a_finite_range():
    """No numeric parameter accepts 1e300: each range is physical and practical."""
    from dataclasses import fields

    from lgcf.params.schema import Params

    def walk(obj, prefix=""):
        for f in fields(obj):
            value = getattr(obj, f.name)
            if isinstance(value, Params):
                yield from walk(value, f"{prefix}{f.name}.")
            elif "lo" in f.metadata:
                yield f"{prefix}{f.name}", f.metadata

    for name, m in walk(FacilityParams()):
        assert np.isfinite(m["lo"]) and np.isfinite(m["hi"]), name


# Work budget and workers ----------------------------------------------------------------------------------


def test_a_path_lasting_ten_million_seconds_is_refused_before_allocating(tmp_path, capsys):
    f = tmp_path / "long.csv"
    f.write_text("t,x,y\n0,0,0\n5e6,0,0\n1e7,0,0\n")
    err = refused(["simulate", "--path", f, "--out", tmp_path / "o"], capsys, tmp_path, "needs about 522 GiB of memory")
    assert "LGCF_MAX_MEMORY" in err


def test_the_rover_sensors_streams_count_in_the_memory_budget(tmp_path, capsys):
    """An hour with a 10 kHz cable angle and 1 kHz telemetry (both in range) is refused before it starts, naming
    each stream's period and parameter; the vision alone over the same hour is well inside the budget."""
    from lgcf.sim.api import run_cost

    path, config = tmp_path / "hour.csv", tmp_path / "fast.toml"
    path.write_text("t,x,y\n0,0,0\n1800,1,1\n3600,0,0\n")
    config.write_text("[cable_angle]\nperiod_s = 1e-4\n[telemetry]\nperiod_s = 1e-3\n")
    err = refused(["simulate", "--path", path, "--controller", "empc-preview", "--sensors",
                   "vision,cable-angle,telemetry", "--config", config, "--out", tmp_path / "o"], capsys, tmp_path,
                  "cable-angle every 0.0001 s (cable_angle.period_s): 7.2e+07 samples, telemetry every 0.001 s "
                  "(telemetry.period_s): 1.44e+07 samples: needs about 10.7 GiB of memory, beyond the limit of 8 GiB")
    assert "LGCF_MAX_MEMORY" in err
    params = FacilityParams()
    assert run_cost(3600.0, params, "kinematic")[1] < 2**30
    assert run_cost(3600.0, params, "kinematic", ("vision", "cable-angle"))[1] > run_cost(3600.0, params, "kinematic")[1]


def test_verify_with_a_billion_samples_is_refused(tmp_path, capsys, monkeypatch):
    refused(["empc", "verify", "--axis", "crane", "--samples", "1000000000"], capsys, tmp_path,
            "needs about 74.5 GiB of memory")
    monkeypatch.setenv("LGCF_MAX_MEMORY", "1e12")
    refused(["empc", "verify", "--axis", "crane", "--samples", "1000000000"], capsys, tmp_path,
            "needs about 5e+10 simulation steps, beyond the limit of 1e+10 (set LGCF_MAX_WORK")


def test_a_simulate_run_beyond_the_work_budget_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("LGCF_MAX_WORK", "1e3")
    refused(["simulate", "--path", "3", "--out", tmp_path / "o"], capsys, tmp_path,
            "simulate: path 3, kinematic fidelity, 19.472 s: needs about 7.79e+03 simulation steps")


def test_a_huge_sweep_is_refused(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text('path = 2\nfidelity = "drive"\nruns = 100000\n')
    refused(["sweep", f, "--out", tmp_path / "o"], capsys, tmp_path, "sweep: 100000 runs, the first ")


def test_worker_counts_are_capped_by_jobs_and_cores():
    cores = os.cpu_count() or 1
    assert worker_count(100_000, 4) == min(4, cores)
    assert worker_count(None, 1000) == cores
    assert worker_count(1, 1000) == 1


def test_reproduce_says_when_it_caps_the_workers(tmp_path, capsys, monkeypatch):
    import lgcf.studies.reproduce

    seen = {}

    def fake(out, fidelity, seed, params, controllers, workers, progress, scheduler=None, resume=False):
        seen["workers"] = workers
        raise LgcfError("stop")

    monkeypatch.setattr(lgcf.studies.reproduce, "reproduce", fake)
    assert main(["reproduce", "--workers", "1000", "--controllers", "pi", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert seen["workers"] == min(4, os.cpu_count() or 1)
    assert f"--workers 1000 capped to {seen['workers']} (4 runs" in err


# Inputs that ended in a traceback ---------------------------------------------------------------------------


def test_a_path_shorter_than_the_vision_delay(tmp_path, capsys):
    f = tmp_path / "short.csv"
    f.write_text("t,x,y\n0,0,0\n0.01,0,0\n0.02,0,0\n")
    refused(["simulate", "--path", f, "--out", tmp_path / "o"], capsys, tmp_path,
            "lasts 0.02 s, must last at least 0.1 s (sensors.vision_delay_samples + 1 = 2 vision periods")


def test_drive_with_a_negative_seed(tmp_path, capsys):
    refused(["drive", "--seed", "-5", "--duration", "0.01"], capsys, tmp_path, "--seed = -5: out of range, must be an integer in [0, 9223372036854775807]")


@pytest.mark.parametrize("kind", ['["x"]', "{a = 1}", "3"])
def test_a_fault_kind_that_is_not_a_name(tmp_path, capsys, kind):
    (tmp_path / "f.toml").write_text(f"[[faults]]\nkind = {kind}\nstart_s = 1\n")
    (tmp_path / "s.toml").write_text(f"runs = 2\n[[faults]]\nkind = {kind}\nstart_s = 1\n")
    refused(["simulate", "--faults", tmp_path / "f.toml", "--out", tmp_path / "o"], capsys, tmp_path,
            "faults[0].kind = ")
    refused(["sweep", tmp_path / "s.toml", "--out", tmp_path / "o"], capsys, tmp_path, "faults[0].kind = ")


@pytest.mark.parametrize("damage", ["truncated", "garbage", "flipped"])
def test_a_damaged_cached_law_is_rebuilt(damage):
    formulation = axis_formulation(FacilityParams(), "trolley")
    good = explicit_law(formulation)
    path = law_file(formulation)
    data = bytearray(path.read_bytes())
    if damage == "truncated":
        data = data[: len(data) // 3]
    elif damage == "garbage":
        data = bytearray(b"PK\x03\x04" + bytes(range(256)) * 8)
    else:
        for i in range(200, len(data) - 200, 97):
            data[i] ^= 0xFF
    path.write_bytes(bytes(data))
    law = explicit_law(formulation)
    assert law.meta["cached"] is False and law.n_regions == good.n_regions
    assert explicit_law(formulation).meta["cached"] is True


@pytest.mark.slow
def test_import_without_any_writable_cache_folder(tmp_path):
    """A read-only installation (every ``__pycache__`` blocked) run with a HOME that cannot hold
    ``~/.cache``: numba falls back to a private temporary folder, no traceback (works under root too)."""
    pkg = tmp_path / "pkg"
    shutil.copytree(Path(__import__("lgcf").__file__).parent, pkg / "lgcf",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for folder in [pkg / "lgcf", *(p for p in (pkg / "lgcf").rglob("*") if p.is_dir())]:
        (folder / "__pycache__").write_text("")  # a file where the cache folder should be
    home = tmp_path / "home"
    home.write_text("")
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(HOME=str(home), PYTHONPATH=str(pkg), PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.run([sys.executable, "-c", "import lgcf.cli; raise SystemExit(lgcf.cli.main(['info']))"],
                          env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr[-2000:]


# Silent acceptance ------------------------------------------------------------------------------------------

SILENT = {
    "no_fields": ("vision_dropout", "vision_dropout.duration_s: missing, a vision_dropout without it does nothing"),
    "zero_duration": ("vision_freeze:start_s=1,duration_s=0", "duration_s = 0: a vision_freeze with it does nothing"),
    "duplicate": ("vision_dropout:start_s=1,start_s=2,duration_s=1", "start_s given twice"),
    "underscore": ("vision_dropout:start_s=1_0,duration_s=1", "start_s = '1_0': wrong type"),
    "after_the_end": ("vision_dropout:start_s=100,duration_s=1",
                      "start_s = 100.0: out of range, must be a number in [0, 19.472) s (path 3 ends"),
}


@pytest.mark.parametrize("case", sorted(SILENT))
def test_faults_that_would_do_nothing_are_refused(tmp_path, capsys, case):
    spec, fragment = SILENT[case]
    refused(["simulate", "--path", "3", "--fault", spec, "--out", tmp_path / "o"], capsys, tmp_path, fragment)


def test_a_scenario_fault_after_the_path_end_is_refused(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text('path = 3\nruns = 2\n[[faults]]\nkind = "vision_dropout"\nstart_s = 50\nduration_s = 1\n')
    refused(["sweep", f, "--out", tmp_path / "o"], capsys, tmp_path, "start_s = 50.0: out of range")


def test_faults_that_act_are_accepted():
    assert parse_fault("vision_outlier:start_s=1").magnitude_m == 0.5
    assert parse_fault("motor_failure:start_s=0").start_s == 0.0


def test_a_load_the_trolley_cannot_hold_is_refused(tmp_path, capsys):
    refused(["drive", "--axis", "trolley", "--load-torque", "1e4", "--duration", "0.01"], capsys, tmp_path,
            "--load-torque = 10000.0: out of range, must be a number in [-36.65, 36.65] N m (the most a trolley "
            "motor holds at its drive's current limit")


def test_drive_duration_is_never_stretched(tmp_path, capsys):
    f = tmp_path / "p.toml"
    f.write_text("[sensors]\ndrive_period_s = 0.001\n")
    refused(["drive", "--config", f, "--duration", "0.0001"], capsys, tmp_path,
            "duration = 0.0001: out of range, must be a number in [0.001, inf) s (at least one drive tick, "
            "sensors.drive_period_s)")
    assert main(["drive", "--config", str(f), "--duration", "0.2", "--json", "--out", str(tmp_path / "o")]) == 0
    assert json.loads(capsys.readouterr().out)["duration_s"] == pytest.approx(0.2)


def test_a_position_step_of_no_whole_number_of_drive_ticks_is_refused(tmp_path, capsys):
    f = tmp_path / "p.toml"
    f.write_text("[position_loop]\nTs = 0.0015\n[sensors]\ndrive_period_s = 0.001\n")
    refused(["simulate", "--fidelity", "drive", "--config", f, "--out", tmp_path / "o"], capsys, tmp_path,
            "position_loop.Ts = 0.0015: must be a whole number of drive periods (sensors.drive_period_s = 0.001 s)")


def test_a_path_shorter_than_one_position_step(tmp_path, capsys):
    (tmp_path / "p.csv").write_text("t,x,y\n0,0,0\n0.25,0.05,0.02\n0.5,0.1,0.05\n")
    (tmp_path / "ts.toml").write_text("[position_loop]\nTs = 1\n")
    refused(["simulate", "--path", tmp_path / "p.csv", "--config", tmp_path / "ts.toml", "--out", tmp_path / "o"],
            capsys, tmp_path, "lasts 0.5 s, must last at least one position step (position_loop.Ts = 1 s)")


def test_an_error_quoting_a_newline_stays_on_one_line(tmp_path, capsys):
    refused(["simulate", "--path", "3", "--fault", "v\nision_dropout:start_s=1", "--out", tmp_path / "o"], capsys,
            tmp_path, "--fault v\\nision_dropout.kind")
    refused(["info", "--config", tmp_path / "a\nb.toml"], capsys, tmp_path, "a\\nb.toml: no such file")


@pytest.mark.parametrize("argv", [["simulate"], ["reproduce", "--controllers", "pi"], ["drive", "--duration", "0.01"]])
def test_a_seed_beyond_the_range_is_refused_before_anything_is_written(argv, capsys, tmp_path):
    huge = str(10**400)
    refused([*argv, "--seed", huge, "--out", str(tmp_path / "o")], capsys, tmp_path,
            "--seed = 10000000000000000000... (401 characters): out of range, must be an integer in [0, 9223372036854775807]")


HOUR = "t,x,y\n0,0,0\n1800,1,1\n3600,0,0\n"


def test_a_design_whose_sensors_streams_are_beyond_the_budget_is_refused_before_any_run(tmp_path, capsys):
    """The design study costs each design's runs with its own sensors: the vision alone over the hour is well
    inside the budget, the candidate with a 10 kHz cable angle and 1 kHz telemetry is not."""
    from lgcf.sim.api import run_cost

    (tmp_path / "hour.csv").write_text(HOUR)
    spec = tmp_path / "spec.toml"
    spec.write_text(f'paths = ["{tmp_path / "hour.csv"}"]\nseeds = [0]\nsearch = "grid"\n[requirements]\n'
                    'max_error_m = 0.5\n[variables]\ncontroller = ["empc-preview"]\n'
                    'sensors = ["vision", "vision,cable-angle,telemetry"]\n"cable_angle.period_s" = [1e-4]\n'
                    '"telemetry.period_s" = [1e-3]\n')
    err = refused(["design", spec, "--out", tmp_path / "o"], capsys, tmp_path,
                  "design: up to 2 runs: a run of path ")
    assert ("cable-angle every 0.0001 s (cable_angle.period_s): 7.2e+07 samples, telemetry every 0.001 s "
            "(telemetry.period_s): 1.44e+07 samples: needs about 10.7 GiB of memory, beyond the limit of 8 GiB") in err
    assert run_cost(3600.0, FacilityParams(), "kinematic")[1] < 2**30


def test_a_design_whose_sensors_work_is_beyond_the_budget_is_refused(tmp_path, capsys, monkeypatch):
    """The work of a design's fusion over every stream counts: within a budget that the vision-only designs
    fit, the cable angle's samples push the study beyond it."""
    from lgcf.sim.api import run_cost

    path = tmp_path / "p.csv"
    path.write_text("t,x,y\n0,0,0\n10,1,1\n20,0,0\n")
    spec = tmp_path / "spec.toml"
    spec.write_text(f'paths = ["{path}"]\nseeds = [0, 1]\nsearch = "grid"\n[requirements]\nmax_error_m = 0.5\n'
                    '[variables]\ncontroller = ["mpc-preview", "empc-preview"]\n'
                    'sensors = ["vision", "vision,cable-angle"]\n"cable_angle.period_s" = [1e-3]\n')
    vision_only = 4 * run_cost(20.0, FacilityParams(), "kinematic")[0]
    monkeypatch.setenv("LGCF_MAX_WORK", str(2 * vision_only))
    refused(["design", spec, "--out", tmp_path / "o"], capsys, tmp_path,
            "design: up to 8 runs, the first ")


def test_a_sweep_whose_drawn_vision_period_is_beyond_the_memory_budget_is_refused(tmp_path, capsys, monkeypatch):
    """A sweep costs each run with its drawn parameters: the vision's frames at a drawn period of about 1 ms
    over the hour are beyond a budget that the scenario's base (20 Hz) fits."""
    from lgcf.sim.api import run_cost

    (tmp_path / "hour.csv").write_text(HOUR)
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'path = "{tmp_path / "hour.csv"}"\nruns = 4\nseed = 3\n'
                        '[distributions."sensors.vision_period_s"]\nkind = "uniform"\nlow = 0.001\nhigh = 0.0011\n')
    monkeypatch.setenv("LGCF_MAX_MEMORY", "1e9")
    assert run_cost(3600.0, FacilityParams(), "kinematic")[1] < 1e9
    err = refused(["sweep", scenario, "--out", tmp_path / "o"], capsys, tmp_path,
                  "sweep: 4 runs: a run of path ")
    assert "sensors vision every 0.001" in err and "of memory, beyond the limit of 954 MiB" in err


def test_a_slack_cable_with_the_cable_angle_sensor_is_refused(tmp_path, capsys):
    """A cable pull of 0 N (in range for the bridge) with the cable-angle sensor, whose bow model divides by the
    tension, used to end in ZeroDivisionError (exit 3)."""
    (tmp_path / "p.csv").write_text("t,x,y\n0,0,0\n1,0.4,0.2\n2,0.5,0.3\n")
    (tmp_path / "c.toml").write_text("[bridge]\ncable_force_n = 0.0\n")
    refused(["simulate", "--path", tmp_path / "p.csv", "--controller", "mpc-preview", "--sensors", "vision,cable-angle",
             "--config", tmp_path / "c.toml", "--out", tmp_path / "o"], capsys, tmp_path,
            "bridge.cable_force_n = 0.0: the cable-angle sensor needs a taut cable")
