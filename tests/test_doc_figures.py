"""Documented figures that a cheap rerun reproduces (kinematic runs, explicit-law builds, the rover estimator)
or that follow from the parameters, each parsed from the document and compared with the figure as printed:
the measured value must round to it, within half a unit of its last printed digit. A change that moves one
of these figures fails here until the document moves with it. And every table of figures in the documents
names the command that regenerates it."""

import importlib.util
import json
import math
import re
from functools import cache
from pathlib import Path

import pytest

from lgcf.cli import main
from lgcf.drive.tuning import drive_gains
from lgcf.limits import DEFAULTS, MAX_NESTING
from lgcf.params import FacilityParams
from lgcf.params.derived import derived_quantities
from lgcf.params.listing import parameter_fields
from lgcf.position.formulation import paper_literal
from lgcf.position.registry import make_controller
from lgcf.sim.api import simulate
from lgcf.studies.assumptions import CONDITIONS, condition_job

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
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


CONDITION_KEYS = [key for key, _ in CONDITIONS]
# the columns rerun: the default, the printed Eq. 20, and the three the reading rests on (a sample: the vision
# delay's and rate's columns cost the most and are left to the reproduction)
SAMPLED_CONDITIONS = ("default", "eq20-literal", "perfect-vision", "vision-estimate", "told-future")


@cache
def condition_max_dp(key: str, path: int, controller: str) -> float:
    """Max dP of ``controller`` on ``path`` under the assumptions table's condition ``key``, kinematic, seed 0."""
    p, c, fidelity, params, seed, source = condition_job(key, path, controller, "kinematic", FacilityParams(), 0)
    return simulate(p, c, fidelity, params, seed, reference_source=source).metrics["max_error_m"]


def max_dp(path: int, controller: str) -> float:
    return condition_max_dp("default", path, controller)


def test_empc_md_kinematic_tracking_row():
    """docs/empc.md, "The default and why": the explicit MPC's (default and paper-literal) and LQI's max dP on
    paths 1-4 (kinematic)."""
    for first, run in (("empc, default", lambda p: max_dp(p, "empc")), ("lqi (Eq. 31-34)", lambda p: max_dp(p, "lqi")),
                       ("empc, paper literal", lambda p: condition_max_dp("eq20-literal", p, "empc"))):
        (cells,) = rows("empc.md", first)
        printed = printed_numbers(cells[0])
        assert len(printed) == 4
        for p, figure in zip(PATHS, printed, strict=True):
            assert rounds_to(run(p), figure), (first, p, run(p), figure)


@pytest.mark.parametrize("key", [k if k == "default" else pytest.param(k, marks=pytest.mark.slow)
                                 for k in SAMPLED_CONDITIONS])
def test_assumptions_md_kinematic_column(key):
    """docs/assumptions.md, the kinematic table (``lgcf reproduce``, seed 0): a condition's worst max dP of
    the explicit MPC and each path's max dP of empc / lqi / pi, as the reproduction runs them."""
    tables = rows("assumptions.md", "empc max dP < 0.2 m on every path")
    assert len(tables) == 2  # drive, then kinematic
    column = CONDITION_KEYS.index(key)
    worst = max(condition_max_dp(key, p, "empc") for p in PATHS)
    assert rounds_to(worst, printed_numbers(tables[1][column])[0]), (key, worst)
    for p in PATHS:
        cell = rows("assumptions.md", f"path {p}: max dP empc < lqi < pi")[1][column]
        for controller, figure in zip(("empc", "lqi", "pi"), printed_numbers(cell), strict=True):
            value = condition_max_dp(key, p, controller)
            assert rounds_to(value, figure), (key, p, controller, value, figure)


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


def doc_text(doc: str) -> str:
    """``docs/doc`` with its whitespace runs (line breaks too) as single spaces."""
    return " ".join((DOCS / doc).read_text().split())


def first_number(cell: str) -> str:
    return printed_numbers(cell)[0]


def test_derivations_md_a_max():
    """docs/derivations.md, "Maximum acceleration": a_max of each axis (Eq. 9-10, ``lgcf info``)."""
    derived = derived_quantities(FacilityParams())
    for axis in ("crane", "trolley"):
        (cells,) = rows("derivations.md", axis)
        assert rounds_to(derived[axis]["a_max_mps2"], first_number(cells[2])), axis


def test_drive_md_gains():
    """docs/drive.md, "Chosen values": the current and speed PI gains and J_eq of each axis's motor."""
    p = FacilityParams()
    for column, axis in enumerate((p.crane, p.trolley)):
        g = drive_gains(axis, p.drive, 1e-4)
        for first, values in (("kp_i, ki_i", (g.kp_current_v_per_a, g.ki_current_v_per_as)),
                              ("kp_w, ki_w", (g.kp_speed_a_per_radps, g.ki_speed_a_per_rad)),
                              ("J_eq per motor", (g.inertia_per_motor_kgm2,))):
            (cells,) = rows("drive.md", first)
            printed = printed_numbers(cells[column])[: len(values)]
            for value, figure in zip(values, printed, strict=True):
                assert rounds_to(value, figure), (first, column, value, figure)


@pytest.mark.parametrize("column", [0, 1])
def test_drive_md_field_weakening_table(column, tmp_path, capsys):
    """docs/drive.md, "Field weakening at 5 m/s": the crane's 8 s drive-only run with (column 0) and without
    (column 1) field weakening, by its command: final speed, steady currents and voltages, peaks."""
    flag = ["--no-field-weakening"] if column else []
    assert main(["drive", "--axis", "crane", "--duration", "8", "--json", *flag, "--out", str(tmp_path)]) == 0
    run = json.loads(capsys.readouterr().out)
    for first, keys in (("final speed", ("final_speed_mps", "final_speed_rpm")), ("steady i_d, i_q (per motor, "
                        "mean of the 4 motors over the last 1 s)", ("id_a", "iq_a")), ("steady u_d, u_q", ("ud_v", "uq_v")),
                        ("peak current / voltage", ("max_current_a", "max_voltage_v"))):
        (cells,) = rows("drive.md", first)
        for key, figure in zip(keys, printed_numbers(cells[column]), strict=True):
            assert rounds_to(run[key], figure), (first, column, key, run[key], figure)


@pytest.mark.parametrize("section", ["cable_angle", "telemetry"])
def test_sensors_md_defaults(section):
    """docs/sensors.md: the default of each parameter of the cable-angle and telemetry tables (in degrees where
    the table says so) and, for the cable angle, what it is in metres at the cable's length."""
    p = FacilityParams()
    values, height_m = getattr(p, section), p.rover.cable_height_m
    heading = {"cable_angle": "### Cable angle", "telemetry": "### Rover telemetry"}[section]
    lines = (DOCS / "sensors.md").read_text().split(heading, 1)[1].split("\n### ", 1)[0].splitlines()
    checked = 0
    for line in lines:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not line.startswith("| `"):
            continue
        names = re.findall(r"`(\w+)`", cells[0])
        parts = cells[1].split(", ") if len(names) > 1 else [cells[1]]
        for name, part in zip(names, parts, strict=True):
            value = getattr(values, name)
            shown = math.degrees(value) if "deg" in part else value
            assert rounds_to(shown, first_number(part)), (section, name, shown, part)
            if section == "cable_angle" and printed_numbers(cells[2]):
                assert rounds_to(1e3 * value * height_m, first_number(cells[2])), (name, cells[2])
            checked += 1
    assert checked == len(vars(values))


def estimator_study():
    spec = importlib.util.spec_from_file_location("estimator_study", ROOT / "benchmarks" / "estimator_study.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize(("sigma", "path"), [("0.01", "2"), ("0.0", "4")])
def test_estimation_md_per_path_row(sigma, path):
    """docs/estimation.md, "Per path, default estimator, seeds 0-29": the estimate's position and speed max /
    RMS against the true rover (``benchmarks/estimator_study.py``)."""
    study = estimator_study()
    (cells,) = [r for r in rows("estimation.md", sigma) if r[0] == path]
    position, speed = study.errors(path, float(sigma), range(30))
    for measured, cell in zip(study.cells(position, speed), cells[1:], strict=True):
        for value, figure in zip(printed_numbers(measured), printed_numbers(cell), strict=True):
            assert rounds_to(float(value), figure), (sigma, path, measured, cell)


@pytest.mark.slow
def test_preview_md_kinematic_budget_row():
    """docs/preview.md, "Error budget": the preview MPC at kinematic fidelity, worst max and RMS dP over paths
    1-4 x seeds 0-9."""
    (cells,) = rows("preview.md", "no drive lag (kinematic fidelity, ideal speed loop)")
    runs = [simulate(p, "empc-preview", "kinematic", seed=s).metrics for p in PATHS for s in range(10)]
    assert rounds_to(max(m["max_error_m"] for m in runs), cells[0])
    assert rounds_to(max(m["rms_error_m"] for m in runs), cells[1])


def test_duty_md_figures_from_the_parameters():
    """docs/duty.md: the crane shafts' braking power, the braking resistor sized from the table's worst 10 ms
    peak, and the tolerances of the limit counts (the magnetic scale's noise, the drive's rated overshoot)."""
    p, text = FacilityParams(), doc_text("duty.md")
    n, torque, omega, kw = re.search(r"\((\d+) x ([\d.]+) N m x ([\d.]+) rad/s = ([\d.]+) kW for the crane\)",
                                     text).groups()
    assert (int(n), float(torque)) == (p.crane.n_motors, p.crane.motor.rated_torque_nm)
    assert rounds_to(int(n) * float(torque) * float(omega) / 1e3, kw)
    u, peak, ohm = re.search(r"R <= (\d+)\^2 / ([\d.]+) kW = ([\d.]+) ohm", text).groups()
    table = [r for path in ("1", "2", "3", "4") for r in rows("duty.md", path)]
    assert peak == max((r[4] for r in table), key=float)
    assert rounds_to(float(u) ** 2 / (1e3 * float(peak)), ohm)
    scale = re.search(r"`sensors.scale_noise_m`, (\d+) um", text).group(1)
    assert rounds_to(1e6 * p.sensors.scale_noise_m, scale)
    overshoot = re.search(r"the drive's rated overshoot \((\d+) %\)", text).group(1)
    assert rounds_to(100 * p.drive.rated_overshoot, overshoot)


def test_mismatch_md_cases_from_the_parameters():
    """docs/mismatch.md: the masses of the +-20 % cases and the nominal rolling friction."""
    p, text = FacilityParams(), doc_text("mismatch.md")
    masses = re.search(r"mass \+/-20 %: (\d+) / (\d+) kg crane, (\d+) / (\d+) kg trolley", text).groups()
    expected = (0.8 * p.crane.mass_kg, 1.2 * p.crane.mass_kg, 0.8 * p.trolley.mass_kg, 1.2 * p.trolley.mass_kg)
    assert tuple(map(float, masses)) == pytest.approx(expected)
    nominal = re.search(r"rolling friction of both axes, nominal ([\d.]+)", text).group(1)
    assert float(nominal) == p.crane.rolling_friction == p.trolley.rolling_friction


def test_skew_and_sensors_md_figures_from_the_parameters():
    """docs/skew.md: the bridge's mass and yaw inertia (a uniform beam's m_b L^2 / 12) and the derived cable
    force; docs/sensors.md: the same cable force and the rover's mass."""
    p, text = FacilityParams(), doc_text("skew.md")
    inertia, beam_t, length_m, beam = re.search(
        r"`yaw_inertia_kgm2` = (\S+) kg m\^2 \(a uniform (\d+) t beam of (\d+) m: m_b L\^2 / 12 = (\S+)\)", text).groups()
    assert rounds_to(p.bridge.yaw_inertia_kgm2, inertia)
    assert 1e3 * float(beam_t) == p.crane.mass_kg - p.trolley.mass_kg
    assert rounds_to(1e3 * float(beam_t) * float(length_m) ** 2 / 12, beam)
    assert rounds_to(p.cable_force_n, re.search(r"5/6 m g = (\d+) N", text).group(1))
    mass, force_kn = re.search(r"`rover.mass_kg` = (\d+) kg.*?T = 5/6 m g = ([\d.]+) kN", doc_text("sensors.md")).groups()
    assert float(mass) == p.rover.mass_kg and rounds_to(p.cable_force_n / 1e3, force_kn)


def test_limits_md_tables():
    """docs/limits.md: the input-file and budget defaults (``lgcf.limits``) and the range of each single
    parameter of "Parameter ranges" (``lgcf info``)."""
    size = {"MiB": 2**20, "GiB": 2**30}
    (cells,) = rows("limits.md", "size of a text, TOML, JSON or CSV input file")
    number, unit = re.match(r"(\d+) (MiB)", cells[0]).groups()
    assert int(number) * size[unit] == DEFAULTS["LGCF_MAX_INPUT_BYTES"]
    assert int(first_number(rows("limits.md", "nesting of TOML and JSON (arrays, tables, dotted keys)")[0][0])) == MAX_NESTING
    text = doc_text("limits.md")
    assert float(re.search(r"a QP solve counts 50\) \| (\S+) \(a few hours", text).group(1)) == DEFAULTS["LGCF_MAX_WORK"]
    number, unit = re.search(r"memory of a run's arrays \| (\d+) (GiB)", text).groups()
    assert int(number) * size[unit] == DEFAULTS["LGCF_MAX_MEMORY"]
    fields = parameter_fields(FacilityParams())
    checked = 0
    for line in (DOCS / "limits.md").read_text().splitlines():
        single = re.match(r"\| `([\w.]+)` \| \[([^,]+), ([^\]]+)\]", line)
        if single and single.group(1) in fields:
            entry = fields[single.group(1)]
            assert (float(single.group(2)), float(single.group(3))) == (entry["lo"], entry["hi"]), line
            checked += 1
    assert checked >= 4


# a command that regenerates a table: a program in backticks or on an indented code line
COMMAND = re.compile(r"`[^`]*(?:lgcf [a-z]|python|benchmarks/|examples/|tests/)[^`]*`")
CODE_LINE = re.compile(r"^(?: {4}|\t).*(?:lgcf [a-z]|python|benchmarks/|examples/)")


def tables_without_command(markdown: str) -> list[str]:
    """The first line of every table of figures (a body cell that starts with a number) in ``markdown`` that
    names no command: none in its section before it, in it, or in the paragraph after it."""
    lines = markdown.splitlines()
    missing, i = [], 0
    while i < len(lines):
        if not lines[i].startswith("|"):
            i += 1
            continue
        end = i
        while end < len(lines) and lines[end].startswith("|"):
            end += 1
        cells = [c.strip().replace("**", "") for line in lines[i + 2:end] for c in line.strip().strip("|").split("|")]
        if any(re.match(r"[-+]?\d", c) for c in cells):
            start = i
            while start > 0 and not lines[start - 1].startswith("#"):
                start -= 1
            after = end
            while after < len(lines) and (after == end or lines[after].strip()):
                after += 1
            context = lines[start:after]
            if not (COMMAND.search(" ".join(context)) or any(CODE_LINE.match(line) for line in context)):
                missing.append(lines[i])
        i = end
    return missing


@pytest.mark.parametrize("doc", sorted(p.name for p in DOCS.glob("*.md")) + ["../README.md"])
def test_every_table_of_figures_names_its_command(doc):
    assert tables_without_command((DOCS / doc).read_text()) == []


def test_the_command_rule_can_fail():
    table = "| path | max dP (m) |\n| --- | --- |\n| 1 | 0.628 |\n"
    assert tables_without_command(f"## Results\n\nMeasured:\n\n{table}") == ["| path | max dP (m) |"]
    assert tables_without_command(f"## Results\n\n`lgcf simulate --path 1 --json`:\n\n{table}") == []
    assert tables_without_command(f"## Results\n\n{table}\n    .venv/bin/python examples/x.py\n") == []
    assert tables_without_command("## Options\n\n| option | meaning |\n| --- | --- |\n| `tail` | lqr |\n") == []
