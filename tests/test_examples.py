"""Every script in examples/ runs to completion."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))
ARGS = {"compare_controllers.py": ["--controllers", "pi", "lqi"],
        "tracking_study.py": ["--seeds", "1", "--paths", "3", "--workers", "1", "--no-budget"],
        "feasibility_study.py": ["--seeds", "1", "--paths", "3", "--workers", "1", "--grid", "small"]}


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(script, tmp_path):
    out = subprocess.run([sys.executable, str(script), *ARGS.get(script.name, [])], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip()
