"""The command line answers at once: building the parser, ``lgcf --help``, every ``lgcf CMD --help`` and
``lgcf info`` import neither numba nor the engine; importing lgcf compiles nothing; a command that compiles
says so in one line on stderr (its JSON on stdout untouched), and bad input is refused before anything
compiles. Each check runs in a process of its own, the cold ones with empty numba and lgcf caches."""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from lgcf.cli import build_parser
from lgcf.jit import COMPILE_NOTE

# what building the parser must not import: numba, the libraries of the work, the engine and the controllers
HEAVY = ("numba", "llvmlite", "scipy", "matplotlib", "lgcf.jit", "lgcf.sim", "lgcf.studies", "lgcf.position.base",
         "lgcf.mpqp", "lgcf.plant", "lgcf.drive")

# runs main() on each argument list in turn (SystemExit of --help caught), then writes sys.modules to argv[1]
PROBE = """
import json, sys
from lgcf.cli import main
for argv in json.loads(sys.argv[2]):
    try:
        main(argv)
    except SystemExit:
        pass
open(sys.argv[1], "w").write(json.dumps(sorted(sys.modules)))
"""


def leaf_commands(parser, prefix=()):
    """The command words of every command and command group (``empc``, ``empc build``, ...)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield (*prefix, name)
                yield from leaf_commands(sub, (*prefix, name))


def heavy_modules(modules) -> list[str]:
    return [m for m in modules if any(m == h or m.startswith(h + ".") for h in HEAVY)]


def cold_env(tmp_path: Path) -> dict:
    """The environment of a first run after an install: empty numba and explicit-law caches."""
    for name in ("numba", "lgcf"):
        (tmp_path / name).mkdir(exist_ok=True)
    return {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"), "LGCF_CACHE_DIR": str(tmp_path / "lgcf")}


def compiled_files(tmp_path: Path) -> list[Path]:
    return sorted((tmp_path / "numba").rglob("*.nb[ic]"))


def test_the_parser_every_help_and_info_import_neither_numba_nor_the_engine(tmp_path):
    commands = [["--help"], *([*words, "--help"] for words in leaf_commands(build_parser())), ["info"],
                ["info", "--json"]]
    assert ["simulate", "--help"] in commands and ["empc", "build", "--help"] in commands
    out = tmp_path / "modules.json"
    proc = subprocess.run([sys.executable, "-c", PROBE, str(out), json.dumps(commands)], capture_output=True,
                          text=True, env=cold_env(tmp_path), cwd=tmp_path)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert "usage: lgcf simulate" in proc.stdout and "crane.a_max_mps2" in proc.stdout
    modules = json.loads(out.read_text())
    assert "lgcf.cli.simulate" in modules and "lgcf.params" in modules  # the probe saw the commands
    assert heavy_modules(modules) == []
    assert compiled_files(tmp_path) == []


def test_the_check_sees_a_heavy_import():
    assert heavy_modules(["lgcf.cli", "numba.core", "lgcf.sim.closed_loop", "lgcf.simple"]) == [
        "numba.core", "lgcf.sim.closed_loop"]


def test_importing_every_module_compiles_nothing(tmp_path):
    code = ("import pkgutil, lgcf, importlib\n"
            "for m in pkgutil.walk_packages(lgcf.__path__, 'lgcf.'):\n"
            "    if m.name != 'lgcf.__main__':  # the program itself\n"
            "        importlib.import_module(m.name)\n"
            "import lgcf.jit, lgcf.sim.closed_loop as cl\n"
            "print(lgcf.jit.compile_note.given, cl.closed_loop_chunk.dispatcher.signatures)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=cold_env(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False", "[]"] and compiled_files(tmp_path) == []


@pytest.mark.slow
def test_a_first_run_says_it_compiles_in_one_line_and_bad_input_compiles_nothing(tmp_path):
    env = cold_env(tmp_path)

    def lgcf(*argv):
        return subprocess.run([sys.executable, "-m", "lgcf", *argv], capture_output=True, text=True, env=env,
                              cwd=tmp_path)

    for argv in (["simulate", "--path", "9"], ["simulate", "--fault", "vision_dropout:start_s=-1"],
                 ["drive", "--duration", "0"]):
        bad = lgcf(*argv, "--out", str(tmp_path / "bad"))
        assert bad.returncode == 2 and bad.stderr.startswith("lgcf: error: ") and bad.stderr.count("\n") == 1
    assert compiled_files(tmp_path) == [] and not (tmp_path / "bad").exists()
    first = lgcf("simulate", "--json", "--out", str(tmp_path / "first"))
    assert first.returncode == 0 and first.stderr == f"lgcf: {COMPILE_NOTE}\n"
    assert json.loads(first.stdout)["constraint_violations"] == 0
    assert compiled_files(tmp_path) != []
    again = lgcf("simulate", "--json", "--out", str(tmp_path / "again"))
    assert again.returncode == 0 and again.stderr == ""
    assert json.loads(again.stdout)["max_error_m"] == json.loads(first.stdout)["max_error_m"]
