"""``lgcf design``: specs refused before any run, the search against the grid and against independent runs,
determinism, resume, Dask, a spec no design meets, and the HTML report in a real browser."""

import csv
import json
import math
import re
import shutil
import sys

import pytest

import browser
from lgcf.cli import EXIT_NO_DESIGN, main
from lgcf.params import FacilityParams, load_params
from lgcf.params.derived import max_accel_mps2
from lgcf.position.registry import controller_spec
from lgcf.sim.api import simulate
from lgcf.studies.design import run_design, spec_from_dict
from lgcf.studies.design.outputs import pareto_front
from lgcf.studies.design.spec import design_params

SPEC = """
fidelity = "kinematic"
paths = ["3", "2"]
seeds = [0, 1]
search = "{search}"
[requirements]
max_error_m = 0.45
rms_error_m = 0.2
[variables]
controller = ["pi", "lqi"]
"sensors.vision_delay_samples" = [0, 1, 2]
"crane.motor_scale" = [1.0, 1.5]
[costs]
controller = [0, 10]
"sensors.vision_delay_samples" = [30, 5, 0]
"""


def write_spec(folder, search="cheapest", text=SPEC):
    f = folder / f"spec_{search}.toml"
    f.write_text(text.format(search=search))
    return f


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    root = tmp_path_factory.mktemp("design")
    return {s: (root / s, run_design(write_spec(root, s), root / s, workers=2, progress=False))
            for s in ("grid", "cheapest")}


def rows(folder):
    with open(folder / "designs.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_search_finds_the_grids_answer_with_fewer_runs(studies):
    (_, grid), (_, cheap) = studies["grid"], studies["cheapest"]
    assert grid.summary["search_runs"] == grid.summary["grid_runs"] == 12 * 4
    assert cheap.summary["recommended"]["index"] == grid.summary["recommended"]["index"]
    assert cheap.summary["search_runs"] < grid.summary["search_runs"]


def test_the_answer_is_the_cheapest_meeting_design_of_independent_runs(studies):
    """Recomputed from simulate() on every design of the grid: worst case over paths x seeds, the bound,
    the cost (installed motor power in kW plus the candidates' costs)."""
    folder, grid = studies["grid"]
    spec = spec_from_dict({"fidelity": "kinematic", "paths": ["3", "2"], "seeds": [0, 1],
                           "requirements": {"max_error_m": 0.45},
                           "variables": {"controller": ["pi"], "crane.motor_scale": [1.0, 1.5]}})
    d = spec.designs()[1]
    kw = sum(ax.n_motors * ax.motor.rated_torque_nm * ax.motor.rated_speed_rpm * 2 * math.pi / 60
             for ax in (d.params.crane, d.params.trolley)) / 1000
    assert d.cost == pytest.approx(kw) and d.params.crane.motor.rated_current_a == pytest.approx(1.5 * 63.0)
    rec = grid.summary["recommended"]
    params = load_params(folder / "recommended.toml")
    worst = {"max_error_m": 0.0, "rms_error_m": 0.0}
    for path in ("3", "2"):
        for seed in (0, 1):
            m = simulate(path, rec["controller"], "kinematic", params, seed).metrics
            worst = {k: max(v, m[k]) for k, v in worst.items()}
    assert worst == {k: rec["figures"][k] for k in worst}
    assert worst["max_error_m"] <= 0.45 and worst["rms_error_m"] <= 0.2
    table = rows(folder)
    assert len(table) == 12
    cheaper = [r for r in table if float(r["cost"]) < rec["cost"]]
    assert cheaper and all(r["meets"] == "False" for r in cheaper)
    assert all((float(r["max_error_m"]) <= 0.45 and float(r["rms_error_m"]) <= 0.2) == (r["meets"] == "True")
               for r in table)


def test_pareto_front_is_the_non_dominated_set(studies):
    folder, _ = studies["grid"]
    table = [(int(r["index"]), float(r["cost"]), float(r["max_error_m"])) for r in rows(folder)]
    brute = {i for i, c, v in table if not any((c2 <= c and v2 < v) or (c2 < c and v2 <= v) for _, c2, v2 in table)}
    with open(folder / "pareto.csv", newline="") as fh:
        front = {int(r["index"]) for r in csv.DictReader(fh) if r["requirement"] == "max_error_m"}
    assert front == brute
    assert pareto_front([], "max_error_m") == []


def test_sensitivity_changes_one_variable_at_a_time(studies):
    folder, grid = studies["grid"]
    rec = grid.summary["recommended"]["values"]
    with open(folder / "sensitivity.csv", newline="") as fh:
        sens = list(csv.DictReader(fh))
    assert len(sens) == (2 - 1) + (3 - 1) + (2 - 1)
    table = {r["index"]: r for r in rows(folder)}
    for s in sens:
        r = table[s["index"]]
        changed = [k for k in rec if str(rec[k]) != r[k]]
        assert changed == [s["variable"]] and s["max_error_m"] == r["max_error_m"]


@pytest.mark.slow
def test_same_figures_whatever_the_workers(studies, tmp_path):
    folder, _ = studies["cheapest"]
    serial = run_design(write_spec(tmp_path), tmp_path / "one", workers=1, progress=False)
    assert (tmp_path / "one" / "designs.csv").read_bytes() == (folder / "designs.csv").read_bytes()
    assert serial.summary["search_runs"] == studies["cheapest"][1].summary["search_runs"]


def test_resume_runs_only_the_missing_runs(studies, tmp_path):
    folder, first = studies["cheapest"]
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    runs = sorted((copy / "runs").glob("*.json"))
    for f in runs[:3]:
        f.unlink()
    again = run_design(write_spec(tmp_path), copy, workers=2, resume=True, progress=False)
    assert again.summary["executed"] == 3
    assert (copy / "designs.csv").read_bytes() == (folder / "designs.csv").read_bytes()
    assert main(["design", str(write_spec(tmp_path)), "--out", str(copy)]) == 2  # without --resume


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_study(studies, tmp_path):
    import distributed

    folder, _ = studies["cheapest"]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        code = main(["design", str(write_spec(tmp_path)), "--out", str(tmp_path / "dask"), "--scheduler",
                     c.scheduler_address, "--json"])
    assert code == 0
    assert (tmp_path / "dask" / "designs.csv").read_bytes() == (folder / "designs.csv").read_bytes()


@pytest.mark.slow
def test_a_spec_no_design_meets_ends_with_the_closest(tmp_path, capsys):
    text = SPEC.replace("max_error_m = 0.45", "max_error_m = 0.05").replace("rms_error_m = 0.2", "")
    code = main(["design", str(write_spec(tmp_path, "cheapest", text)), "--out", str(tmp_path / "o"), "--json"])
    assert code == EXIT_NO_DESIGN == 4  # a status of its own (docs/cli.md), not success
    captured = capsys.readouterr()
    s = json.loads(captured.out)
    assert not (tmp_path / "o" / "recommended.toml").exists()  # no parameter file to mistake for an answer
    err = captured.err.splitlines()
    assert err[0].startswith("lgcf design: no design meets the spec") and len(err) == 1 + len(s["closest"])
    for line, c in zip(err[1:], s["closest"], strict=True):  # each closest design and what it misses by
        assert line.startswith(f"  design {c['index']} (cost ") and f"misses max dP by {c['misses']['max_error_m']:.4g} m" in line
    assert s["recommended"] is None and s["meeting_designs"] == 0
    assert s["search_runs"] == s["n_designs"]  # every design falls at its first run
    best = s["closest"][0]
    worst = max(simulate(p, best["values"]["controller"], "kinematic", design_params(FacilityParams(), best["values"]),
                         seed).metrics["max_error_m"] for p in ("3", "2") for seed in (0, 1))
    assert best["figures"]["max_error_m"] == worst  # the closest designs are judged over all their runs
    assert best["misses"]["max_error_m"] == pytest.approx(best["figures"]["max_error_m"] - 0.05)
    assert all(c["figures"]["max_error_m"] >= best["figures"]["max_error_m"] for c in s["closest"])
    assert "No design meets every requirement" in (tmp_path / "o" / "report.md").read_text()


@pytest.mark.parametrize("change, message", [
    (("[variables]", "[variables]\n\"crane.no_such_thing\" = [1]"), "variables.crane.no_such_thing: unknown variable"),
    (("controller = [\"pi\", \"lqi\"]", "controller = []"), "variables.controller: the candidate list is empty"),
    (("rms_error_m = 0.2", "rms_error_m = 0.9"), "rms_error_m = 0.9 contradicts max_error_m = 0.45"),
    (("rms_error_m = 0.2", "thermal_load = 1.0"), "requirements.thermal_load: contradicts fidelity = 'kinematic'"),
    (("rms_error_m = 0.2", "eps_h = 0"), "requirements.eps_h = 0.0: out of range, must be a number in (0, inf)"),
    (("controller = [\"pi\", \"lqi\"]", "controller = [\"pid\"]"), "variables.controller = 'pid': must be one of pi, "),
    (("\"crane.motor_scale\" = [1.0, 1.5]", "\"crane.motor_scale\" = [1.0, 50]"), "must be a number in [0.1, 10]"),
    (("[costs]", "[costs]\nspeed = [1]"), "costs.speed: costs are given per design variable"),
    (("seeds = [0, 1]", "seeds = [0, 0]"), "seeds: must be a non-empty list of distinct integers"),
    (("\"crane.motor_scale\" = [1.0, 1.5]", "\"crane.motor_scale\" = [1.5, 1, 1.0]"),
     "variables.crane.motor_scale: a candidate appears twice (1.0; candidates are compared by value)"),
    (("\"sensors.vision_delay_samples\" = [0, 1, 2]", "\"sensors.vision_delay_samples\" = [0, 2, 2.0]"),
     "variables.sensors.vision_delay_samples: a candidate appears twice (2.0;"),
    (("[variables]", "[variables]\n\"bridge.model\" = [\"rigid\", \"planar\"]"),
     "variables.bridge.model: bridge.model = \"planar\" contradicts fidelity = 'kinematic'"),
    (("[costs]", "sensors = [\"vision,sonar\"]\n[costs]"), "variables.sensors: 'sonar' is not a sensor"),
    (("[costs]", "sensors = [\"vision,telemetry\"]\n[costs]"), "no design: sensors beyond the vision need a "
                                                                     "preview controller"),
])
def test_bad_specs_get_one_line_and_nothing_written(tmp_path, capsys, change, message):
    f = write_spec(tmp_path, "grid", SPEC.replace(*change))
    out = tmp_path / "o"
    assert main(["design", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and not out.exists()


@pytest.mark.slow
def test_sensor_suites_go_with_the_preview_controllers_only(tmp_path):
    """Sensors beyond the vision feed the rover estimate, which only the preview MPC takes: those combinations
    are not designs; each sensor adds its grade to the cost; the runs use the design's sensors."""
    spec = spec_from_dict({"paths": ["3"], "requirements": {"max_error_m": 0.05},
                           "variables": {"controller": ["lqi", "empc-preview"],
                                         "sensors": ["vision", "vision,cable-angle", "telemetry,vision"]}})
    designs = spec.designs()
    assert [(d.controller, d.sensors) for d in designs] == [
        ("lqi", ("vision",)), ("empc-preview", ("vision",)), ("empc-preview", ("vision", "cable-angle")),
        ("empc-preview", ("vision", "telemetry"))]
    base = designs[1].cost
    assert designs[2].cost == base + 10.0 and designs[3].cost == base + 5.0
    result = run_design(spec, tmp_path / "o", workers=1, progress=False)
    table = {int(r["index"]): r for r in rows(tmp_path / "o")}
    m = simulate(3, "empc-preview", params=FacilityParams(), sensors=("vision", "telemetry")).metrics
    assert float(table[designs[3].index]["max_error_m"]) == m["max_error_m"]
    rec = result.summary["recommended"]
    assert "--sensors" in (tmp_path / "o" / "recommended.toml").read_text() or rec["sensors"] == ["vision"]


def test_skew_requirement_needs_the_planar_bridge_and_reads_its_skew(tmp_path):
    """max_skew_m contradicts the rigid crane (no skew); with the planar bridge it is the run's end-to-end
    skew, and the synchronisation scheme is a design variable like any parameter."""
    from lgcf.errors import LgcfError
    from lgcf.params import with_values

    base = {"fidelity": "drive", "paths": ["3"], "requirements": {"max_skew_m": 0.005},
            "variables": {"controller": ["pi"]}}
    with pytest.raises(LgcfError, match="max_skew_m: contradicts the rigid crane"):
        spec_from_dict(base)
    base["variables"].update({"bridge.model": ["planar"], "bridge.sync": ["independent", "cross-coupled"]})
    result = run_design(spec_from_dict(base), tmp_path / "o", workers=1, progress=False)
    table = rows(tmp_path / "o")
    for r in table:
        params = with_values(FacilityParams(), {"bridge.model": "planar", "bridge.sync": r["bridge.sync"]})
        skew = simulate(3, "pi", "drive", params).metrics["bridge"]["max_skew_m"]
        assert float(r["max_skew_m"]) == skew and (r["meets"] == "True") == (skew <= 0.005)
    assert result.summary["recommended"]["values"]["bridge.sync"] == "cross-coupled"


def test_motor_scale_recomputes_the_position_loop_limits():
    """Eq. 10: T_out = min(T_e, T_j) scales with the rated torque until adhesion binds; the Eq. 17-18
    acceleration limit follows the ratio of the Eq. 10 accelerations, the speed limit the gear ratio."""
    base = FacilityParams()
    p = design_params(base, {"crane.motor_scale": 1.2, "trolley.gear_ratio": 5.0})
    ratio = max_accel_mps2(p.crane) / max_accel_mps2(base.crane)
    assert p.crane.accel_limit_mps2 == pytest.approx(1.558 * ratio) and ratio > 1.0
    assert p.trolley.speed_limit_mps == pytest.approx(base.trolley.speed_limit_mps * base.trolley.gear_ratio / 5.0)
    assert design_params(base, {"crane.motor_scale": 1.0}) == base


@pytest.mark.slow
def test_report_renders_in_a_browser(studies, tmp_path):
    """Headless Chromium loads report.html as a reader sees it: nothing fetched, no console error, no table
    cut off, verdicts coloured, every plot rendered with its traces (a Pareto front's designs one trace per
    controller), distinct titles, a page that is not blank."""
    folder, _ = studies["grid"]
    html = (folder / "report.html").read_text()
    assert "http://" not in html.split("<script>")[0] and "<script src=" not in html  # nothing fetched
    look = browser.inspect(folder / "report.html", tmp_path / "shot.png")
    browser.check_reader_view(look)
    plots = look["plots"]
    assert plots["pareto-max_error_m"][0] == 2 + 1 and plots["map-0"][0] == 1  # pi, lqi, the front
    assert len(plots) == 2 + 3  # two requirements' fronts, three pairs of variables
    assert {g for g, *_ in look["verdicts"]} >= {"good", "bad"}  # margins and the sensitivity's meets
    assert "{'controller'" not in html and "{&#x27;controller" not in html  # hover text, not a Python dict
    assert re.search(r'"design \d+<br>controller = (pi|lqi)<br>sensors.vision_delay_samples = \d<br>'
                     r'crane.motor_scale = [\d.]+<br>cost [\d.]+<br>worst-case max dP [\d.]+ m"',
                     html.replace("\\u003c", "<").replace("\\u003e", ">"))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_facility", "eps_h_5pc", "vision_only", "vision_only_drives"])
def test_example_specs_run_small(name, tmp_path):
    """The shipped specs (docs/design.md runs them in full) on path 3, seed 0, two candidates per variable."""
    from pathlib import Path

    from lgcf.fileio import read_toml

    data = read_toml(Path(__file__).resolve().parents[1] / "examples" / "design" / f"{name}.toml")
    data.update(paths=["3"], seeds=[0])
    data["variables"] = {k: v[:2] for k, v in data["variables"].items()}
    data["costs"] = {k: v[:2] for k, v in data.get("costs", {}).items()}
    spec = spec_from_dict(data)
    result = run_design(spec, tmp_path / "o", workers=2, progress=False)
    s = result.summary
    combos = math.prod(len(v) for v in data["variables"].values())
    fused = [d for d in spec.designs() if d.sensors != ("vision",)]
    assert s["n_designs"] == len(spec.designs()) <= combos
    assert all(controller_spec(d.controller).preview for d in fused)
    assert (s["recommended"] is None) == (s["meeting_designs"] == 0)
    if s["recommended"]:
        params = load_params(tmp_path / "o" / "recommended.toml")
        m = simulate("3", s["recommended"]["controller"], data["fidelity"], params, 0,
                     sensors=tuple(s["recommended"]["sensors"])).metrics
        assert m["max_error_m"] == s["recommended"]["figures"]["max_error_m"]


@pytest.mark.slow
def test_a_variable_that_does_not_act_is_run_once_and_not_recommended(tmp_path, capsys):
    """The cable angle's noise does nothing without a cable-angle sensor: the designs that differ only in it
    share their runs, it is not part of the recommendation, and the printed command (every option the runs
    used) gives the recommended design's numbers when run as printed."""
    from lgcf.params import FacilityParams as Defaults

    text = """
fidelity = "kinematic"
paths = ["3"]
seeds = [0]
search = "grid"
[requirements]
max_error_m = 0.5
[variables]
controller = ["lqi", "empc-preview"]
sensors = ["vision", "vision,cable-angle"]
"cable_angle.noise_rad" = [0.0003, 0.0006]
"""
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    assert main(["design", str(spec), "--out", str(tmp_path / "o"), "--workers", "1"]) == 0
    out = capsys.readouterr().out
    s = json.loads((tmp_path / "o" / "design.json").read_text())
    assert s["n_designs"] == 6 and s["distinct_designs"] == 4 and s["grid_runs"] == 4
    assert s["executed"] == 4  # not 6: the two pairs without the angle sensor ran once each
    table = {int(r["index"]): r for r in rows(tmp_path / "o")}
    for a, b in ((0, 1), (4, 5)):  # the same controller on the vision alone, only the angle noise differs
        assert table[a]["max_error_m"] == table[b]["max_error_m"]
    with_angle = [r for r in table.values() if r["sensors"] == "vision,cable-angle"]
    assert len(with_angle) == 2 and with_angle[0]["max_error_m"] != with_angle[1]["max_error_m"]
    rec = s["recommended"]
    assert rec["index"] == 0 and "cable_angle.noise_rad" not in rec["values"]
    assert rec["no_effect"] == {"cable_angle.noise_rad": "no cable-angle sensor in this design"}
    assert "cable_angle.noise_rad" not in out.split("recommended:")[1].splitlines()[0]
    assert {r["variable"] for r in s_sensitivity(tmp_path / "o")} == {"controller"}  # not the angle noise
    header = (tmp_path / "o" / "recommended.toml").read_text().split("\n[")[0]
    assert "no effect in this design (the base value kept): cable_angle.noise_rad" in header
    params = load_params(tmp_path / "o" / "recommended.toml")
    assert params.cable_angle.noise_rad == Defaults().cable_angle.noise_rad
    command = next(line for line in header.splitlines() if line.startswith("# simulate it: "))
    assert command.split("# simulate it: ")[1].split(" (P, S")[0] == rec["simulate"] and rec["simulate"] in out
    argv = rec["simulate"].split()[1:]
    assert "--fidelity" in argv and argv[argv.index("--fidelity") + 1] == "kinematic"
    argv[argv.index("recommended.toml")] = str(tmp_path / "o" / "recommended.toml")
    argv[argv.index("P")], argv[argv.index("S")] = "3", "0"
    assert main([*argv, "--out", str(tmp_path / "sim"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["max_error_m"] == float(table[0]["max_error_m"])


def s_sensitivity(folder):
    with open(folder / "sensitivity.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_the_printed_command_has_every_option_the_runs_used():
    """At drive fidelity the command says so (copied without it, a rigid crane would give kinematic numbers
    and the planar bridge would fail); the sensors when beyond the vision."""
    from lgcf.studies.design.outputs import simulate_command

    spec = spec_from_dict({"fidelity": "drive", "paths": ["3"], "requirements": {"max_error_m": 0.2},
                           "variables": {"controller": ["empc-preview"], "sensors": ["vision", "vision,telemetry"]}})
    plain, fused = spec.designs()
    assert simulate_command(plain, "drive") == ("lgcf simulate --config recommended.toml --controller empc-preview "
                                                "--fidelity drive --path P --seed S")
    assert simulate_command(fused, "drive", "4", "1").endswith("--fidelity drive --sensors vision,telemetry "
                                                                "--path 4 --seed 1")


@pytest.mark.parametrize("search", ["grid", "cheapest"])
def test_progress_shows_the_total_and_an_eta_in_both_searches(tmp_path, capsys, monkeypatch, search):
    spec = spec_from_dict({"paths": ["3"], "search": search, "requirements": {"max_error_m": 0.45},
                           "variables": {"controller": ["pi", "lqi"]}})
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)  # the line shows on a terminal only
    run_design(spec, tmp_path / "o", workers=1, progress=True)
    text = capsys.readouterr().err.replace("\x1b[K", "")
    lines = [line for line in re.split(r"[\r\n]", text) if line]
    of = "of 2 runs" if search == "grid" else "of at most 2 runs"
    assert lines and all(of in line for line in lines)
    assert all(re.search(r"ETA \d+:\d\d$", line) for line in lines)


def test_report_scales_costs_and_hover_texts():
    """A Pareto axis is logarithmic where the figures span more than a decade (one design that tripped far
    off would squash the front), a map of equal cells gets a scale around its value, one with a far outlier
    is clipped; each candidate's charged cost includes the sensor grades and the motor power it changes."""
    from lgcf.studies.design.outputs import charged, map_scale, pareto_axis

    assert pareto_axis([0.05, 0.04, 39.0]) == {"type": "log"} and pareto_axis([0.05, 0.2]) == {"type": "linear"}
    assert pareto_axis([0, 3, 400]) == {"type": "linear"}  # no log axis with a zero
    assert map_scale([[0.3, 0.3], [0.3, None]]) == {"zmin": pytest.approx(0.285), "zmax": pytest.approx(0.315)}
    assert map_scale([[0.1, 0.2], [39.0, None]]) == {"zmin": 0.1, "zmax": pytest.approx(1.0)}
    spec = spec_from_dict({"paths": ["3"], "requirements": {"max_error_m": 0.2},
                           "variables": {"controller": ["empc-preview"], "sensors": ["vision", "vision,cable-angle"],
                                         "crane.motor_scale": [1.0, 1.5]},
                           "costs": {"sensors": [0, 5]}})
    sensors, scale = spec.variables[1], spec.variables[2]
    assert charged(sensors, spec) == "grade 0, 5 + grade 10"
    kw = 4 * 0.5 * FacilityParams().crane.motor.rated_torque_nm * FacilityParams().crane.motor.rated_speed_radps / 1e3
    assert charged(scale, spec) == f"0, {kw:+.4g} kW"
    costs = {d.values["sensors"]: d.cost for d in spec.designs() if d.values["crane.motor_scale"] == 1.0}
    assert costs["vision,cable-angle"] - costs["vision"] == 5 + 10  # what the table says is what is charged


def test_a_planar_base_in_a_kinematic_spec_is_refused_before_any_run(tmp_path, capsys):
    (tmp_path / "planar.toml").write_text('[bridge]\nmodel = "planar"\n')
    f = write_spec(tmp_path, "grid", 'base = "planar.toml"\n' + SPEC)
    assert main(["design", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err == ("lgcf: error: base: bridge.model = \"planar\" contradicts fidelity = 'kinematic', which moves the "
                   "crane as one body; use fidelity = \"drive\" (docs/skew.md)\n")
    assert not (tmp_path / "o").exists()
