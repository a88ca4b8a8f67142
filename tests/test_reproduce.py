"""``lgcf reproduce``: figures, results.json, report, claims consistent with the table; bad input refused."""

import functools
import json
import shutil
from types import SimpleNamespace

import numpy as np
import pytest

from lgcf.cli import main
from lgcf.errors import LgcfError
from lgcf.params import FacilityParams
from lgcf.sim.api import simulate
from lgcf.studies.reproduce import explanations


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep")
    code = main(["reproduce", "--out", str(out), "--controllers", "pi", "lqi", "--seed", "2", "--workers", "2"])
    assert code == 0
    return out


def test_files_and_table(reproduction):
    data = json.loads((reproduction / "results.json").read_text())
    assert data["format_version"] == 3 and data["seed"] == 2 and data["fidelity"] == "kinematic"
    assert len(data["rows"]) == 8
    for n in range(4, 8):
        assert (reproduction / f"fig{n}_path{n - 3}.png").stat().st_size > 10_000
    for n in range(9, 13):
        assert (reproduction / f"fig{n}_path{n - 8}_comparison.png").stat().st_size > 10_000
    md = (reproduction / "report.md").read_text()
    for name in ("fig4_path1.png", "fig12_path4_comparison.png"):
        assert f"({name})" in md
    html = (reproduction / "report.html").read_text()
    assert html.count("<img ") == 8 and "<table>" in html
    assert all(f"id=\"dp-{i}\"" in html for i in range(4))  # the interactive dP(t) of each path


@pytest.mark.slow
def test_report_renders_in_a_browser(reproduction, tmp_path):
    """Headless Chromium loads report.html as a reader sees it: no console error, no table cut off (the wide
    results table scrolls inside the page), the claims' verdicts coloured, each path's dP(t) drawn with one
    trace per controller in that controller's colour, distinct titles."""
    import browser
    from lgcf.analysis.colours import controller_colour

    look = browser.inspect(reproduction / "report.html", tmp_path / "shot.png")
    browser.check_reader_view(look)
    assert {i: n for i, (n, *_) in look["plots"].items()} == {f"dp-{i}": 2 for i in range(4)}
    assert all(drawn == 2 for _, drawn, *_ in look["plots"].values())
    assert any(t["wider"] and t["scrolls"] for t in look["tables"])  # the results table, wider than 1000 px
    verdicts = {text for _, _, text in look["verdicts"]}
    assert {"yes", "NO"} & verdicts and any(v.startswith(("holds", "FAILS")) for v in verdicts)
    html = (reproduction / "report.html").read_text()
    for c in ("pi", "lqi"):
        assert f'"name":"{c}"' in html and f'"line":{{"color":"{controller_colour(c)}"}}' in html


def test_rows_match_an_independent_run(reproduction):
    rows = json.loads((reproduction / "results.json").read_text())["rows"]
    row = next(r for r in rows if r["path"] == 3 and r["controller"] == "lqi")
    m = simulate(3, "lqi", seed=2).metrics
    assert row["max_error_m"] == m["max_error_m"] and row["trolley_rms_error_m"] == m["trolley"]["rms_error_m"]
    assert row["crane_accel_limit_fraction"] == m["crane"]["accel_limit_fraction"]
    assert row["crane_accel_violations_cmd"] == m["crane"]["violations"]["accel"]
    assert "crane_regen_energy_j" not in row  # no motors at kinematic fidelity


def test_report_shows_the_duty_beside_the_tracking_and_names_both_acceleration_counts(reproduction):
    md = (reproduction / "report.md").read_text()
    duty = md.split(". Actuator duty", 1)[1].split("\n## ", 1)[0]
    assert "n/a: no motors at kinematic fidelity" in duty and "max dP (m)" in duty and "steps at a_max (%)" in duty
    lines = [line for line in duty.splitlines() if line.startswith("| 3 | lqi | crane")]
    assert len(lines) == 1 and lines[0].count("n/a") == 8  # the motor and bus figures
    assert "commanded a_x > a_max (steps)" in md and "axis a_x > a_max (steps)" in md
    assert "**What each limit constrains**" in duty


def test_claims_follow_from_the_rows(reproduction):
    data = json.loads((reproduction / "results.json").read_text())
    by = {(r["path"], r["controller"]): r for r in data["rows"]}
    for claim in data["claims"]:
        if claim["claim"].startswith("path "):
            p = int(claim["claim"].split()[1].rstrip(":"))
            assert claim["holds"] == (by[(p, "lqi")]["max_error_m"] < by[(p, "pi")]["max_error_m"])
        if "max dP <" in claim["claim"] and "every path" in claim["claim"]:
            worst = max(by[(p, "lqi")]["max_error_m"] for p in (1, 2, 3, 4))
            assert claim["measured"] == worst and claim["holds"] == (worst < 0.2)


def test_assumption_cells_are_the_runs_of_their_conditions(reproduction):
    """Each condition's cell equals an independent run with that one assumption changed, and its verdict the
    paper's bound applied to it."""
    from lgcf.params import with_values

    table = json.loads((reproduction / "results.json").read_text())["assumptions"]
    keys = [c["key"] for c in table["conditions"]]
    assert keys == ["default", "eq20-literal", "no-vision-delay", "vision-control-rate", "perfect-vision",
                    "vision-estimate", "told-future", "ideal-drives"]
    by = {c["claim"]: c for c in table["claims"]}
    worst = by["lqi max dP < 0.2 m on every path"]["cells"]
    no_delay = with_values(FacilityParams(), {"sensors.vision_delay_samples": 0})
    fast = with_values(FacilityParams(), {"sensors.vision_period_s": 0.005, "sensors.vision_delay_samples": 10})
    expected = {"default": {}, "no-vision-delay": {"params": no_delay}, "vision-control-rate": {"params": fast},
                "perfect-vision": {"reference_source": "path"}, "told-future": {"reference_source": "path"},
                "vision-estimate": {"reference_source": "estimate"}}  # the same information for every controller
    for key, kwargs in expected.items():
        m = max(simulate(p, "lqi", seed=2, **kwargs).metrics["max_error_m"] for p in (1, 2, 3, 4))
        assert worst[key]["measured"] == m and worst[key]["holds"] == (m < 0.2)
    assert worst["eq20-literal"] == worst["default"] == worst["ideal-drives"]  # no MPC; kinematic already
    ranking = by["path 3: max dP lqi < pi"]["cells"]["no-vision-delay"]
    pi = simulate(3, "pi", seed=2, params=no_delay).metrics["max_error_m"]
    assert ranking["measured"]["pi"] == pi and ranking["holds"] == (ranking["measured"]["lqi"] < pi)
    md = (reproduction / "report.md").read_text()
    assert ". Which assumption each claim depends on" in md and "| vision-control-rate |" in md
    data = json.loads((reproduction / "results.json").read_text())
    assert data["summary"] and data["summary"] in md  # the table's reading, at the top of the report


def test_path_reference_is_the_rovers_own_path():
    """source "path": the reference is the rover's position (and, for the preview, its speed and acceleration)
    at t_k, whatever the vision saw."""
    from lgcf.paths import builtin_path
    from lgcf.sim.api import prepare_run, references

    params = FacilityParams()
    path = builtin_path(2, seed=1, params=params)
    run = prepare_run(path, params, "empc-preview", 1, reference_source="path")
    ref, held = references(run)
    t, rover = run.t_s, run.rover_m
    assert np.array_equal(ref[:, :, 0], rover) and np.abs(held - rover).max() > 0.05
    assert np.allclose(ref[:, 0, 1], np.interp(t, path.t_s, path.vx_mps))
    assert np.allclose(ref[:, 1, 2], np.interp(t, path.t_s, path.ay_mps2))
    ref_paper = references(prepare_run(path, params, "empc", 1, reference_source="path"))[0]
    assert np.array_equal(ref_paper[:, :, 0], rover) and not ref_paper[:, :, 1:].any()
    with pytest.raises(LgcfError, match="reference_source = 'oracle': must be one of vision, estimate, path"):
        simulate(2, "pi", reference_source="oracle")


@pytest.mark.parametrize("argv", [["--seed", "-1"], ["--workers", "0"], ["--fidelity", "exact"],
                                  ["--controllers", "pid"]])
def test_bad_input_writes_nothing(tmp_path, capsys, argv):
    out = tmp_path / "o"
    try:
        code = main(["reproduce", "--out", str(out), *argv])
    except SystemExit as exc:
        code = exc.code
    assert code == 2 and not out.exists()
    assert capsys.readouterr().err.count("\n") == 1


def test_held_reference_lag_of_the_paper_mpc_matches_its_lqr_gain():
    """Independent reference: with the reference held, the unconstrained MPC is close to the LQR of Eq. 20,
    whose steady state at constant speed v has K_e e + K_v v = 0, i.e. a lag of K_v / K_e seconds."""
    import numpy as np

    from lgcf.params import FacilityParams
    from lgcf.position.lqi import dlqr
    from lgcf.position.model import incremental_model
    from lgcf.position.registry import make_controller
    from lgcf.studies.reproduce import held_reference_lag_s

    p = FacilityParams()
    A, B, _ = incremental_model(p.position_loop.Ts)
    mpc = p.loop("crane").mpc
    K, _ = dlqr(A, B, np.diag([mpc.q_output + mpc.q_state[0], mpc.q_state[1]]), np.array([[mpc.r_input]]))
    lag = held_reference_lag_s(make_controller("empc", p, "crane"), 2.0)
    assert lag == pytest.approx(K[0, 1] / K[0, 0], rel=0.02)


def test_fig8_and_region_counts(tmp_path):
    from lgcf.params import FacilityParams
    from lgcf.position.registry import make_controller
    from lgcf.studies.reproduce import explicit_law_summary, plot_regions

    p = FacilityParams()
    laws = explicit_law_summary(p)
    assert laws["trolley"]["paper_n_regions"] == 685 and laws["crane"]["paper_n_regions"] == 993
    assert laws["crane"]["n_regions"] == make_controller("empc", p, "crane").law.n_regions > 1
    png = plot_regions(p, tmp_path / "fig8.png", window_m=0.05)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_preview_notes_give_the_estimation_floor_and_the_axis_peak():
    """The report's note for the preview: the estimate's own max error and the axis's, from the signals."""
    t = np.linspace(0.0, 1.0, 11)
    signals = {"rover_x_m": t, "rover_y_m": 0 * t, "vision_x_m": t - 0.2, "vision_y_m": 0 * t,
               "reference_x_m": t + 0.03, "reference_y_m": 0 * t + 0.04}
    runs = {(p, "empc-preview"): SimpleNamespace(signals=signals, metrics={"max_error_m": 0.12})
            for p in (1, 2, 3, 4)}
    notes = explanations(runs, FacilityParams(), ("empc-preview",))
    preview = [n for n in notes if n.startswith("empc-preview, path")]
    assert len(preview) == 4
    assert "reaches 0.050 m, the axis 0.120 m (2.4x)" in preview[0]
    assert notes[0].startswith("path 1: the delayed, held vision reference itself lags the rover by up to 0.200 m")


def test_beyond_the_paper_table_from_the_sensor_runs(tmp_path):
    from lgcf.analysis.document import markdown
    from lgcf.studies.report import reproduction_document
    from lgcf.studies.reproduce import SENSOR_CONFIGS, SENSOR_SIGNALS, Run, run_record, sensor_rows

    job = (3, "empc-preview", "kinematic", FacilityParams(), 1, "vision", SENSOR_CONFIGS[2])
    result = Run.of(run_record(*job, SENSOR_SIGNALS))
    direct = simulate(3, "empc-preview", seed=1, sensors=SENSOR_CONFIGS[2]).metrics
    rows = sensor_rows({(3, "vision,telemetry"): result})
    assert len(rows) == 1 and rows[0]["max_error_m"] == direct["max_error_m"]
    assert rows[0]["estimation_floor_m"] > 0 and rows[0]["sensors_excluded"] == 0
    meta = {"fidelity": "kinematic", "seed": 1, "lgcf_version": "x", "controllers": ["empc-preview"],
            "beyond_the_paper": rows}
    md = markdown(reproduction_document([], [], meta, {}), "report.html")
    assert ". Beyond the paper" in md and f"| vision,telemetry | 3 | {rows[0]['max_error_m']:.4f} |" in md


def test_an_interrupted_reproduction_resumes_with_its_finished_runs_and_one_worker_gives_two_workers_results(
        reproduction, tmp_path, capsys, monkeypatch):
    """Terminated after 5 runs (one worker), then resumed: the 5 run files are reused, the others run, and
    results.json and every run file equal those of the uninterrupted reproduction on two workers."""
    import lgcf.studies.reproduce as rep
    from lgcf.errors import Terminated

    real, calls = rep.run_record, []

    @functools.wraps(real)  # the same job (its digest names the function), ended after five runs
    def terminated_after_five(*arguments):
        calls.append(arguments)
        if len(calls) == 6:
            raise Terminated
        return real(*arguments)

    argv = ["reproduce", "--out", str(tmp_path / "d"), "--controllers", "pi", "lqi", "--seed", "2", "--workers", "1",
            "--json"]
    monkeypatch.setattr(rep, "run_record", terminated_after_five)
    assert main(argv) == 143
    assert capsys.readouterr().err == "lgcf: terminated (SIGTERM)\n"
    assert len(list((tmp_path / "d" / "runs").iterdir())) == 5 and not (tmp_path / "d" / "results.json").exists()
    monkeypatch.setattr(rep, "run_record", real)
    first = sorted((tmp_path / "d" / "runs").iterdir())[0]  # a run file of another run is run again, not reused
    shutil.copytree(reproduction, tmp_path / "e")
    other = next(p for p in sorted((tmp_path / "e" / "runs").iterdir()) if p.name != first.name)
    other.write_text(first.read_text())
    assert main(["reproduce", "--out", str(tmp_path / "e"), "--controllers", "pi", "lqi", "--seed", "2", "--resume",
                 "--workers", "1", "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert (again["rerun"], again["executed"]) == (1, 1)
    assert other.read_bytes() == (reproduction / "runs" / other.name).read_bytes()
    assert (tmp_path / "e" / "results.json").read_bytes() == (reproduction / "results.json").read_bytes()
    assert main([*argv, "--resume"]) == 0
    out = json.loads(capsys.readouterr().out)
    total = len(list((reproduction / "runs").iterdir()))
    assert (out["reused"], out["executed"]) == (5, total - 5)
    assert (tmp_path / "d" / "results.json").read_bytes() == (reproduction / "results.json").read_bytes()
    runs = {p.name: p.read_bytes() for p in (tmp_path / "d" / "runs").iterdir()}
    assert runs == {p.name: p.read_bytes() for p in (reproduction / "runs").iterdir()}
    from lgcf.fileio import check_output_set

    assert {f"runs/{name}" for name in runs} <= set(check_output_set(tmp_path / "d"))


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_reproduction(reproduction, tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    d = tmp_path / "dask"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        argv = ["reproduce", "--out", str(d), "--controllers", "pi", "lqi", "--seed", "2", "--json"]
        assert main([*argv, "--scheduler", c.scheduler_address, "--workers", "2"]) == 2  # the cluster's workers
        assert "--workers: not used with --scheduler" in capsys.readouterr().err and not d.exists()
        assert main([*argv, "--scheduler", c.scheduler_address]) == 0
    assert (d / "results.json").read_bytes() == (reproduction / "results.json").read_bytes()
    assert sorted(p.name for p in (d / "runs").iterdir()) == sorted(p.name for p in (reproduction / "runs").iterdir())


def test_estimate_reference_is_the_rover_estimators_for_every_controller():
    """source "estimate": a controller without a horizon follows the position of the same prediction the
    preview MPC gets (the delay removed), not the held frame."""
    from lgcf.paths import builtin_path
    from lgcf.sim.api import prepare_run, references

    params = FacilityParams()
    path = builtin_path(2, seed=1, params=params)
    run = prepare_run(path, params, "pi", 1, reference_source="estimate")
    estimate, held = references(run)
    rover = run.rover_m
    preview = references(prepare_run(path, params, "empc-preview", 1))[0]
    assert np.array_equal(estimate, preview)
    assert np.abs(estimate[:, :, 0] - rover).max() < np.abs(held - rover).max()


def test_the_summary_names_who_meets_the_claims():
    from lgcf.studies.assumptions import CONDITIONS, summary

    keys = [k for k, _ in CONDITIONS]
    def cells(holds):
        return {k: {"measured": 0.1, "holds": holds(k)} for k in keys}
    table = {"conditions": [{"key": k, "label": ""} for k in keys], "controllers": ["empc", "lqi", "pi"],
             "mpc_of": {k: "empc-preview" if k in ("vision-estimate", "told-future") else "empc" for k in keys},
             "claims": [{"claim": "empc max dP < 0.2 m on every path", "paper": 0.2,
                         "cells": cells(lambda k: k in ("vision-estimate", "told-future"))},
                        {"claim": "path 2: max dP empc < lqi < pi", "paper": "ranking",
                         "cells": cells(lambda k: k == "told-future")}]}
    text = summary(table, "drive")
    assert "holds for empc-preview on the rover's own future path (no sensor) (condition told-future), which no " \
           "sensor gives" in text
    assert "On the paper's vision, empc-preview (condition vision-estimate) meets the paper's bounds " \
           "(max dP < 0.2 m on every path: 0.1); the ranking fails on path 2" in text
