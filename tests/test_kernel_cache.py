"""A cached kernel is valid only for the sources it was compiled from: editing a kernel that another one
inlines from another file recompiles the other (numba alone would stamp the entry with its own file)."""

import shutil
import subprocess
import sys
from pathlib import Path

import lgcf

CALLER = '''from .jit import kernel
from ._callee import value


@kernel
def caller():
    return value()
'''
CALLEE = '''from .jit import kernel


@kernel(inline="always")
def value():
    return {}
'''


def run(root: Path) -> str:
    code = "from lgcf._caller import caller; print(caller())"
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True, timeout=300,
                         env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(root)})
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_an_edit_in_an_inlined_kernels_file_recompiles_its_caller(tmp_path):
    package = tmp_path / "lgcf"
    shutil.copytree(Path(lgcf.__file__).parent, package, ignore=shutil.ignore_patterns("__pycache__"))
    (package / "_caller.py").write_text(CALLER)
    (package / "_callee.py").write_text(CALLEE.format(1))
    assert run(tmp_path) == "1"
    assert any((package / "__pycache__").glob("_caller.caller-*.nbi"))  # cached
    # the caller's own file is unchanged. The callee's new text is longer: Python's bytecode cache compares a
    # source's size and its modification time in whole seconds, so a text of the old size written within the
    # same second as the first run's import is served as the old bytecode (7 of 10 trials of a bare module)
    (package / "_callee.py").write_text(CALLEE.format(20))
    assert run(tmp_path) == "20"
    assert run(tmp_path) == "20"
