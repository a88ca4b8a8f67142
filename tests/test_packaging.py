"""Packaging metadata: one version, build requirements that fit the metadata, pinned CI installs."""

import importlib.metadata
import re
import tomllib
from pathlib import Path

import lgcf

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_version_is_written_once_and_installed_as_written():
    project = PYPROJECT["project"]
    assert "version" not in project and "version" in project["dynamic"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "lgcf.__version__"}
    assert re.fullmatch(r"\d+\.\d+\.\d+", lgcf.__version__)
    assert importlib.metadata.version("lgcf") == lgcf.__version__


def test_build_requirements_fit_the_license_metadata():
    """``license = "MIT"`` (an SPDX string, PEP 639) is accepted by setuptools from 77 on."""
    assert isinstance(PYPROJECT["project"]["license"], str)
    (req,) = [r for r in PYPROJECT["build-system"]["requires"] if r.startswith("setuptools")]
    minimum = re.fullmatch(r"setuptools>=(\d+)(\.\d+)*", req)
    assert minimum and int(minimum.group(1)) >= 77


def test_constraints_pin_every_requirement_but_lgcf():
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, version = line.split("==")
            pins[re.sub(r"[-_.]+", "-", name).lower()] = version
    assert "lgcf" not in pins
    wanted = PYPROJECT["project"]["dependencies"] + PYPROJECT["project"]["optional-dependencies"]["test"]
    for req in wanted:
        name = re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9_.-]+", req).group(0)).lower()
        assert re.fullmatch(r"\d+(\.\d+)*", pins[name]), req


def test_ci_lints_then_runs_the_tests_from_a_pinned_install():
    ci = (ROOT / ".ci" / "run").read_text()
    install, lint, tests = ci.index("-c constraints.txt"), ci.index("ruff check"), ci.index("pytest")
    assert install < lint < tests
    assert "src tests examples benchmarks" in ci[lint:tests]
