"""lgcf sweep: per-run draws, identical results serial / parallel / Dask / resumed, failed runs recorded,
bad scenario files refused with one line naming the field and nothing written."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from lgcf.cli import main
from lgcf.errors import LgcfError
from lgcf.events import EventKind, read_events
from lgcf.params import FacilityParams
from lgcf.studies import runner
from lgcf.studies import sweep as sw
from lgcf.studies.sweep import execution, summary

SCENARIO = """
path = "3"
controller = "lqi"
fidelity = "kinematic"
runs = 8
seed = 11

[distributions."crane.accel_limit_mps2"]
kind = "uniform_rel"
low = -0.2
high = 0.2

[distributions."position_loop.speed_loop_tau_s"]
kind = "uniform"
low = 0.03
high = 0.08

[distributions."sensors.scale_noise_m"]
kind = "uniform_rel"
low = -0.1
high = 0.1

[distributions."sensors.vision_noise_m"]
kind = "uniform"
low = 0.005
high = 0.02

[distributions."sensors.vision_delay_samples"]
kind = "choice"
values = [0, 1, 2]
"""


def write(tmp_path, text, name="scenario.toml"):
    f = tmp_path / name
    f.write_text(text)
    return f


def outputs(out):
    """Every file of a sweep folder whose content must not depend on how the runs were executed."""
    names = ["summary.json", "runs.csv", "sweep.json", *sorted(f"runs/{p.name}" for p in (out / "runs").iterdir())]
    return {n: (out / n).read_text() for n in names}


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("serial")
    f = write(tmp, SCENARIO)
    result = sw.run_sweep(f, tmp / "out", workers=1, progress=False)
    return f, tmp / "out", result


def test_draws_are_per_run_and_inside_the_distributions(tmp_path):
    scenario = sw.load_scenario(write(tmp_path, SCENARIO))
    draws = [scenario.draw(i) for i in range(200)]
    assert draws[:5] == [sw.with_runs(scenario, 3).draw(i) for i in range(5)]  # run i keeps its draw
    accel = np.array([v["crane.accel_limit_mps2"] for _, v in draws])
    lag = np.array([v["position_loop.speed_loop_tau_s"] for _, v in draws])
    assert 0.8 * 1.558 <= accel.min() < 0.85 * 1.558 and 1.15 * 1.558 < accel.max() <= 1.2 * 1.558
    assert 0.03 <= lag.min() and lag.max() <= 0.08
    assert {v["sensors.vision_delay_samples"] for _, v in draws} == {0, 1, 2}
    assert len({s for s, _ in draws}) == 200
    fixed = sw.scenario_from_dict({"vary_seed": False, "seed": 5, "runs": 3})
    assert [fixed.draw(i)[0] for i in range(3)] == [5, 5, 5]


def test_serial_run_files_and_summary(serial):
    _, out, result = serial
    s = json.loads((out / "summary.json").read_text())
    assert s == result.summary and s["format_version"] == summary.SUMMARY_FORMAT_VERSION
    assert s["runs"] == s["ok"] == 8 and s["failed"] == 0 and result.executed == 8
    maxes = [r["metrics"]["max_error_m"] for r in result.records]
    assert s["metrics"]["max_error_m"]["max"] == max(maxes)
    assert s["metrics"]["max_error_m"]["median"] == pytest.approx(float(np.median(maxes)))
    assert s["worst_runs"][0]["max_error_m"] == max(maxes)
    assert len(set(maxes)) > 1  # the draws change the outcome
    run = json.loads((out / "runs" / "00003.json").read_text())
    assert run["index"] == 3 and run["status"] == "ok" and set(run["values"]) == {
        "crane.accel_limit_mps2", "position_loop.speed_loop_tau_s", "sensors.scale_noise_m", "sensors.vision_noise_m",
        "sensors.vision_delay_samples"}
    for name in ("sweep_hist.png", "sweep_scatter.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "runs.csv").read_text().count("\n") == 9
    assert not [p for p in out.rglob(".*")]  # no temporary files left


def test_parallel_equals_serial(serial, tmp_path):
    f, out, result = serial
    par = sw.run_sweep(f, tmp_path / "par", workers=2, progress=False)
    assert par.records == result.records and par.summary == result.summary
    assert outputs(tmp_path / "par") == outputs(out)


def test_resume_runs_only_the_missing_and_gives_the_same_files(serial, tmp_path):
    f, out, _ = serial
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    for i in (0, 4, 7):
        (copy / "runs" / f"{i:05d}.json").unlink()
    (copy / "summary.json").unlink()
    with pytest.raises(LgcfError, match="already holds a sweep"):
        sw.run_sweep(f, copy, workers=1, progress=False)
    resumed = sw.run_sweep(f, copy, workers=2, resume=True, progress=False)
    assert resumed.executed == 3
    assert outputs(copy) == outputs(out)


def test_resume_refuses_another_scenario_and_runs_again_what_fails_its_check(serial, tmp_path):
    _, out, _ = serial
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    other = write(tmp_path, SCENARIO.replace("seed = 11", "seed = 12"))
    with pytest.raises(LgcfError, match="different scenario"):
        sw.run_sweep(other, copy, workers=1, resume=True, progress=False)
    (copy / "runs" / "00002.json").write_text('{"format_version": 2, "index": 2')
    again = sw.run_sweep(write(tmp_path, SCENARIO, "same.toml"), copy, workers=1, resume=True, progress=False)
    assert (again.executed, again.reused, again.rerun) == (1, 7, 1)  # the broken run file is run again
    assert outputs(copy) == outputs(out)
    (copy / "sweep.json").unlink()  # without it, the other scenario's runs are not this one's: all run again
    resumed = sw.run_sweep(other, copy, workers=2, resume=True, progress=False)
    assert (resumed.executed, resumed.reused, resumed.rerun) == (8, 0, 8)
    assert [r["seed"] for r in resumed.records] != [r["seed"] for r in again.records]


@pytest.mark.slow
def test_dask_local_cluster_equals_serial(serial, tmp_path):
    distributed = pytest.importorskip("distributed")
    f, out, result = serial
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        dask = sw.run_sweep(f, tmp_path / "dask", scheduler=c.scheduler_address, progress=False)
    assert dask.records == result.records
    assert outputs(tmp_path / "dask") == outputs(out)


def test_failed_runs_are_counted_and_listed(tmp_path, monkeypatch):
    real = runner.simulate

    def flaky(path, controller, fidelity, params, seed, faults=(), sensors=("vision",)):
        if params.sensors.vision_delay_samples == 2:
            raise FloatingPointError("diverged\nsecond line")
        return real(path, controller, fidelity, params, seed, faults, sensors)

    monkeypatch.setattr(runner, "simulate", flaky)
    result = sw.run_sweep(write(tmp_path, SCENARIO), tmp_path / "out", workers=1, progress=False)
    s = result.summary
    bad = [r["index"] for r in result.records if r["values"]["sensors.vision_delay_samples"] == 2]
    assert bad and s["failed"] == len(bad) and s["ok"] == 8 - len(bad)
    assert [f["index"] for f in s["failed_runs"]] == bad
    assert s["failed_runs"][0]["error"] == "FloatingPointError: diverged"
    assert s["metrics"]["max_error_m"]["n"] == 8 - len(bad)


def test_cli_json_and_runs_override(tmp_path, capsys):
    f = write(tmp_path, SCENARIO)
    code = main(["sweep", str(f), "--out", str(tmp_path / "o"), "--runs", "3", "--workers", "1", "--json"])
    out, err = capsys.readouterr()
    d = json.loads(out)
    assert code == 0 and d["runs"] == 3 and d["executed"] == 3 and d["files"]["summary"].endswith("summary.json")
    assert err == ""
    code = main(["sweep", str(f), "--out", str(tmp_path / "o"), "--runs", "4", "--workers", "1", "--resume"])
    out, _ = capsys.readouterr()
    assert code == 0 and "sweep of 4 runs (1 run now, 3 resumed)" in out


def test_kinds_reach_the_parameters():
    s = sw.scenario_from_dict({"runs": 2, "fidelity": "drive", "overrides": {"crane": {"mass_kg": 10000.0}},
                               "distributions": {"crane": {"motor": {"flux_wb": {"kind": "uniform_rel", "low": 0.1,
                                                                                 "high": 0.1}}}}})
    assert s.base.crane.mass_kg == 10000.0
    jobs = execution._jobs(s)  # a plant quantity: the draw reaches the plant, the nominal keeps Table 1's
    assert jobs[0].params.plant_params().crane.motor.flux_wb == pytest.approx(
        FacilityParams().crane.motor.flux_wb * 1.1)
    assert jobs[0].params.crane.motor.flux_wb == FacilityParams().crane.motor.flux_wb


BAD = [
    ('[distributions."crane.mass_kg"]\nkind = "gauss"\nlow = 0\nhigh = 1\n', 'distributions."crane.mass_kg".kind'),
    ('[distributions."crane.mas_kg"]\nkind = "uniform"\nlow = 0\nhigh = 1\n', "crane.mas_kg: unknown parameter"),
    ('[distributions."crane.rolling_friction"]\nkind = "uniform"\nlow = 0.08\nhigh = 0.03\n', 'distributions."crane.rolling_friction".high = 0.03: out of range, must be a number in [low = 0.08, inf)'),
    ('[distributions."crane.rolling_friction"]\nkind = "uniform"\nlow = 0.5\nhigh = 1.5\n',
     "crane.rolling_friction = 1.5: out of range, must be a number in [0, 1]"),
    ('[distributions."crane.mass_kg"]\nkind = "uniform_rel"\nlow = -1.0\nhigh = 0.2\n', "crane.mass_kg = 0.0: out of range"),
    ('[distributions."crane.mass_kg"]\nkind = "uniform"\nlow = "a"\nhigh = 1\n', "crane.mass_kg\".low = 'a': wrong type, must be a number"),
    ('[distributions."crane.mass_kg"]\nkind = "uniform"\nhigh = 1\n', 'crane.mass_kg".low: missing, must be a number'),
    ('[distributions."sensors.vision_delay_samples"]\nkind = "uniform"\nlow = 0\nhigh = 2\n', "is an integer"),
    ('[distributions."sensors.vision_delay_samples"]\nkind = "choice"\nvalues = [1, 2.5]\n',
     "sensors.vision_delay_samples = 2.5: must be an integer"),
    ('[distributions."sensors.vision_delay_samples"]\nkind = "choice"\nvalues = []\n', "values = []: must be a non-empty"),
    ('[distributions."crane.mass_kg"]\nkind = "uniform"\nlow = 1\nhigh = 2\nmean = 3\n', '"crane.mass_kg".mean: unknown key'),
    ('[distributions."crane"]\nkind = "uniform"\nlow = 1\nhigh = 2\n', "crane: is a table"),
    ('distributions = 3\n', "distributions = 3: must be a table"),
    ('runs = "8"\n', "runs = '8': wrong type, must be an integer in [1, 1000000]"),
    ('runs = 0\n', "runs = 0: out of range, must be an integer in [1, 1000000]"),
    ('seed = -1\n', "seed = -1: out of range, must be an integer in [0, 9223372036854775807]"),
    ('controller = "pid"\n', "controller = 'pid': must be one of pi, lqi"),
    ('fidelity = "full"\n', "fidelity = 'full'"),
    ('vary_seed = 1\n', "vary_seed = 1: must be true or false"),
    ('path = 7\n', "path = '7': must be one of 1, 2, 3, 4"),
    ('path = "nowhere.csv"\n', "nowhere.csv"),
    ('base = "missing.toml"\n', "base: "),
    ('[overrides]\n"crane.mass_kg" = -5.0\n', "crane.mass_kg = -5.0: out of range"),
    ('[overrides]\n"crane.foo" = 1\n', "overrides.crane.foo: unknown parameter"),
    ('runz = 8\n', "runz: unknown key"),
    ('runs = [\n', "not valid TOML"),
    ('[distributions."position_loop.crane.mpc.control_horizon"]\nkind = "choice"\nvalues = [2, 20]\n',
     "control_horizon = 20: out of range"),
    ('[[faults]]\nkind = "motor_failure"\nstart_s = 1\n', "needs --fidelity drive"),
    ('[[faults]]\nkind = "smoke"\n', "faults[0].kind = 'smoke'"),
    ('faults = 3\n', "faults = 3: must be an array of tables"),
]


@pytest.mark.parametrize("text, fragment", BAD)
def test_bad_scenario_one_line_error_naming_the_field_and_nothing_written(tmp_path, capsys, text, fragment):
    f = write(tmp_path, text)
    out = tmp_path / "out"
    code = main(["sweep", str(f), "--out", str(out), "--workers", "1"])
    _, err = capsys.readouterr()
    assert code == 2
    assert err.startswith("lgcf: error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert fragment in err
    assert not out.exists()


def test_scenario_fields_are_declared_like_the_parameters():
    """The scenario's own fields are checked on construction too, in the parameters' wording."""
    s = sw.scenario_from_dict({"runs": 2})
    with pytest.raises(LgcfError, match=r"^runs = 0: out of range, must be an integer in \[1, 1000000\]$"):
        sw.with_runs(s, 0)
    with pytest.raises(LgcfError, match=r"^controller = 'pid': must be one of pi, lqi, "):
        sw.SweepScenario(controller="pid")
    with pytest.raises(LgcfError, match=r"^vary_seed = 1: must be true or false$"):
        sw.SweepScenario(vary_seed=1)


def test_binary_scenario_and_bad_arguments(tmp_path, capsys):
    f = tmp_path / "garbage.toml"
    f.write_bytes(bytes(range(256)))
    assert main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.startswith("lgcf: error: ")
    good = write(tmp_path, SCENARIO)
    for argv, fragment in ((["--workers", "0"], "--workers = 0: out of range, must be an integer in [1, 1024]"),
                           (["--runs", "x"], "--runs = 'x': wrong type, must be an integer in [1, 1000000]")):
        with pytest.raises(SystemExit) as exc:
            main(["sweep", str(good), "--out", str(tmp_path / "o"), *argv])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and err.count("\n") == 1 and fragment in err
    with pytest.raises(LgcfError, match="--workers: not used with --scheduler"):
        sw.run_sweep(good, tmp_path / "o", workers=2, scheduler="tcp://127.0.0.1:8786")
    (tmp_path / "file").write_text("x")
    with pytest.raises(LgcfError, match="output folder is a file"):
        sw.run_sweep(good, tmp_path / "file")
    assert not (tmp_path / "o").exists()


def test_example_scenarios_load():
    """The scenarios docs/sweep.md measures: 1,000 kinematic runs of the vision noise and delay (what the
    kinematic fidelity reads) and 50 drive runs of 14 distributions (those two, the masses, friction and 4 motor
    parameters per axis)."""
    examples = Path(__file__).resolve().parents[1] / "examples"
    kin, drive = (sw.load_scenario(examples / f"sweep_{name}.toml") for name in ("kinematic", "drive"))
    assert (kin.runs, kin.fidelity, drive.runs, drive.fidelity) == (1000, "kinematic", 50, "drive")
    assert all(d in drive.distributions for d in kin.distributions) and len(drive.distributions) == 14
    assert {d.param for d in kin.distributions} == {"sensors.vision_noise_m", "sensors.vision_delay_samples"}
    assert {d.param.split(".")[-1] for d in drive.distributions} >= {
        "mass_kg", "rolling_friction", "resistance_ohm", "flux_wb", "inductance_h", "inertia_kgm2",
        "vision_noise_m", "vision_delay_samples"}


def test_events_counted_per_kind():
    """Supervisor trips and standstills (time-stamped events in a run's metrics) are counted per kind."""
    scenario = sw.scenario_from_dict({"runs": 3})
    m = {"max_error_m": 0.1, "rms_error_m": 0.05, "constraint_violations": 0}
    records = [{"index": 0, "seed": 1, "values": {}, "status": "ok", "metrics": {**m, "events": []}},
               {"index": 1, "seed": 2, "values": {}, "status": "ok", "metrics": {
                   **m, "max_error_m": 2.0, "events": [{"t_s": 6.1, "event": "trip", "axis": "crane"},
                                                       {"t_s": 9.0, "event": "standstill"}]}},
               {"index": 2, "seed": 3, "values": {}, "status": "error", "error": "X: y"}]
    s = summary.summarize(records, scenario)
    assert s["events"] == {"standstill": {"runs": 1, "indices": [1]}, "trip": {"runs": 1, "indices": [1]}}
    assert s["worst_runs"][0]["index"] == 1 and s["failed_runs"] == [{"index": 2, "seed": 3, "error": "X: y"}]
    table = summary.runs_table(records, [], summary.scalar_metrics(records)).splitlines()
    assert table[0].endswith(",events,error") and table[2].endswith(",standstill;trip,")


def test_faults_are_swept_and_their_events_counted(tmp_path):
    """A fault in the scenario reaches every run; a failed trolley motor in path 3's turn stops the
    facility in every run, whatever the trolley's mass."""
    f = write(tmp_path, 'path = "3"\ncontroller = "lqi"\nfidelity = "drive"\nruns = 3\nseed = 5\n'
                        '[[faults]]\nkind = "motor_failure"\naxis = "trolley"\nmotor = 0\nstart_s = 6.0\n'
                        '[distributions."trolley.mass_kg"]\nkind = "uniform_rel"\nlow = -0.1\nhigh = 0.1\n')
    result = sw.run_sweep(f, tmp_path / "out", workers=1, progress=False)
    events = result.summary["events"]
    assert events["fault"]["runs"] == events["trip"]["runs"] == events["standstill"]["runs"] == 3
    for record in result.records:
        kinds = [e.kind for e in read_events(record["metrics"]["events"])]
        assert kinds[0] is EventKind.FAULT and EventKind.TRIP in kinds and EventKind.STANDSTILL in kinds
        assert record["metrics"]["constraint_violations"] == 0


def _blas_threads() -> list[int]:
    from threadpoolctl import threadpool_info

    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]


def test_runs_compute_on_one_thread_in_the_pool_and_in_this_process():
    """BLAS threads only spin on a study's small matrices (docs/design.md): the pool's workers and the in-process
    executor limit them to one; the in-process limit ends with the study."""
    import os
    from concurrent.futures import ProcessPoolExecutor

    from lgcf.studies.workers import quiet_worker

    before = _blas_threads()
    assert before and (os.cpu_count() == 1 or max(before) > 1)  # else this test could not fail
    with ProcessPoolExecutor(max_workers=1, initializer=quiet_worker) as pool:
        assert pool.submit(_blas_threads).result() == [1] * len(before)
    with runner.executor(1, None):
        assert _blas_threads() == [1] * len(before)
    assert _blas_threads() == before


@pytest.mark.slow
def test_report_renders_in_a_browser(serial, tmp_path):
    """The sweep's report.html in headless Chromium: no table cut off (the worst runs' table, one column per
    drawn parameter, scrolls inside the page), verdicts coloured, one interactive scatter per distribution
    drawn, the worst runs with their drawn values as numbers with the parameter's unit in the header."""
    import browser

    _, out, result = serial
    look = browser.inspect(out / "report.html", tmp_path / "shot.png")
    browser.check_reader_view(look)
    assert sorted(look["plots"]) == [f"scatter-{n}" for n in range(5)]
    assert all(n == 2 for n, *_ in look["plots"].values())  # the runs, the worst marked
    worst = result.summary["worst_runs"][0]
    html = (out / "report.html").read_text()
    assert "<th>crane.accel_limit_mps2 (m/s^2)</th>" in html
    assert f"{worst['values']['crane.accel_limit_mps2']:.4g}" in html
    assert f"<td>{worst['values']['sensors.vision_delay_samples']}</td>" in html


def test_worst_runs_name_the_drawn_values_readably(serial, tmp_path, capsys):
    """The command's "worst" lines: each drawn value as name = number unit, 4 significant digits."""
    f, out, result = serial
    shutil.copytree(out, tmp_path / "o")
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), "--resume"]) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("  worst: ")]
    w = result.summary["worst_runs"][0]
    assert lines[0].startswith(f"  worst: run {w['index']} (seed {w['seed']}) max dP {w['max_error_m']:.4f} m: ")
    accel = w["values"]["crane.accel_limit_mps2"]
    assert f"crane.accel_limit_mps2 = {accel:.4g} m/s^2" in lines[0] and "{" not in lines[0]
    assert f"sensors.vision_noise_m = {w['values']['sensors.vision_noise_m']:.4g} m" in lines[0]
