"""Bad input everywhere a user gives it: every CLI command with bad arguments and bad files.

Each case must end with exit status 2, exactly one line on stderr starting ``lgcf: error:``, no traceback, and
nothing written into the output folder. Cases run in-process through :func:`lgcf.cli.main` (argparse errors
arrive as SystemExit); two also run through the console script.

An output file in a folder that does not exist yet is not bad input: the folder is created, as everywhere in
lgcf (:func:`lgcf.fileio.atomic_write`); a file standing where that folder should be is refused before any work.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import lgcf.fileio
import lgcf.mpqp.solver
from lgcf.cli import build_parser, main
from lgcf.errors import LgcfError
from lgcf.mpqp.cexport import export_c
from lgcf.mpqp.law import ExplicitLaw
from lgcf.sim.results import SimulationResult, load_result
from lgcf.studies.reproduce import reproduce

GARBAGE = bytes(range(256)) * 4


# Bad parameter files (--config) ---------------------------------------------------------------------------
CONFIGS = {
    "invalid_toml": ("[crane\nmass_kg = 1\n", "not valid TOML"),
    "binary": (GARBAGE, "not a UTF-8 text file"),
    "unknown_key": ("[crane]\nmass_kgs = 12000\n", "crane.mass_kgs: unknown key"),
    "unknown_table": ("[cranes]\nmass_kg = 12000\n", "cranes: unknown key"),
    "out_of_range": ("[crane]\nrolling_friction = 2.0\n", "crane.rolling_friction = 2.0: out of range"),
    "wrong_type": ('[crane]\nmass_kg = "heavy"\n', "crane.mass_kg = 'heavy': wrong type"),
    "not_a_table": ("crane = 3\n", "crane: must be a table"),
    "non_finite": ("[crane]\nmass_kg = nan\n", "crane.mass_kg = nan: not finite"),
    "integer_field": ("[sensors]\nvision_delay_samples = 1.5\n", "sensors.vision_delay_samples = 1.5"),
    "cross_field": ("[position_loop.crane.mpc]\ncontrol_horizon = 50\n", "control_horizon = 50: out of range"),
}

# Commands that take --config, with the arguments they need besides it.
CONFIG_COMMANDS = {
    "info": ["info"],
    "simulate": ["simulate", "--out", "{out}"],
    "reproduce": ["reproduce", "--out", "{out}"],
    "drive": ["drive", "--duration", "0.01", "--out", "{out}"],
    "empc_build": ["empc", "build", "--axis", "crane"],
    "empc_export_qp": ["empc", "export-qp", "--axis", "crane", "--out", "{out}/qp.json"],
    "empc_plot": ["empc", "plot", "--axis", "crane", "--out", "{out}/slice.png"],
}

# Bad path files (simulate --path) -------------------------------------------------------------------------
PATH_CSVS = {
    "nan": ("t,x,y\n0,0,0\n1,nan,0\n2,0,0\n", "line 3: x = nan: not finite, must be a finite number"),
    "non_monotonic": ("t,x,y\n0,0,0\n2,0,0\n1,0,0\n", "does not increase"),
    "outside_field": ("t,x,y\n0,0,0\n1,45,0\n2,0,0\n", "outside the field"),
    "missing_header": ("0,0,0\n1,0,0\n2,0,0\n", "line 1 must be the header 't,x,y', got '0,0,0'"),
    "empty": ("", "header"),
    "header_only": ("t,x,y\n", "need at least"),
    "text_value": ("t,x,y\n0,0,0\n1,a,0\n2,0,0\n", "line 3: x = 'a': must be a number"),
    "columns": ("t,x,y\n0,0,0\n1,0\n2,0,0\n", "line 3 has 2 columns, must have 3 (t,x,y)"),
    "binary": (GARBAGE, "not a UTF-8 text file"),
}

# Bad speed profiles (drive --speed-profile) ---------------------------------------------------------------
PROFILE_CSVS = {
    "nan": ("t_s,speed_mps\n0,0\n1,nan\n", "line 3: speed_mps = nan: not finite, must be a finite number"),
    "non_monotonic": ("t_s,speed_mps\n0,0\n1,1\n0.5,1\n", "line 4: t_s = 0.5: must be >= 0 and increasing"),
    "too_fast": ("t_s,speed_mps\n0,0\n1,50\n", "speed_mps = 50.0: out of range, must be a number in [-5, 5] m/s (the axis's speed limit)"),
    "missing_header": ("0,0\n1,1\n", "header"),
    "empty": ("", "header"),
    "no_rows": ("t_s,speed_mps\n", "no data rows"),
    "binary": (GARBAGE, "not a UTF-8 text file"),
}

# Bad mpQP problem files (mpqp solve) ----------------------------------------------------------------------
QP = {"H": [[1.0]], "F": [[0.0]], "A": [[1.0], [-1.0]], "b": [1.0, 1.0], "S": [[0.0], [0.0]],
      "theta_min": [-1.0], "theta_max": [1.0]}
MPQP_FILES = {
    "malformed": ('{"H": [[1.0]], ', "not valid JSON"),
    "binary": (GARBAGE, "not a UTF-8 text file"),
    "not_object": ("[1, 2, 3]", "must be a JSON object"),
    "missing_key": (json.dumps({k: v for k, v in QP.items() if k != "S"}), "S: missing key"),
    "ragged": (json.dumps({**QP, "A": [[1.0], [-1.0, 2.0]]}), "entries must be numbers"),
    "text_entry": (json.dumps({**QP, "b": ["one", 1.0]}), "entries must be numbers"),
    "wrong_shape": (json.dumps({**QP, "F": [[0.0, 1.0]]}), "F: shape"),
    "not_pd": (json.dumps({**QP, "H": [[-1.0]]}), "positive definite"),
    "box": (json.dumps({**QP, "theta_min": [2.0]}), "theta_min"),
    "non_finite": (json.dumps({**QP, "b": [1e400, 1.0]}), "finite"),
}

# Bad empc eval inputs -------------------------------------------------------------------------------------
EVAL_CSVS = {
    "text": ("X_u,v_prev,X_ref\n0,0,0\n1,a,0\n", "line 3: v_prev = 'a': must be a number"),
    "columns": ("0,0\n", "line 1 has 2 columns, must have 3 (X_u,v_prev,X_ref)"),
    "nan": ("0,nan,0\n", "line 1: v_prev = nan: not finite, must be a finite number"),
    "binary": (GARBAGE, "not a UTF-8 text file"),
}


def write(folder: Path, name: str, content) -> Path:
    f = folder / name
    if isinstance(content, bytes):
        f.write_bytes(content)
    else:
        f.write_text(content)
    return f


def files_in(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*")) if folder.exists() else []


def check(argv, capsys, out: Path | None = None, fragment: str = ""):
    """Run the CLI in-process; assert status 2, one ``lgcf: error:`` line, no traceback, nothing written."""
    before = files_in(out) if out is not None else []
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse
        code = exc.code
    captured = capsys.readouterr()
    err = captured.err
    assert code == 2, (argv, code, err)
    assert err.startswith("lgcf: error: "), err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert "Traceback" not in err
    assert fragment in err, (fragment, err)
    if out is not None:
        assert files_in(out) == before, files_in(out)


def test_every_command_is_covered():
    """A new command must get bad-input cases here: the list is compared with ``lgcf --help``."""
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert set(sub.choices) == {"info", "simulate", "replay", "export", "compare", "reproduce", "drive", "empc", "mpqp",
                                "sweep", "design"}


DESIGN_SPEC = 'paths = ["3"]\n[requirements]\nmax_error_m = 0.5\n[variables]\ncontroller = ["pi"]\n'


@pytest.mark.parametrize("config", sorted(CONFIGS))
def test_bad_design_base_file(tmp_path, capsys, config):
    """The same bad parameter files as a design spec's ``base``."""
    content, fragment = CONFIGS[config]
    write(tmp_path, "bad.toml", content)
    spec = write(tmp_path, "d.toml", 'base = "bad.toml"\n' + DESIGN_SPEC)
    check(["design", spec, "--out", tmp_path / "out"], capsys, tmp_path, fragment)


def test_design_output_folder_that_is_a_file(tmp_path, capsys):
    f = write(tmp_path, "taken", "keep me")
    spec = write(tmp_path, "d.toml", DESIGN_SPEC)
    check(["design", spec, "--out", f], capsys, tmp_path, "taken")
    assert f.read_text() == "keep me"


@pytest.mark.parametrize("config", sorted(CONFIGS))
@pytest.mark.parametrize("command", sorted(CONFIG_COMMANDS))
def test_bad_config_files(tmp_path, capsys, command, config):
    content, fragment = CONFIGS[config]
    f = write(tmp_path, "bad.toml", content)
    out = tmp_path / "out"
    argv = [a.format(out=out) for a in CONFIG_COMMANDS[command]]
    check([*argv, "--config", f], capsys, out, fragment)
    assert not out.exists()


@pytest.mark.parametrize("config", sorted(CONFIGS))
def test_bad_sweep_base_file(tmp_path, capsys, config):
    """The same bad parameter files as a sweep scenario's ``base``."""
    content, fragment = CONFIGS[config]
    write(tmp_path, "bad.toml", content)
    scenario = write(tmp_path, "s.toml", 'base = "bad.toml"\nruns = 2\n')
    check(["sweep", scenario, "--out", tmp_path / "out"], capsys, tmp_path, fragment)


@pytest.mark.parametrize("command", sorted(CONFIG_COMMANDS))
def test_config_that_is_missing(tmp_path, capsys, command):
    out = tmp_path / "out"
    argv = [a.format(out=out) for a in CONFIG_COMMANDS[command]]
    check([*argv, "--config", tmp_path / "missing.toml"], capsys, out, "missing.toml")


@pytest.mark.parametrize("command", sorted(CONFIG_COMMANDS))
def test_config_that_is_a_folder(tmp_path, capsys, command):
    out = tmp_path / "out"
    argv = [a.format(out=out) for a in CONFIG_COMMANDS[command]]
    (tmp_path / "folder.toml").mkdir()
    check([*argv, "--config", tmp_path / "folder.toml"], capsys, out, "folder.toml: cannot read (a folder, not a file)")
    assert not out.exists()


@pytest.mark.parametrize("case", sorted(PATH_CSVS))
def test_bad_path_csv(tmp_path, capsys, case):
    content, fragment = PATH_CSVS[case]
    f = write(tmp_path, "path.csv", content)
    out = tmp_path / "out"
    check(["simulate", "--path", f, "--out", out], capsys, out, fragment)
    assert not out.exists()


def test_path_csv_that_is_a_folder_or_missing(tmp_path, capsys):
    (tmp_path / "dir.csv").mkdir()
    out = tmp_path / "out"
    check(["simulate", "--path", tmp_path / "dir.csv", "--out", out], capsys, out, "dir.csv")
    check(["simulate", "--path", tmp_path / "none.csv", "--out", out], capsys, out, "none.csv")


@pytest.mark.parametrize("case", sorted(PROFILE_CSVS))
def test_bad_speed_profile_csv(tmp_path, capsys, case):
    content, fragment = PROFILE_CSVS[case]
    f = write(tmp_path, "profile.csv", content)
    out = tmp_path / "out"
    check(["drive", "--speed-profile", f, "--duration", "0.01", "--out", out], capsys, out, fragment)


@pytest.mark.parametrize("case", sorted(MPQP_FILES))
def test_bad_mpqp_file(tmp_path, capsys, case):
    content, fragment = MPQP_FILES[case]
    f = write(tmp_path, "qp.json", content)
    out = tmp_path / "out"
    out.mkdir()
    check(["mpqp", "solve", f, "--out", out / "law.npz"], capsys, out, fragment)


def test_mpqp_file_missing(tmp_path, capsys):
    check(["mpqp", "solve", tmp_path / "none.json"], capsys, tmp_path, "none.json")


@pytest.mark.parametrize("case", sorted(EVAL_CSVS))
def test_bad_empc_eval_input(tmp_path, capsys, case):
    content, fragment = EVAL_CSVS[case]
    f = write(tmp_path, "p.csv", content)
    out = tmp_path / "out"
    out.mkdir()
    check(["empc", "eval", "--axis", "crane", "--input", f, "--output", out / "u.csv"], capsys, out, fragment)


BAD_ARGS = {
    "no_command": ([], "required"),
    "unknown_command": (["frobnicate"], "invalid choice"),
    "simulate_path": (["simulate", "--path", "5", "--out", "{out}"], "path = '5'"),
    "simulate_controller": (["simulate", "--controller", "pid", "--out", "{out}"], "invalid choice"),
    "simulate_fidelity": (["simulate", "--fidelity", "full", "--out", "{out}"], "invalid choice"),
    "simulate_seed_text": (["simulate", "--seed", "x", "--out", "{out}"], "--seed = 'x': wrong type, must be an integer in [0, 9223372036854775807]"),
    "simulate_seed_negative": (["simulate", "--seed", "-1", "--out", "{out}"], "seed = -1"),
    "simulate_unknown_option": (["simulate", "--speed", "3", "--out", "{out}"], "unrecognized arguments"),
    "reproduce_workers": (["reproduce", "--workers", "0", "--out", "{out}"], "--workers = 0: out of range, must be an integer in [1, 1024]"),
    "reproduce_seed": (["reproduce", "--seed", "-2", "--out", "{out}"], "seed = -2"),
    "reproduce_controller": (["reproduce", "--controllers", "pid", "--out", "{out}"], "invalid choice"),
    "drive_duration_zero": (["drive", "--duration", "0", "--out", "{out}"], "--duration = 0.0"),
    "drive_duration_nan": (["drive", "--duration", "nan", "--out", "{out}"], "--duration = nan"),
    "drive_duration_long": (["drive", "--duration", "1e9", "--out", "{out}"], "--duration"),
    "drive_load_torque": (["drive", "--load-torque", "inf", "--duration", "0.01", "--out", "{out}"], "--load-torque"),
    "drive_speed_nan": (["drive", "--speed", "nan", "--duration", "0.01", "--out", "{out}"], "speed = nan"),
    "drive_speed_high": (["drive", "--speed", "9", "--duration", "0.01", "--out", "{out}"], "speed = 9.0: out of range"),
    "drive_profile": (["drive", "--speed-profile", "sine", "--out", "{out}"], "--speed-profile = 'sine'"),
    "drive_profile_missing": (["drive", "--speed-profile", "{out}/none.csv", "--duration", "0.01"], "none.csv"),
    "drive_axis": (["drive", "--axis", "hoist", "--out", "{out}"], "invalid choice"),
    "drive_pwm": (["drive", "--pwm", "sine", "--out", "{out}"], "invalid choice"),
    "empc_no_sub": (["empc"], "required"),
    "empc_axis": (["empc", "build", "--axis", "hoist"], "invalid choice"),
    "empc_no_axis": (["empc", "build"], "required"),
    "empc_samples": (["empc", "verify", "--axis", "crane", "--samples", "0"], "argument --samples: '0': must be an integer >= 1"),
    "empc_seed": (["empc", "verify", "--axis", "crane", "--seed", "-1"], "--seed = -1: out of range, must be an integer in [0, 9223372036854775807]"),
    "empc_eval_missing": (["empc", "eval", "--axis", "crane", "--input", "{out}/none.csv", "--output",
                           "{out}/u.csv"], "none.csv"),
    "empc_plot_reference": (["empc", "plot", "--axis", "crane", "--out", "{out}/s.png", "--reference", "99"],
                            "--reference = 99.0"),
    "empc_plot_reference_nan": (["empc", "plot", "--axis", "crane", "--out", "{out}/s.png", "--reference", "nan"],
                                "--reference = nan"),
    "empc_plot_window": (["empc", "plot", "--axis", "crane", "--out", "{out}/s.png", "--window", "-1"],
                         "--window = -1.0"),
    "empc_plot_window_nan": (["empc", "plot", "--axis", "crane", "--out", "{out}/s.png", "--window", "nan"],
                             "--window = nan"),
    "mpqp_no_sub": (["mpqp"], "required"),
    "mpqp_no_file": (["mpqp", "solve"], "required"),
    "sweep_no_file": (["sweep"], "required"),
    "sweep_missing": (["sweep", "{out}/none.toml", "--out", "{out}/s"], "none.toml: no such file"),
    "sweep_workers": (["sweep", "{out}/none.toml", "--workers", "-1"], "--workers = -1: out of range, must be an integer in [1, 1024]"),
    "sweep_runs": (["sweep", "{out}/none.toml", "--runs", "1.5"], "--runs = 1.5: must be an integer in [1, 1000000]"),
    "design_no_file": (["design"], "required"),
    "design_missing": (["design", "{out}/none.toml", "--out", "{out}/d"], "none.toml: no such file"),
    "design_workers": (["design", "{out}/none.toml", "--workers", "0"], "--workers = 0: out of range, must be an integer in [1, 1024]"),
    "design_search": (["design", "{out}/none.toml", "--search", "random"], "invalid choice: 'random'"),
    "export_no_file": (["export"], "required"),
    "export_missing": (["export", "{out}/none.npz"], "none.npz: no such file"),
    "export_format": (["export", "{out}/none.npz", "--format", "xls"], "--format = 'xls': must be one of csv, mat"),
    "compare_no_file": (["compare"], "required"),
    "replay_no_file": (["replay"], "required"),
    "replay_missing": (["replay", "{out}/none.csv", "--out", "{out}/r"], "none.csv: no such file"),
    "compare_missing": (["compare", "{out}/a.npz", "{out}/b.npz", "--out", "{out}/c.html"], "a.npz: no such file"),
}


LOG_HEAD = '# lgcf packet log, format = 1\n# controller = "pi"\n# estimator = "hold"\n# params = {}\n'
LOG_ROWS = "arrival_s,stream,sample_s,value_0,value_1,value_2,value_3,value_4,value_5\n0,start,0,0,0,0,0,,\n"
AXES_ROW = "0.0,axes,0.0,0,0,0,0,nan,1\n"
LOGS = {
    "binary": (GARBAGE, "not a UTF-8 text file"),
    "not_a_log": ("t,x,y\n0,0,0\n", "not an lgcf packet log"),
    "format": (LOG_HEAD.replace("format = 1", "format = 2") + LOG_ROWS, "format = 2, must be 1"),
    "header_not_json": (LOG_HEAD.replace('"pi"', "pi") + LOG_ROWS, "header value 'pi' is not JSON"),
    "no_controller": (LOG_HEAD.replace('# controller = "pi"\n', "") + LOG_ROWS, "no 'controller' line"),
    "unknown_controller": (LOG_HEAD.replace('"pi"', '"pid"') + LOG_ROWS + AXES_ROW, "pid"),
    "unknown_estimator": (LOG_HEAD.replace('"hold"', '"oracle"') + LOG_ROWS + AXES_ROW, "oracle"),
    "bad_params": (LOG_HEAD.replace("{}", '{"crane": {"mass_kg": -1}}') + LOG_ROWS + AXES_ROW, "crane.mass_kg = -1"),
    "no_start": (LOG_HEAD + LOG_ROWS.replace(",start,", ",axes,"), "the first row must be the 'start' row"),
    "short_row": (LOG_HEAD + LOG_ROWS + "0.0,axes,0.0,0,0\n", "5 columns, must be 9"),
    "not_a_number": (LOG_HEAD + LOG_ROWS + AXES_ROW.replace("0,0,0,0", "a,0,0,0"), "a time or value is not a number"),
    "unknown_stream": (LOG_HEAD + LOG_ROWS + AXES_ROW.replace("axes", "radar"), "stream 'radar'"),
}


@pytest.mark.parametrize("case", sorted(LOGS))
def test_bad_packet_log(tmp_path, capsys, case):
    content, fragment = LOGS[case]
    log = write(tmp_path, "log.csv", content)
    out = tmp_path / "out"
    out.mkdir()
    check(["replay", log, "--out", out], capsys, out, fragment)


@pytest.mark.parametrize("case", sorted(BAD_ARGS))
def test_bad_arguments(tmp_path, capsys, case):
    argv, fragment = BAD_ARGS[case]
    out = tmp_path / "out"
    out.mkdir()
    check([a.format(out=out) for a in argv], capsys, out, fragment)


OUT_IS_A_FILE = {
    "simulate": ["simulate", "--path", "3", "--out", "{f}"],
    "drive": ["drive", "--duration", "0.01", "--out", "{f}"],
    "reproduce": ["reproduce", "--controllers", "pi", "--out", "{f}"],
    "empc_export_c": ["empc", "export-c", "--axis", "crane", "--out", "{f}"],
    "sweep": ["sweep", "{scenario}", "--out", "{f}", "--workers", "1"],
}


@pytest.mark.parametrize("case", sorted(OUT_IS_A_FILE))
def test_output_folder_that_is_a_file(tmp_path, capsys, case):
    """--out naming an existing file: a one-line error, the file untouched."""
    f = write(tmp_path, "taken", "keep me")
    scenario = write(tmp_path, "s.toml", "path = 3\nruns = 2\n")
    check([a.format(f=f, scenario=scenario) for a in OUT_IS_A_FILE[case]], capsys, tmp_path, "taken")
    assert f.read_text() == "keep me"


@pytest.mark.parametrize("case", sorted(set(OUT_IS_A_FILE) - {"sweep"}))
def test_output_folder_below_a_file(tmp_path, capsys, case):
    """--out taken/sub, taken a file: refused before any work, naming the file."""
    f = write(tmp_path, "taken", "keep me")
    argv = [a.format(f=f / "sub") for a in OUT_IS_A_FILE[case]]
    check(argv, capsys, tmp_path, f"{f} exists and is not a folder")
    assert f.read_text() == "keep me"


def test_python_api_refuses_an_output_folder_that_is_a_file(tmp_path):
    f = write(tmp_path, "taken", "keep me")
    with pytest.raises(LgcfError, match="taken: exists and is not a folder"):
        reproduce(f, controllers=("pi",), workers=1, progress=False)
    with pytest.raises(LgcfError, match="taken: exists and is not a folder"):
        export_c(None, f, "x")  # refused before the law is looked at
    assert files_in(tmp_path) == ["taken"] and f.read_text() == "keep me"


OUT_IN_MISSING_FOLDER = {
    "empc_eval": ["empc", "eval", "--axis", "crane", "--input", "{p}", "--output", "{no}/u.csv"],
    "empc_export_qp": ["empc", "export-qp", "--axis", "crane", "--out", "{no}/qp.json"],
    "empc_plot": ["empc", "plot", "--axis", "crane", "--out", "{no}/s.png"],
    "mpqp_solve": ["mpqp", "solve", "{qp}", "--out", "{no}/law.npz"],
}


@pytest.mark.parametrize("case", sorted(OUT_IN_MISSING_FOLDER))
def test_output_file_in_a_missing_folder(tmp_path, capsys, case):
    """Not bad input: the folder is created (as by every lgcf writer), the file written whole, no temp left."""
    p = write(tmp_path, "p.csv", "0,0,0\n")
    qp = write(tmp_path, "qp.json", json.dumps(QP))
    argv = [a.format(p=p, qp=qp, no=tmp_path / "no" / "deeper") for a in OUT_IN_MISSING_FOLDER[case]]
    assert main([str(a) for a in argv]) == 0
    assert capsys.readouterr().err == ""
    written = Path(argv[-1])
    assert files_in(tmp_path / "no") == ["deeper", f"deeper/{written.name}"] and written.stat().st_size > 0


@pytest.mark.parametrize("case", sorted(OUT_IN_MISSING_FOLDER))
def test_output_file_below_a_file(tmp_path, capsys, monkeypatch, case):
    """A file where the output's folder should be: one line naming it, before any work (no mpQP solve)."""
    monkeypatch.setattr(lgcf.mpqp.solver, "solve_mpqp", lambda problem: pytest.fail("solved before checking --out"))
    p = write(tmp_path, "p.csv", "0,0,0\n")
    qp = write(tmp_path, "qp.json", json.dumps(QP))
    f = write(tmp_path, "taken", "keep me")
    argv = [a.format(p=p, qp=qp, no=f) for a in OUT_IN_MISSING_FOLDER[case]]
    check(argv, capsys, tmp_path, f"{f} exists and is not a folder")
    assert f.read_text() == "keep me"


@pytest.mark.parametrize("case", sorted(OUT_IN_MISSING_FOLDER))
def test_output_file_that_is_a_folder(tmp_path, capsys, monkeypatch, case):
    monkeypatch.setattr(lgcf.mpqp.solver, "solve_mpqp", lambda problem: pytest.fail("solved before checking --out"))
    p = write(tmp_path, "p.csv", "0,0,0\n")
    qp = write(tmp_path, "qp.json", json.dumps(QP))
    argv = [a.format(p=p, qp=qp, no=tmp_path / "no") for a in OUT_IN_MISSING_FOLDER[case]]
    Path(argv[-1]).mkdir(parents=True)
    check(argv, capsys, tmp_path, "is a folder, must name a file")


def test_unexpected_os_error_is_one_line(tmp_path, capsys, monkeypatch):
    """main's last line of defence: an OSError from writing (here a full disk) is one line, status 2."""

    def full(path, text):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(lgcf.fileio, "atomic_write_text", full)
    p = write(tmp_path, "p.csv", "0,0,0\n")
    check(["empc", "eval", "--axis", "crane", "--input", p, "--output", tmp_path / "out" / "u.csv"], capsys,
          tmp_path, "u.csv: No space left on device")


def test_sweep_with_a_binary_path_file(tmp_path, capsys):
    write(tmp_path, "g.csv", GARBAGE)
    scenario = write(tmp_path, "s.toml", 'path = "g.csv"\nruns = 2\n')
    check(["sweep", scenario, "--out", tmp_path / "out"], capsys, tmp_path, "g.csv")


# Result files ---------------------------------------------------------------------------------------------


def _result(tmp_path) -> Path:
    r = SimulationResult({"t_s": np.arange(3.0)}, {"path": "x"}, {"max_error_m": 0.1})
    return r.save(tmp_path / "r.npz")


DAMAGES = {k: k for k in ("truncated", "garbage", "empty", "wrong_version", "no_meta", "folder")}


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_bad_result_files(tmp_path, damage):
    good = _result(tmp_path)
    bad = tmp_path / "bad.npz"
    if damage == "truncated":
        bad.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    elif damage == "garbage":
        bad.write_bytes(GARBAGE)
    elif damage == "empty":
        bad.write_bytes(b"")
    elif damage == "wrong_version":
        with open(bad, "wb") as fh:
            np.savez(fh, meta=np.array(json.dumps({"format_version": 99, "meta": {}})))
    elif damage == "no_meta":
        with open(bad, "wb") as fh:
            np.savez(fh, signal__t_s=np.arange(3.0))
    else:
        bad.mkdir()
    with pytest.raises(LgcfError) as exc:
        load_result(bad)
    assert str(bad) in str(exc.value) and "\n" not in str(exc.value)
    if damage == "wrong_version":
        assert "format_version = 99" in str(exc.value)
    assert load_result(good).metrics == {"max_error_m": 0.1}


@pytest.mark.parametrize("damage", ["garbage", "empty", "wrong_version", "results_file"])
def test_bad_explicit_law_files(tmp_path, damage):
    bad = tmp_path / "law.npz"
    if damage == "garbage":
        bad.write_bytes(GARBAGE)
    elif damage == "empty":
        bad.write_bytes(b"")
    elif damage == "wrong_version":
        with open(bad, "wb") as fh:
            np.savez(fh, meta=np.array(json.dumps({"file_version": 99})))
    else:
        bad = _result(tmp_path)
    with pytest.raises(LgcfError) as exc:
        ExplicitLaw.load(bad)
    assert str(bad) in str(exc.value) and "\n" not in str(exc.value)


# Through the real console script --------------------------------------------------------------------------


def _script(*argv, cwd):
    script = Path(sys.executable).with_name("lgcf")
    return subprocess.run([str(script), *map(str, argv)], capture_output=True, text=True, cwd=cwd, timeout=120)


@pytest.mark.slow
def test_console_script_bad_config_and_bad_path(tmp_path):
    cfg = write(tmp_path, "bad.toml", CONFIGS["out_of_range"][0])
    csv_file = write(tmp_path, "p.csv", PATH_CSVS["non_monotonic"][0])
    for argv in (["simulate", "--config", cfg, "--out", "o"], ["simulate", "--path", csv_file, "--out", "o"],
                 ["simulate", "--seed", "zero"]):
        proc = _script(*argv, cwd=tmp_path)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.startswith("lgcf: error: ") and proc.stderr.count("\n") == 1
        assert "Traceback" not in proc.stderr and proc.stdout == ""
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_console_script_bad_sweep_scenario(tmp_path):
    f = write(tmp_path, "s.toml", '[distributions."crane.mass_kg"]\nkind = "uniform"\nlow = 2\nhigh = 1\n')
    proc = _script("sweep", f, "--out", "o", cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert proc.stderr.startswith('lgcf: error: ') and 'distributions."crane.mass_kg"' in proc.stderr
    assert not (tmp_path / "o").exists()
