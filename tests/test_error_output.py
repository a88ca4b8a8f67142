"""Bad input and failed writes print exactly one line on stderr from the real console script (docs/reliability.md,
"Errors and exit statuses"): no library warning with its source line, no progress text around the line, and a
write error names its file or output folder."""

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(sys.executable).parent / "lgcf"
FILE_SIZE_LIMIT = 16 * 1024  # bytes: the run files fit, a study's figures do not


def lgcf(args, cwd: Path, file_size_limit: int | None = None) -> tuple[int, str, str]:
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (file_size_limit, file_size_limit))

    p = subprocess.run([str(SCRIPT), *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=300,
                       env={k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"},
                       preexec_fn=limit if file_size_limit else None)
    return p.returncode, p.stdout, p.stderr


def one_error_line(code: int, err: str, fragment: str) -> None:
    assert code == 2, err
    assert err.startswith("lgcf: error: ") and err.count("\n") == 1 and err.endswith("\n"), err
    assert "\r" not in err and fragment in err, err


def test_a_numpy_warning_inside_a_refused_mpqp_solve_is_not_shown(tmp_path):
    """An mpQP whose numbers overflow inside the solver (a RuntimeWarning in mpqp/geometry.py) and that has no
    full-dimensional region: the one error line only; with --debug the warning is shown."""
    qp = {"H": [[1.0]], "F": [[0.0]], "A": [[1.0], [-1.0]], "b": [1.0, 1.0], "S": [[0.0], [0.0]],
          "theta_min": [-1e300], "theta_max": [1e300]}
    (tmp_path / "qp.json").write_text(json.dumps(qp))
    code, out, err = lgcf(["mpqp", "solve", "qp.json", "--out", "law.npz"], tmp_path)
    one_error_line(code, err, "no full-dimensional critical region")
    assert out == "" and sorted(p.name for p in tmp_path.iterdir()) == ["qp.json"]
    code, _, err = lgcf(["--debug", "mpqp", "solve", "qp.json"], tmp_path)
    assert code == 2 and "RuntimeWarning" in err


@pytest.mark.parametrize(("args", "fragment"), [
    (["design", "tiny.toml", "--out", "d", "--workers", "1"], "d: cannot write the output files (File too large)"),
    (["sweep", "sweep.toml", "--out", "s", "--workers", "1"], "s: cannot write the output files (File too large)"),
    (["reproduce", "--controllers", "pi", "--out", "r", "--workers", "1"], "r/runs/"),
])
def test_a_study_that_cannot_write_prints_its_error_line_alone_naming_the_file(tmp_path, args, fragment):
    """A file size limit (as a full disk: the write fails without a file name) after the study's runs: one line
    naming the output folder or the file, no progress text before or after it."""
    (tmp_path / "tiny.toml").write_text('fidelity = "kinematic"\npaths = ["3"]\nseeds = [0]\nsearch = "grid"\n\n'
                                        '[requirements]\nmax_error_m = 10.0\n\n[variables]\n'
                                        'controller = ["pi", "lqi"]\n')
    (tmp_path / "sweep.toml").write_text('path = "3"\ncontroller = "pi"\nfidelity = "kinematic"\nruns = 2\nseed = 1\n')
    code, out, err = lgcf(args, tmp_path, FILE_SIZE_LIMIT)
    one_error_line(code, err, fragment)
    assert out == ""
    assert not any(p.name.startswith(".") for p in tmp_path.rglob("*"))


def test_a_single_output_file_that_cannot_be_written_is_named(tmp_path):
    code, _, err = lgcf(["empc", "export-qp", "--axis", "crane", "--out", "qp.json"], tmp_path, 1024)
    one_error_line(code, err, "qp.json: File too large")
    assert list(tmp_path.iterdir()) == []
