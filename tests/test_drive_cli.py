"""``lgcf drive``: JSON summary, output files, and one-line errors for bad input."""

import json

import numpy as np
import pytest

from lgcf.cli import main


def run_cli(capsys, *argv):
    code = main(["drive", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_summary_and_files(capsys, tmp_path):
    code, out, err = run_cli(capsys, "--axis", "trolley", "--duration", "0.3", "--json", "--out", str(tmp_path),
                             "--load-torque", "5")
    assert code == 0, err
    s = json.loads(out)
    for key in ("final_speed_rpm", "iq_a", "id_a", "max_current_a", "max_voltage_v"):
        assert isinstance(s[key], float)
    assert s["max_current_a"] <= s["current_limit_a"] and s["max_voltage_v"] <= s["voltage_limit_v"] + 1e-9
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drive.png", "drive_signals.npz", "drive_summary.json",
                                                          "lgcf-manifest.json"]
    sig = np.load(tmp_path / "drive_signals.npz")
    assert sig["t_s"].shape == sig["iq_a"].shape and sig["t_s"][-1] == pytest.approx(0.3)
    assert json.loads((tmp_path / "drive_summary.json").read_text())["final_speed_rpm"] == s["final_speed_rpm"]


def test_csv_profile_and_switching(capsys, tmp_path):
    csv = tmp_path / "v.csv"
    csv.write_text("t_s,speed_mps\n0,0\n0.05,0.5\n0.2,0.5\n")
    code, out, err = run_cli(capsys, "--axis", "trolley", "--speed-profile", str(csv), "--pwm", "switching",
                             "--duration", "0.2", "--json", "--out", str(tmp_path / "o"))
    assert code == 0, err
    s = json.loads(out)
    assert s["pwm"] == "switching" and s["speed_command_mps"] == pytest.approx(0.5)


@pytest.mark.parametrize("argv,needle", [
    (["--duration", "-1"], "--duration = -1.0: out of range, must be a number in (0, 3600] s"),
    (["--speed", "9"], "speed = 9.0: out of range, must be a number in [-5, 5] m/s (the crane's speed limit)"),
    (["--speed-profile", "zigzag"], "--speed-profile = 'zigzag': must be step, ramp or a .csv file"),
    (["--load-torque", "nan"], "--load-torque = nan: not finite, must be a number in [-10000, 10000] N m"),
])
def test_bad_arguments_are_one_line_errors(capsys, argv, needle):
    code, out, err = run_cli(capsys, *argv)
    assert code == 2 and needle in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("text,needle", [
    ("t,v\n0,1\n", "line 1 must be the header 't_s,speed_mps', got 't,v'"),
    ("t_s,speed_mps\n0,1\n0.1,7\n", ": line 3: speed_mps = 7.0: out of range, must be a number in [-3.5, 3.5] m/s"),
    ("t_s,speed_mps\n0,1\n0,2\n", ": line 3: t_s = 0.0: must be >= 0 and increasing"),
    ("t_s,speed_mps\n0,abc\n", ": line 2: speed_mps = 'abc': must be a number"),
    ("t_s,speed_mps\n", "no data rows"),
])
def test_bad_csv_profiles_name_the_field(capsys, tmp_path, text, needle):
    csv = tmp_path / "bad.csv"
    csv.write_text(text)
    code, out, err = run_cli(capsys, "--axis", "trolley", "--speed-profile", str(csv), "--duration", "0.1")
    assert code == 2 and needle in err and "Traceback" not in err


@pytest.mark.slow
def test_no_output_file_left_half_written(capsys, tmp_path):
    code, *_ = run_cli(capsys, "--axis", "trolley", "--duration", "0.05", "--out", str(tmp_path))
    assert code == 0
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_summary_means_all_motors_over_the_stated_window(capsys, tmp_path):
    """Crane, step to its 5 m/s design speed, 6 s: the summary's i_q is the mean over the last second and
    the four motors, and equals Newton's law at 5 m/s: (mu m g r_w / (r_g q) + B omega) / k_t."""
    code, out, err = run_cli(capsys, "--duration", "6", "--json", "--out", str(tmp_path))
    assert code == 0, err
    s = json.loads(out)
    omega = 10 * 5.0 / 0.2
    newton = (0.05 * 12000 * 9.81 * np.tanh(5.0 / 0.01) * 0.2 / (10 * 4) + 0.00464 * omega) / (1.5 * 0.972)
    assert s["window_s"] == 1.0
    assert s["iq_a"] == pytest.approx(newton, rel=1e-3)
    code, _, err = run_cli(capsys, "--window", "0")
    assert code == 2 and "--window = 0.0: out of range" in err
