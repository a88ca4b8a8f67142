"""CLI: ``lgcf info`` and ``lgcf simulate`` outputs, files written, and one-line errors with status 2."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from lgcf.cli import main
from lgcf.sim.results import load_result


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_info_json_keys(capsys):
    code, out, _ = run(capsys, "info", "--json")
    d = json.loads(out)
    assert code == 0
    assert d["crane.a_max_mps2"] == pytest.approx(1.558, rel=1e-3)
    assert d["crane.motor_speed_at_design_rpm"] == pytest.approx(2387.3, abs=0.05)
    assert "trolley.a_max_mps2" in d and d["parameters"]["crane"]["mass_kg"] == 12000


def test_info_with_config(tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text("[crane]\nmass_kg = 10000\n")
    _, out, _ = run(capsys, "info", "--json", "--config", str(f))
    assert json.loads(out)["crane.a_max_mps2"] == pytest.approx(4 * 123 * 10 / 0.2 / 10000 - 0.05 * 9.81)


def test_simulate_json_and_files(tmp_path, capsys):
    code, out, _ = run(capsys, "simulate", "--path", "2", "--controller", "lqi", "--fidelity", "kinematic",
                       "--seed", "4", "--out", str(tmp_path), "--json")
    d = json.loads(out)
    assert code == 0
    for key in ("max_error_m", "rms_error_m", "eps_h", "eps_v", "constraint_violations"):
        assert key in d
    assert d["constraint_violations"] == 0
    result = load_result(d["files"]["results"])
    assert result.metrics["max_error_m"] == d["max_error_m"] and result.meta["seed"] == 4
    with open(d["files"]["figure"], "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


def test_simulate_text_summary(tmp_path, capsys):
    code, out, _ = run(capsys, "simulate", "--path", "1", "--out", str(tmp_path))
    assert code == 0 and "max dP" in out and "eps_h" in out


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["simulate", "--path", "9"], "path"),
        (["simulate", "--path", "missing.csv"], "missing.csv"),
        (["simulate", "--controller", "pid"], "invalid choice"),
        (["simulate", "--seed", "abc"], "--seed = 'abc': wrong type, must be an integer"),
        (["simulate", "--seed", "-3"], "seed"),
        (["simulate", "--config", "nope.toml"], "nope.toml"),
        (["info", "--config", "nope.toml"], "no such file"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_arguments_one_line_status_2(tmp_path, capsys, argv, fragment):
    if argv[0] == "simulate":
        argv = [*argv, "--out", str(tmp_path)]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse errors
        code = exc.code
    _, err = capsys.readouterr()
    assert code == 2
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # nothing half-written


def test_bad_config_value_from_cli(tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text("[position_loop]\nTs = -1\n")
    code, _, err = run(capsys, "simulate", "--config", str(f), "--out", str(tmp_path / "o"))
    assert code == 2 and "position_loop.Ts" in err and err.count("\n") == 1


@pytest.mark.slow
def test_console_script_and_module_entry_points():
    script = Path(sys.executable).with_name("lgcf")
    for cmd in ([str(script)], [sys.executable, "-m", "lgcf"]):
        out = subprocess.run([*cmd, "info", "--json"], capture_output=True, text=True)
        assert out.returncode == 0 and "crane.a_max_mps2" in json.loads(out.stdout)
    bad = subprocess.run([str(script), "simulate", "--path", "0"], capture_output=True, text=True)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and bad.stderr.count("\n") == 1
