"""Fuzzing the CLI with mutated inputs: CSV paths, parameter files, fault specs, sweep scenarios, design specs,
mpQP files.

Each mutated input is fed to :func:`lgcf.cli.main` in-process. Whatever it is, the command must end with
status 0 or 2, never print a traceback or an exception's type, print exactly one line on stderr when it
fails, and leave no file in its output folder when it fails. The work budget is lowered so that a mutation
asking for a long run is refused quickly (status 2), as any over-budget run is.

Seeded (``derandomize``) and bounded: about 200 cases, under a minute. ``pytest tests/test_fuzz.py
--fuzz-long`` runs 20000 random cases per input kind, without a deadline (docs/limits.md).

The installed console script is fuzzed too (:mod:`fuzzing`): a seeded case of every input class (options,
parameter files, design specs, path CSVs, resume state, the law cache, fault specs, sensor and bridge
parameters), each in its own process with a time limit, its success output checked as well as its failures;
``benchmarks/fuzz.py --minutes 30`` runs them for long.
"""

import json
import os
import random
import re
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzing import CLASSES, Templates, make_case, run_case
from lgcf.cli import main

LONG = os.environ.get("LGCF_FUZZ_LONG") == "1"  # the fuzz-long profile of tests/conftest.py is loaded


def fuzz(examples: int):
    """Settings of one fuzz target: ``examples`` cases in CI, the fuzz-long profile's count on demand."""
    if LONG:
        return settings(suppress_health_check=list(HealthCheck))
    return settings(max_examples=examples, derandomize=True, deadline=None, database=None,
                    suppress_health_check=list(HealthCheck))


TOKENS = ["0", "1", "-1", "-0", "0.5", "1e300", "1e-300", "1e400", "nan", "inf", "1_0", "9" * 30, '"x"', "'x'",
          "true", "[", "]", "[[", "{", "}", ",", "=", ":", ".", "\n", "#", "\x00", "\ufeff", "é", " ", "\t", '"',
          "[[faults]]", "kind", "start_s", "duration_s", "axis", "trolley", "runs", "path", "[" * 80]


@st.composite
def mutated(draw, seed: str) -> str:
    """``seed`` with up to six insertions, deletions or replacements of tokens or random text."""
    text = seed
    for _ in range(draw(st.integers(0, 6))):
        op = draw(st.sampled_from(("insert", "delete", "replace")))
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(1, 8)))
        token = "" if op == "delete" else draw(st.sampled_from(TOKENS) | st.text(max_size=4))
        text = text[:i] + token + text[i if op == "insert" else j:]
    return text


EXCEPTION_NAME = re.compile(r"\b[A-Z]\w*(Error|Exception)\b|Traceback")
PATH = "t,x,y\n0,0,0\n0.5,0.2,0.1\n1,0.4,0.2\n1.5,0.5,0.3\n2,0.5,0.3\n"


def run_cli(argv, capsys, out: Path) -> None:
    """Run the CLI; assert the promises of the module docstring."""
    capsys.readouterr()
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse
        code = exc.code
    err = capsys.readouterr().err
    assert code in (0, 2), (argv, code, err)
    assert not EXCEPTION_NAME.search(err), err
    if code:
        assert err.startswith("lgcf: error: ") and err.count("\n") == 1, err
        assert not out.exists() or not any(out.rglob("*")), sorted(out.rglob("*"))


@pytest.fixture
def budget(monkeypatch):
    """A work budget that refuses any run longer than a few seconds of path."""
    monkeypatch.setenv("LGCF_MAX_WORK", "2e4")


def _folder(text: str, name: str) -> tuple[Path, Path, tempfile.TemporaryDirectory]:
    tmp = tempfile.TemporaryDirectory()
    folder = Path(tmp.name)
    (folder / name).write_bytes(text.encode("utf-8", "surrogatepass"))
    (folder / "p.csv").write_text(PATH)
    return folder / name, folder / "out", tmp


@pytest.mark.slow
@fuzz(60)
@given(text=mutated(PATH))
def test_fuzz_csv_paths(capsys, budget, text):
    f, out, tmp = _folder(text, "path.csv")
    with tmp:
        run_cli(["simulate", "--path", f, "--out", out], capsys, out)


PARAMS = ("[crane]\nmass_kg = 12000\ngear_ratio = 10\n[crane.motor]\nrated_current_a = 63\n[position_loop]\n"
          "Ts = 0.005\n[position_loop.crane.mpc]\nprediction_horizon = 12\ncontrol_horizon = 2\n"
          "q_state = [1e-5, 1e-5]\n[sensors]\ndrive_period_s = 1e-4\nvision_period_s = 0.05\n")


@fuzz(80)
@given(text=mutated(PARAMS))
def test_fuzz_parameter_files(capsys, budget, text):
    f, out, tmp = _folder(text, "params.toml")
    with tmp:
        run_cli(["info", "--config", f], capsys, out)


FAULTS = ("vision_dropout:start_s=0.5,duration_s=0.5", "vision_outlier:start_s=1,magnitude_m=0.3,axis=trolley",
          "vision_freeze:start_s=0.2,duration_s=1", "rover_overrun:start_s=0.5,duration_s=0.5,accel_mps2=1,axis=crane",
          "motor_failure:start_s=1,axis=trolley,motor=1")


@fuzz(40)
@given(spec=st.sampled_from(FAULTS).flatmap(mutated))
def test_fuzz_fault_specs(capsys, budget, spec):
    _, out, tmp = _folder("", "unused")
    with tmp:
        run_cli(["simulate", "--path", Path(tmp.name) / "p.csv", "--fault", spec, "--out", out], capsys, out)


SCENARIO = ('path = "p.csv"\ncontroller = "pi"\nruns = 2\nseed = 1\n[distributions."crane.mass_kg"]\n'
            'kind = "uniform_rel"\nlow = -0.1\nhigh = 0.1\n[[faults]]\nkind = "vision_dropout"\nstart_s = 0.5\n'
            "duration_s = 0.5\n")


@pytest.mark.slow
@fuzz(12)
@given(text=mutated(SCENARIO))
def test_fuzz_sweep_scenarios(capsys, budget, text):
    f, out, tmp = _folder(text, "scenario.toml")
    with tmp:
        run_cli(["sweep", f, "--runs", "2", "--workers", "1", "--json", "--out", out], capsys, out)


DESIGN = ('paths = ["p.csv"]\nseeds = [0]\nsearch = "grid"\n[requirements]\nmax_error_m = 0.5\n[variables]\n'
          'controller = ["pi", "lqi"]\n"sensors.vision_delay_samples" = [0, 1]\n[costs]\ncontroller = [0, 1]\n')


@pytest.mark.slow
@fuzz(12)
@given(text=mutated(DESIGN))
def test_fuzz_design_specs(capsys, budget, text):
    f, out, tmp = _folder(text, "spec.toml")
    with tmp:
        run_cli(["design", f, "--workers", "1", "--json", "--out", out], capsys, out)


QP = json.dumps({"H": [[2.0, 0.0], [0.0, 1.0]], "F": [[1.0, 0.0]], "A": [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]],
                 "b": [1.0, 1.0, 2.0], "S": [[1.0], [0.0], [0.0]], "theta_min": [-1.0], "theta_max": [1.0]})


@fuzz(60)
@given(text=mutated(QP))
def test_fuzz_mpqp_files(capsys, budget, text):
    f, out, tmp = _folder(text, "qp.json")
    with tmp:
        run_cli(["mpqp", "solve", f, "--json", "--out", out / "law.npz"], capsys, out)


@pytest.fixture(scope="module")
def templates(tmp_path_factory):
    """The complete sweep and the law cache the damaged-state classes start from, made once by the command."""
    return Templates(tmp_path_factory.mktemp("fuzz-templates"))


@pytest.mark.slow
@pytest.mark.parametrize("cls", sorted(CLASSES))
def test_fuzz_the_console_script(cls, templates, tmp_path):
    """One seeded case of the class through ``lgcf`` in a process (kinematic runs: no compilation of the drive
    kernel in the suite), with a time limit; every promise of :mod:`fuzzing` kept."""
    case = make_case(cls, random.Random(f"suite-{cls}"), tmp_path, True, templates)
    assert run_case(case, timeout_s=60) == [], (case.argv, case.label)
