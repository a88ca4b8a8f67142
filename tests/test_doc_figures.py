"""Documented figures that a cheap rerun reproduces (kinematic runs, explicit-law builds), each compared with
the figure as printed: the measured value must round to it, within half a unit of its last printed digit. A
change that moves one of these figures fails here until the document moves with it."""

import re
from functools import cache
from pathlib import Path

import pytest

from lgcf.params import FacilityParams
from lgcf.position.formulation import paper_literal
from lgcf.position.registry import make_controller
from lgcf.sim.api import simulate

DOCS = Path(__file__).resolve().parents[1] / "docs"
PATHS = (1, 2, 3, 4)
NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e-?\d+)?")


def rows(doc: str, first_cell: str) -> list[list[str]]:
    """The cells of every table row of ``docs/doc`` whose first cell is ``first_cell`` (bold marks dropped)."""
    out = []
    for line in (DOCS / doc).read_text().splitlines():
        cells = [c.strip().replace("**", "") for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells[0] == first_cell:
            out.append(cells[1:])
    assert out, f"{doc}: no table row '{first_cell}'"
    return out


def printed_numbers(cell: str) -> list[str]:
    return NUMBER.findall(cell.replace("no ", ""))


def rounds_to(value: float, printed: str) -> bool:
    """Whether ``value`` rounds to the figure ``printed`` (half a unit of its last digit, or of its third
    significant digit in e-notation)."""
    if "e" in printed:
        mantissa, exponent = printed.split("e")
        decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
        return abs(value - float(printed)) <= 0.5 * 10.0 ** (int(exponent) - decimals) * (1 + 1e-9)
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return abs(value - float(printed)) <= 0.5 * 10.0**-decimals * (1 + 1e-9)


@cache
def max_dp(path: int, controller: str) -> float:
    return simulate(path, controller, "kinematic", seed=0).metrics["max_error_m"]


def test_empc_md_kinematic_tracking_row():
    """docs/empc.md, "The default and why": the explicit MPC's and LQI's max dP on paths 1-4 (kinematic)."""
    for first, controller in (("empc, default", "empc"), ("lqi (Eq. 31-34)", "lqi")):
        (cells,) = rows("empc.md", first)
        printed = printed_numbers(cells[0])
        assert len(printed) == 4
        for p, figure in zip(PATHS, printed, strict=True):
            assert rounds_to(max_dp(p, controller), figure), (controller, p, max_dp(p, controller), figure)


def test_assumptions_md_kinematic_default_column():
    """docs/assumptions.md, the kinematic table's default column: the explicit MPC's worst max dP and each
    path's ranking empc / lqi / pi (``lgcf reproduce``, seed 0)."""
    tables = rows("assumptions.md", "empc max dP < 0.2 m on every path")
    assert len(tables) == 2  # drive, then kinematic
    assert rounds_to(max(max_dp(p, "empc") for p in PATHS), printed_numbers(tables[1][0])[0])
    for p in PATHS:
        cell = rows("assumptions.md", f"path {p}: max dP empc < lqi < pi")[1][0]
        for controller, figure in zip(("empc", "lqi", "pi"), printed_numbers(cell), strict=True):
            assert rounds_to(max_dp(p, controller), figure), (p, controller, max_dp(p, controller), figure)


@pytest.mark.parametrize("formulation", ["lgcf, default", "lgcf, paper literal"])
def test_empc_md_region_counts(formulation):
    """docs/empc.md, "Region counts beside the paper's": the explicit laws' critical regions per axis."""
    params = FacilityParams() if formulation.endswith("default") else paper_literal(FacilityParams())
    (cells,) = rows("empc.md", formulation)
    for axis, figure in zip(("crane", "trolley"), cells, strict=True):
        assert make_controller("empc", params, axis).law.n_regions == int(figure), (formulation, axis)


def test_rounding_rule_can_fail():
    assert rounds_to(0.6284, "0.628") and not rounds_to(0.6286, "0.628")
    assert rounds_to(5.514e-07, "5.51e-07") and not rounds_to(5.53e-07, "5.51e-07")
