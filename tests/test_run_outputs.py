"""A run's outputs on the command line: simulate's names and --force, its figure and page, CSV paths the rover
cannot drive (--strict), lgcf export, lgcf compare, lgcf info's listing, drive's ramp and default folder, and
the Dask dashboard's line."""

import base64
import json
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from plotly.offline import get_plotlyjs

from lgcf.cli import main
from lgcf.params import FacilityParams, drive_accel_limit_mps2
from lgcf.paths import builtin_path
from lgcf.paths.io import save_path_csv
from lgcf.sim.results import load_result

PLOTLY_JS = get_plotlyjs()[:300]  # the head of the plotly.js bundle a self-contained page holds


def cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def simulate_json(capsys, *argv):
    code, out, err = cli(capsys, "simulate", "--json", *argv)
    assert code == 0, err
    return json.loads(out), err


def one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("lgcf: error:"), err
    return lines[0]


def write_csv(path: Path, t, x, y) -> Path:
    path.write_text("t,x,y\n" + "".join(f"{a:.6f},{b:.6f},{c:.6f}\n" for a, b, c in zip(t, x, y, strict=True)))
    return path


@pytest.fixture
def gentle_csv(tmp_path):
    """3 s from rest at 0.5 m/s^2 in X (0.05 in Y): a path the rover drives."""
    t = np.arange(0, 3.0001, 0.05)
    return write_csv(tmp_path / "gentle.csv", t, 0.25 * t**2, 0.025 * t**2)


# ---- simulate: names, --force


def test_runs_that_differ_only_in_config_or_faults_keep_their_own_files(capsys, tmp_path):
    out = tmp_path / "o"
    plain, _ = simulate_json(capsys, "--path", "2", "--out", out)
    cfg = tmp_path / "heavy.toml"
    cfg.write_text("[crane]\nmass_kg = 14000\n")
    heavy, _ = simulate_json(capsys, "--path", "2", "--config", cfg, "--out", out)
    faulty, _ = simulate_json(capsys, "--path", "2", "--fault", "vision_dropout:start_s=3,duration_s=0.5", "--out", out)
    names = [Path(d["files"]["results"]).name for d in (plain, heavy, faulty)]
    assert names[0] == "simulate_path2_pi_kinematic_seed0.npz"  # the defaults keep the name they had
    assert len(set(names)) == 3 and all(n.startswith("simulate_path2_pi_kinematic_seed0") for n in names)
    assert {p.name for p in out.glob("*.npz")} == set(names)
    assert load_result(out / names[0]).metrics["max_error_m"] == plain["max_error_m"]
    assert load_result(out / names[1]).meta["params"]["crane"]["mass_kg"] == 14000


def test_sensors_are_in_the_name(capsys, tmp_path):
    d, _ = simulate_json(capsys, "--path", "3", "--controller", "empc-preview", "--sensors", "vision,telemetry",
                         "--out", tmp_path)
    assert Path(d["files"]["results"]).name == "simulate_path3_empc-preview_kinematic_seed0_vision+telemetry.npz"


def test_a_name_clash_is_refused_in_one_line_unless_force(capsys, tmp_path):
    d, _ = simulate_json(capsys, "--path", "1", "--out", tmp_path)
    files = {Path(f) for f in d["files"].values()}
    before = {f: f.read_bytes() for f in files}
    code, out, err = cli(capsys, "simulate", "--path", "1", "--seed", "0", "--out", tmp_path)
    assert code == 2 and out == ""
    line = one_error_line(err)
    assert "simulate_path1_pi_kinematic_seed0" in line and "--force" in line
    assert {f: f.read_bytes() for f in files} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([*(f.name for f in files), "lgcf-manifest.json"])
    again, _ = simulate_json(capsys, "--path", "1", "--out", tmp_path, "--force")
    assert again["files"] == d["files"] and again["max_error_m"] == d["max_error_m"]


# ---- simulate: figure and page


def values(data) -> np.ndarray:
    """A plotly trace's values as the page holds them (a list, or base64 data with its dtype)."""
    if isinstance(data, dict):
        return np.frombuffer(base64.b64decode(data["bdata"]), dtype=data["dtype"])
    return np.asarray(data, dtype=float)


def test_page_and_figure_show_limits_events_and_fault_windows(capsys, tmp_path):
    d, _ = simulate_json(capsys, "--path", "3", "--controller", "lqi", "--seed", "2",
                         "--fault", "vision_dropout:start_s=5,duration_s=1", "--out", tmp_path)
    page = Path(d["files"]["page"]).read_text(encoding="utf-8")
    assert Path(d["files"]["page"]).name.endswith(".html") and Path(d["files"]["figure"]).read_bytes()[:4] == b"\x89PNG"
    assert "<script src=" not in page and PLOTLY_JS in page  # plotly.js inlined: nothing fetched
    title = re.search(r"<title>(.*?)</title>", page).group(1)
    for word in ("path 3", "lqi", "kinematic fidelity", "sensors vision", "seed 2", "config the paper"):
        assert word in title
    for panel in ("crane (X): position", "trolley (Y): tracking error", "crane (X): speed", "crane (X): acceleration",
                  "combined tracking error", "position-loop limit", "speed limit"):
        assert panel in page
    assert "vision_dropout(start_s=5.0, duration_s=1.0)" in page and "fault windows" in page
    assert "motor currents" not in page and "bridge skew" not in page  # kinematic, rigid: neither is there
    figure = json.loads(re.search(r"Plotly.newPlot\(\s*\"run\",\s*(\[.*?\]),\s*\{", page, re.S).group(1))
    assert any(t["name"] == "crane (X): acceleration: acceleration" for t in figure)
    layout = re.search(r"\"shapes\":(\[.*?\])", page, re.S).group(1)
    shapes = json.loads(layout)
    limits = {round(s["y0"], 6) for s in shapes if s["type"] == "line" and s.get("y0") == s.get("y1")}
    p = FacilityParams()
    for value in (p.crane.accel_limit_mps2, p.trolley.accel_limit_mps2, p.crane.speed_limit_mps):
        assert round(value, 6) in limits and round(-value, 6) in limits
    windows = [s for s in shapes if s["type"] == "rect"]
    assert windows and all((s["x0"], s["x1"]) == (5.0, 6.0) for s in windows)


def test_drive_page_shows_currents_torques_and_skew(capsys, tmp_path, gentle_csv):
    d, err = simulate_json(capsys, "--path", gentle_csv, "--fidelity", "drive", "--sync", "cross-coupled",
                           "--out", tmp_path)
    assert "warning" not in err
    page = Path(d["files"]["page"]).read_text(encoding="utf-8")
    assert Path(d["files"]["page"]).name.startswith("simulate_gentle_pi_drive_seed0_cross-coupled_")
    for panel in ("crane (X): motor currents", "trolley (Y): motor torques", "bridge skew", "drive limit",
                  "current limit sqrt(2) I_N", "skew warning", "drive fidelity"):
        assert panel in page
    figure = json.loads(re.search(r"Plotly.newPlot\(\s*\"run\",\s*(\[.*?\]),\s*\{", page, re.S).group(1))
    result = load_result(d["files"]["results"])
    kt = FacilityParams().crane.motor.torque_constant_nm_per_a
    torque = next(t for t in figure if t["name"] == "crane (X): motor torques: motor0")
    t = result.signals["t_s"]
    at = np.searchsorted(t, values(torque["x"]))  # the page keeps each stretch's extremes, at their own times
    np.testing.assert_array_equal(t[at], values(torque["x"]))
    shaft = result.signals["motor0_crane_torque_nm"]
    np.testing.assert_array_equal(values(torque["y"]), shaft[at])
    assert values(torque["y"]).max() == shaft.max() and values(torque["y"]).min() == shaft.min()
    # the torque k_t i_q of the tick before t_k: within k_t |i| (i_d takes the rest), braking as well as driving
    current = result.signals["motor0_crane_current_a"]
    assert np.all(np.abs(shaft) <= 1.05 * kt * current + 1.0) and shaft.min() < 0.0 < shaft.max()
    assert np.max(np.abs(shaft)) > 0.5 * kt * current.max()
    shapes = json.loads(re.search(r"\"shapes\":(\[.*?\])", page, re.S).group(1))
    lines = {round(s["y0"], 6) for s in shapes if s["type"] == "line" and s.get("y0") == s.get("y1")}
    p = FacilityParams()
    assert round(drive_accel_limit_mps2(p.crane, p.drive, p.gravity_mps2), 6) in lines
    assert round(p.crane.motor.current_limit_a, 6) in lines


# ---- CSV paths the rover cannot drive


def test_a_speed_step_at_t0_warns_in_one_line_and_strict_refuses(capsys, tmp_path):
    t = np.arange(0, 6.0001, 1.0)
    step = write_csv(tmp_path / "step.csv", t, 3.0 * t, 0 * t)
    code, out, err = cli(capsys, "simulate", "--path", step, "--out", tmp_path / "o")
    assert code == 0
    warnings = [line for line in err.splitlines() if line.startswith("lgcf: warning:")]
    assert len(warnings) == 1 and "speed step at t = 0 s" in warnings[0] and "3 m/s" in warnings[0], err
    code, out, err = cli(capsys, "simulate", "--path", step, "--strict", "--out", tmp_path / "s")
    assert code == 2 and "speed step at t = 0 s" in one_error_line(err) and not (tmp_path / "s").exists()


def test_speed_and_acceleration_beyond_the_rover_name_time_and_value(capsys, tmp_path):
    t = np.arange(0, 8.0001, 0.05)
    v = np.minimum(2.0 * t, 5.0)  # 2 m/s^2 up to 5 m/s (reached at 2.5 s)
    x = np.concatenate([[0], np.cumsum((v[1:] + v[:-1]) / 2 * 0.05)])
    fast = write_csv(tmp_path / "fast.csv", t, x - 18, 0 * t)
    code, _, err = cli(capsys, "simulate", "--path", fast, "--out", tmp_path / "o")
    assert code == 0
    speed = [line for line in err.splitlines() if "rover speed" in line]
    accel = [line for line in err.splitlines() if "rover acceleration" in line]
    assert len(speed) == 1 and re.search(r"rover speed 5 m/s at t = [2-8](\.\d+)? s", speed[0]), err
    assert len(accel) == 1 and re.search(r"rover acceleration 2 m/s\^2 at t = [0-2](\.\d+)? s", accel[0]), err
    assert all(line.startswith("lgcf: warning:") for line in (*speed, *accel))
    code, _, err = cli(capsys, "simulate", "--path", fast, "--strict", "--out", tmp_path / "s")
    assert code == 2 and "--strict" in one_error_line(err) and not (tmp_path / "s").exists()


def test_a_built_in_path_exported_to_csv_is_drivable(capsys, tmp_path):
    f = save_path_csv(builtin_path(3, seed=1), tmp_path / "p3.csv")
    code, _, err = cli(capsys, "simulate", "--path", f, "--strict", "--out", tmp_path / "o")
    assert code == 0 and "warning" not in err and "error" not in err


# ---- lgcf export


@pytest.fixture
def run_file(capsys, tmp_path):
    d, _ = simulate_json(capsys, "--path", "2", "--controller", "lqi", "--seed", "3", "--out", tmp_path / "runs")
    return Path(d["files"]["results"])


def test_export_csv_has_units_and_the_exact_values(capsys, run_file):
    code, out, err = cli(capsys, "export", run_file)
    assert code == 0, err
    csv = run_file.with_suffix(".csv")
    header = csv.read_text().splitlines()[0].split(",")
    signals = load_result(run_file).signals
    assert header[0] == "t_s [s]" and "crane_speed_mps [m/s]" in header and "crane_position_m [m]" in header
    assert [h.split(" [")[0] for h in header] == list(signals)
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    for j, name in enumerate(signals):
        np.testing.assert_array_equal(table[:, j], signals[name])


def test_export_mat_with_chosen_signals(capsys, run_file, tmp_path):
    out = tmp_path / "x" / "run.mat"
    code, _, err = cli(capsys, "export", run_file, "--format", "mat", "--signals", "error_m", "trolley_speed_mps",
                       "--out", out)
    assert code == 0, err
    mat = scipy.io.loadmat(out)
    signals = load_result(run_file).signals
    assert {k for k in mat if not k.startswith("__")} == {"t_s", "error_m", "trolley_speed_mps", "units", "meta"}
    np.testing.assert_array_equal(mat["trolley_speed_mps"][:, 0], signals["trolley_speed_mps"])
    assert str(mat["units"]["trolley_speed_mps"][0, 0][0]) == "m/s"
    assert json.loads(str(mat["meta"][0]))["meta"]["seed"] == 3


@pytest.mark.parametrize("argv, fragment", [
    (["--format", "parquet"], "--format = 'parquet': not offered (it needs pyarrow"),
    (["--format", "xlsx"], "--format = 'xlsx': must be one of csv, mat"),
    (["--signals", "crane_torque_nm"], "--signals 'crane_torque_nm': not a signal of"),
])
def test_export_refuses_in_one_line_and_writes_nothing(capsys, run_file, argv, fragment):
    before = sorted(p.name for p in run_file.parent.iterdir())
    code, out, err = cli(capsys, "export", run_file, *argv)
    assert code == 2 and fragment in one_error_line(err)
    assert sorted(p.name for p in run_file.parent.iterdir()) == before


def test_export_never_writes_over_a_folder_or_from_a_foreign_file(capsys, run_file, tmp_path):
    (tmp_path / "taken.csv").mkdir()
    code, _, err = cli(capsys, "export", run_file, "--out", tmp_path / "taken.csv")
    assert code == 2 and "is a folder" in one_error_line(err)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    code, _, err = cli(capsys, "export", junk)
    assert code == 2 and "not an lgcf results file" in one_error_line(err) and not (tmp_path / "junk.csv").exists()


# ---- lgcf compare


def test_compare_sets_metrics_side_by_side_with_differences(capsys, tmp_path):
    a, _ = simulate_json(capsys, "--path", "2", "--controller", "pi", "--out", tmp_path)
    b, _ = simulate_json(capsys, "--path", "2", "--controller", "lqi", "--out", tmp_path)
    page = tmp_path / "cmp.html"
    code, out, err = cli(capsys, "compare", a["files"]["results"], b["files"]["results"], "--out", page, "--json")
    assert code == 0, err
    d = json.loads(out)
    assert [r["controller"] for r in d["runs"]] == ["pi", "lqi"]
    m = d["metrics"]
    assert m["max_error_m"]["values"] == [a["max_error_m"], b["max_error_m"]]
    assert m["max_error_m"]["differences"] == [None, b["max_error_m"] - a["max_error_m"]]
    assert m["crane.rms_error_m"]["values"] == [a["crane"]["rms_error_m"], b["crane"]["rms_error_m"]]
    html = page.read_text(encoding="utf-8")
    assert "<script src=" not in html and PLOTLY_JS in html and "Plotly.newPlot" in html and "simulate_path2_lqi_kinematic_seed0" in html
    assert f"{b['max_error_m'] - a['max_error_m']:.6g}" in html
    code, _, err = cli(capsys, "compare", a["files"]["results"], b["files"]["results"], "--out", page)
    assert code == 2 and "--force" in one_error_line(err)
    code, out, _ = cli(capsys, "compare", a["files"]["results"], b["files"]["results"], "--out", page, "--force")
    assert code == 0 and "max_error_m" in out


def test_compare_needs_two_runs(capsys, run_file, tmp_path):
    code, _, err = cli(capsys, "compare", run_file, "--out", tmp_path / "c.html")
    assert code == 2 and "at least 2" in one_error_line(err) and not (tmp_path / "c.html").exists()


# ---- lgcf info


def test_info_lists_every_parameter_with_unit_and_allowed_values(capsys):
    code, out, _ = cli(capsys, "info")
    assert code == 0
    rows = {line.split()[0]: line for line in out.splitlines() if line.strip()}
    assert re.search(r"crane\.mass_kg\s+12000\.0\s+kg\s+a number in \[1, 1e\+10\] kg", rows["crane.mass_kg"])
    assert "one of rigid, planar" in rows["bridge.model"]
    assert "an integer in [1, prediction_horizon]" in rows["position_loop.crane.mpc.control_horizon"]
    assert "crane.a_max_mps2" in rows  # the derived quantities stay
    code, out, _ = cli(capsys, "info", "--json")
    d = json.loads(out)
    assert d["crane.a_max_mps2"] == pytest.approx(1.5595, abs=1e-4) and "parameters" in d

    def leaves(tree, prefix=""):
        for k, v in tree.items():
            yield from leaves(v, f"{prefix}{k}.") if isinstance(v, dict) else [f"{prefix}{k}"]

    written = {*leaves(d["parameters"]), "plant"}  # plant: a table of overrides, empty here
    unset = set(d["fields"]) - written  # optional parameters derived unless set (bridge.cable_force_n)
    assert written <= set(d["fields"]) and unset and all(d["fields"][k]["value"] is None for k in unset)
    assert d["fields"]["crane.accel_limit_mps2"] == {
        "value": 1.558, "unit": "m/s^2", "allowed": "a number in [0.01, 100] m/s^2", "lo": 0.01, "hi": 100,
        "lo_open": False, "hi_open": False, "integer": False}
    assert d["fields"]["bridge.sync"]["choices"] == ["independent", "master-slave", "cross-coupled"]
    for key, f in d["fields"].items():
        assert f["allowed"], key
        if "lo" in f and not isinstance(f["value"], list | type(None)):
            assert (f["lo"] is None or f["value"] >= f["lo"]) and (f["hi"] is None or f["value"] <= f["hi"]), key


# ---- lgcf drive


def test_drive_default_ramp_is_one_the_drives_reach(capsys, tmp_path):
    code, out, err = cli(capsys, "drive", "--axis", "trolley", "--speed-profile", "ramp", "--duration", "0.4",
                         "--json", "--out", tmp_path)
    assert code == 0, err
    p = FacilityParams()
    reach = drive_accel_limit_mps2(p.trolley, p.drive, p.gravity_mps2)
    assert reach < p.trolley.accel_limit_mps2  # the paper's 2.608 m/s^2 is beyond the trolley's drives
    with np.load(tmp_path / "drive_signals.npz") as s:
        slope = np.max(np.diff(s["speed_command_mps"]) / np.diff(s["t_s"]))
        assert slope == pytest.approx(reach, rel=1e-9)
        assert np.max(s["speed_mps"]) > 0.9 * reach * 0.4 - 0.05  # the axis keeps up with it


def test_drive_writes_into_out_by_default_and_never_over_an_earlier_run(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli(capsys, "drive", "--duration", "0.01", "--json")
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["drive.png", "drive_signals.npz",
                                                                   "drive_summary.json", "lgcf-manifest.json"]
    before = (tmp_path / "out" / "drive_summary.json").read_bytes()
    code, _, err = cli(capsys, "drive", "--duration", "0.02")
    assert code == 2 and "drive_signals.npz exists" in one_error_line(err) and "--force" in err
    assert (tmp_path / "out" / "drive_summary.json").read_bytes() == before
    code, _, err = cli(capsys, "drive", "--duration", "0.02", "--force", "--json")
    assert code == 0 and (tmp_path / "out" / "drive_summary.json").read_bytes() != before


# ---- the Dask dashboard


def test_a_study_on_a_scheduler_prints_the_dashboard_once(capsys, tmp_path):
    distributed = pytest.importorskip("distributed")
    scenario = tmp_path / "s.toml"
    scenario.write_text('path = "2"\ncontroller = "pi"\nfidelity = "kinematic"\nruns = 2\nseed = 1\n\n'
                        '[distributions."sensors.vision_noise_m"]\nkind = "uniform"\nlow = 0.005\nhigh = 0.02\n')
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
        code, _, err = cli(capsys, "sweep", scenario, "--out", tmp_path / "o", "--scheduler", c.scheduler_address,
                           "--json")
        port = c.scheduler.services["dashboard"].port
    assert code == 0, err
    lines = [line for line in err.splitlines() if "dashboard" in line]
    assert len(lines) == 1 and re.fullmatch(rf"lgcf: Dask dashboard: http://[\w.-]+:{port}/status", lines[0]), err


# ---- the pages in a browser


@pytest.mark.slow
def test_run_page_and_comparison_render_in_a_browser(capsys, tmp_path):
    """Headless Chromium loads a run's page and a comparison: no console error, every trace drawn."""
    import browser

    a, _ = simulate_json(capsys, "--path", "2", "--out", tmp_path)
    b, _ = simulate_json(capsys, "--path", "2", "--controller", "lqi", "--fault",
                         "vision_dropout:start_s=3,duration_s=0.5", "--out", tmp_path)
    look = browser.inspect(Path(b["files"]["page"]), tmp_path / "run.png")
    assert look["errors"] == [] and look["contrast"] > 0.05 and set(look["plots"]) == {"run"}
    n, drawn, _, _ = look["plots"]["run"]
    assert n == drawn >= 2 * 2 + 2 * 1 + 2 * 2 + 2 * 1 + 1  # positions with the rover, dP, speeds, accelerations, dP
    code, _, err = cli(capsys, "compare", a["files"]["results"], b["files"]["results"], "--out", tmp_path / "c.html")
    assert code == 0, err
    look = browser.inspect(tmp_path / "c.html", tmp_path / "cmp.png")
    assert look["errors"] == [] and look["contrast"] > 0.05
    assert look["plots"]["overlay"][0] == look["plots"]["overlay"][1] == 2 + 2 * 7


def test_compare_overlays_the_motors_where_every_run_has_them():
    from types import SimpleNamespace

    from lgcf.cli.compare import overlay_figure

    t = np.linspace(0.0, 1.0, 11)
    base = {"t_s": t, "rover_x_m": t, "rover_y_m": t, "error_m": 0 * t,
            **{f"{a}_{k}": t for a in ("crane", "trolley") for k in ("position_m", "error_m", "speed_mps")}}
    drive = {**base, "motor0_crane_current_a": np.sin(t), "motor1_crane_current_a": np.cos(t),
             "motor2_trolley_current_a": t, "motor0_crane_torque_nm": t, "motor1_crane_torque_nm": 2 * t,
             "motor2_trolley_torque_nm": -t}
    runs = [SimpleNamespace(signals=s) for s in (drive, drive)]
    fig = overlay_figure(runs, ["a", "b"])
    titles = [a.text for a in fig.layout.annotations]
    assert "crane: largest motor |i| (A)" in titles and "trolley: summed motor torque (N m)" in titles
    ys = [np.asarray(tr.y) for tr in fig.data if tr.name == "a"]
    assert any(len(y) == len(t) and np.array_equal(y, np.maximum(np.sin(t), np.cos(t))) for y in ys)
    assert any(len(y) == len(t) and np.array_equal(y, 3 * t) for y in ys)
    mixed = overlay_figure([SimpleNamespace(signals=drive), SimpleNamespace(signals=base)], ["a", "b"])
    assert not any("motor" in a.text for a in mixed.layout.annotations)
