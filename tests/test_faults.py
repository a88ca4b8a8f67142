"""Faults and the supervisor: each studied fault's outcome, bad fault specs, vision gating and coasting."""

import numpy as np
import pytest

from lgcf.controller.intake import run_intake
from lgcf.controller.packets import vision_packets
from lgcf.errors import LgcfError
from lgcf.params import FacilityParams
from lgcf.safety.faults import Fault, apply_vision_faults, load_faults, parse_fault
from lgcf.sensors.vision import VisionStream
from lgcf.studies.fault_study import RIDE_THROUGH_M, RIDE_THROUGH_MARGIN_M, STUDY, fault_table, verdict

EXPECTED = {  # LQI on path 3 at drive fidelity, seed 0: what the supervisor must do with each fault
    "vision_dropout(start_s=6.0, duration_s=0.2)": "rode through",
    "vision_dropout(start_s=6.0, duration_s=2.0)": "controlled stop",
    "vision_outlier(start_s=6.0, magnitude_m=0.5, axis=crane)": "rode through",
    "vision_freeze(start_s=6.0, duration_s=1.0)": "tracking degraded",  # 1.5 m: beyond the ride-through bound
    "encoder_burst(start_s=6.0, duration_s=1.0, factor=50.0)": "rode through",
    "encoder_loss(start_s=6.0, axis=crane, motor=0)": "rode through",
    "motor_failure(start_s=6.0, axis=crane, motor=0)": "rode through",
    "motor_failure(start_s=6.0, axis=trolley, motor=0)": "controlled stop",
    "bus_sag(start_s=6.0, duration_s=3.0, fraction=0.1)": "rode through",
    "rover_overrun(start_s=6.0, duration_s=2.0, accel_mps2=2.0, axis=crane)": "controlled stop",
}


@pytest.fixture(scope="module")
def table():
    return {r["fault"]: r for r in fault_table("lqi", 3, 0)}


@pytest.mark.slow
def test_every_studied_fault_has_its_outcome_and_no_field_crossing(table):
    baseline = table["none"]
    assert baseline["outcome"] == "rode through"
    for label, outcome in EXPECTED.items():
        row = table[label]
        assert row["outcome"] == outcome, label
        assert not row["field_crossed"] and row["constraint_violations"] == 0, label
        if label.startswith("vision_freeze"):  # coasted 1 s through the turn, then one step back: no runaway
            assert baseline["max_error_m"] + 0.5 < row["max_error_m"] < FacilityParams().supervisor.tracking_error_limit_m
            assert "trip_t_s" not in row  # no trip, but not ridden through
        elif outcome == "rode through":
            assert row["max_error_m"] <= max(RIDE_THROUGH_M, baseline["max_error_m"] + RIDE_THROUGH_MARGIN_M), label
        else:  # a controlled stop: tripped, then at standstill within the braking time from 5 m/s
            assert row["trip_t_s"] >= 6.0 and 0.0 < row["stop_duration_s"] < 5.0 / 1.2 + 0.1, label
    assert table["vision_outlier(start_s=6.0, magnitude_m=0.5, axis=crane)"]["vision_frames_rejected"] == 1
    lost = table["vision_dropout(start_s=6.0, duration_s=8.0)"]  # the rover lost: stopped within the stale limit
    assert lost["outcome"] == "controlled stop"
    assert lost["detected_after_s"] <= FacilityParams().supervisor.vision_stale_s + FacilityParams().position_loop.Ts
    assert len(table) == len(STUDY) + 1



@pytest.mark.slow
def test_the_documented_lqi_fault_table_is_the_study(table):
    """docs/faults.md, "Fault table": the LQI table row for row as its command prints it
    (``markdown_table(fault_table('lqi', 3, 0))``), so a change that moves a figure fails until the doc moves."""
    from pathlib import Path

    from lgcf.studies.fault_study import markdown_table

    text = (Path(__file__).resolve().parents[1] / "docs" / "faults.md").read_text()
    documented = text.split("\nLQI (the paper's controller with the held reference):\n\n", 1)[1].split("\n\n", 1)[0]
    printed = [line for line in markdown_table(list(table.values())).splitlines() if line.startswith("|")]
    assert documented.splitlines() == printed

def test_ride_through_is_judged_against_the_stated_bound():
    """"rode through" only within the stated bound: the paper's 0.2 m, or the unfaulted run's max dP plus
    0.05 m where that is larger; a trip is a controlled stop whatever the error."""
    assert (RIDE_THROUGH_M, RIDE_THROUGH_MARGIN_M) == (0.2, 0.05)
    assert verdict({"max_error_m": 0.2}, 0.006) == "rode through"
    assert verdict({"max_error_m": 0.2001}, 0.006) == "tracking degraded"
    assert verdict({"max_error_m": 1.046}, 0.102) == "tracking degraded"  # a 2 s dropout reaching 1.05 m
    assert verdict({"max_error_m": 0.391}, 0.341) == "rode through"  # an unfaulted run above 0.2 m
    assert verdict({"max_error_m": 0.3911}, 0.341) == "tracking degraded"
    assert verdict({"max_error_m": 0.05, "trip_t_s": 7.0}, 0.10) == "controlled stop"


@pytest.mark.slow
def test_fault_table_renders_in_a_browser(table, tmp_path):
    """The fault study's section, as the reproduction's report shows it, in headless Chromium: each outcome
    coloured by its grade, its criterion stated, no table cut off."""
    import browser
    from lgcf.analysis.document import Document, html_page
    from lgcf.studies.report import fault_section

    page = tmp_path / "faults.html"
    page.write_text(html_page(Document("Faults", "lqi, path 3", [fault_section(
        {"controller": "lqi", "path": 3, "rows": list(table.values())})])))
    look = browser.inspect(page, tmp_path / "shot.png")
    browser.check_reader_view(look, plots=False)
    grades = {text: grade for grade, _, text in look["verdicts"]}
    assert grades["rode through"] == "good" and grades["tracking degraded"] == "bad"
    assert grades["controlled stop"] == "warn" and grades["no"] == "good"
    assert "at most 0.2 m (the paper&#x27;s bound) or, if larger, the same run&#x27;s without the fault plus 0.05 m" \
        in page.read_text()


def test_faults_from_toml_and_cli_text(tmp_path):
    f = tmp_path / "faults.toml"
    f.write_text('[[faults]]\nkind = "motor_failure"\naxis = "trolley"\nmotor = 1\nstart_s = 3\n'
                 '[[faults]]\nkind = "vision_dropout"\nstart_s = 1.5\nduration_s = 0.5\n')
    faults = load_faults(f)
    assert faults == (Fault("motor_failure", start_s=3.0, axis="trolley", motor=1),
                      Fault("vision_dropout", start_s=1.5, duration_s=0.5))
    assert parse_fault("bus_sag:start_s=2,duration_s=1,fraction=0.1") == Fault("bus_sag", 2.0, 1.0, fraction=0.1)


@pytest.mark.parametrize("text, fragment", [
    ("smoke:start_s=1", "--fault smoke.kind = 'smoke': must be one of vision_dropout, vision_outlier"),
    ("motor_failure:axis=bridge", "motor_failure.axis = 'bridge': must be one of crane, trolley"),
    ("motor_failure:axis=trolley,motor=2", "motor = 2: out of range, must be an integer in [0, trolley.n_motors - 1 = 1]"),
    ("bus_sag:fraction=1.5", "bus_sag.fraction = 1.5: out of range, must be a number in [0, 0.9]"),
    ("vision_dropout:start_s=-1", "start_s = -1.0: out of range, must be a number in [0, inf) s"),
    ("vision_dropout:colour=red", "vision_dropout.colour: unknown key for kind = 'vision_dropout' (allowed: kind, start_s, duration_s)"),
    ("vision_dropout:start_s", "key=value"),
])
def test_bad_fault_specs_are_refused(text, fragment):
    with pytest.raises(LgcfError) as info:
        parse_fault(text)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_faults_are_checked_like_the_parameters(tmp_path):
    """The same declarations (range, unit) and wording as the parameters, for Fault(...) and fault files."""
    with pytest.raises(LgcfError, match=r"^fraction = 1.5: out of range, must be a number in \[0, 0.9\]$"):
        Fault("bus_sag", fraction=1.5)
    with pytest.raises(LgcfError, match=r"^kind = 'smoke': must be one of vision_dropout, "):
        Fault("smoke")
    f = tmp_path / "f.toml"
    f.write_text('[[faults]]\nkind = "bus_sag"\nfraction = "a"\n')
    with pytest.raises(LgcfError) as info:
        load_faults(f)
    assert str(info.value) == f"{f}: faults[0].fraction = 'a': wrong type, must be a number in [0, 0.9]"
    f.write_text("faults = 3\n")
    with pytest.raises(LgcfError, match="faults = 3: must be an array of tables"):
        load_faults(f)


def test_drive_faults_need_drive_fidelity():
    from lgcf.sim.api import simulate

    with pytest.raises(LgcfError, match="fidelity drive"):
        simulate(3, "lqi", "kinematic", faults=(Fault("motor_failure", 1.0),))


def test_gating_rejects_outliers_and_coasts_through_dropouts_and_freezes():
    frames = np.arange(100) * 0.05
    truth = 2.0 * frames  # rover at 2 m/s
    z = truth + np.random.default_rng(0).normal(0, 0.01, 100)
    faulty = z.copy()
    faulty[40] += 0.5  # outlier
    faulty[60:70] = np.nan  # 0.5 s dropout
    faulty[80:85] = faulty[79]  # frozen camera
    packets = vision_packets(VisionStream(frames, faulty, faulty, 0.05, 1))
    t = np.arange(0.0, 5.0, 0.005)
    held, _, rejected = run_intake(FacilityParams(), (-1.0, -1.0), packets, t)
    assert list(rejected) == [1, 1]
    frame_of = np.floor(t / 0.05 + 1e-9).astype(int) - 1  # the newest frame decided at t (one frame late)
    seen = frame_of >= 0
    assert np.all(held[~seen] == -1.0) and np.max(np.abs(held[seen, 0] - truth[frame_of[seen]])) < 0.05
    # each frame of the dropout is the least-squares line through the last 10 accepted frames (numpy's polyfit)
    accepted = [j for j in range(60) if j != 40][-10:]
    line = np.polyfit(accepted, faulty[accepted], 1)
    for j in (60, 65, 69):
        k = np.flatnonzero(frame_of == j)[0]
        assert held[k, 0] == pytest.approx(np.polyval(line, j), abs=1e-12)
    frozen = np.flatnonzero((frame_of >= 80) & (frame_of < 85))  # frozen frames are coasted through too
    assert np.max(np.abs(held[frozen, 0] - truth[frame_of[frozen]])) < 0.05 and held[frozen[-1], 0] != faulty[79]


def test_vision_faults_act_on_frames():
    t = np.arange(10) * 0.05
    z = np.arange(10.0)
    assert np.isnan(apply_vision_faults(t, z, 0, (Fault("vision_dropout", 0.1, 0.1),))[2:4]).all()
    frozen = apply_vision_faults(t, z, 0, (Fault("vision_freeze", 0.2, 0.1),))
    assert list(frozen[3:7]) == [3.0, 3.0, 3.0, 6.0]  # frames at 0.2 and 0.25 s repeat the one at 0.15 s
    assert apply_vision_faults(t, z, 1, (Fault("vision_outlier", 0.0, axis="crane"),))[0] == 0.0


def test_a_fault_kind_added_through_the_table_alone_runs(monkeypatch):
    """The recipe of docs/architecture.md: one FaultKind in FAULT_KINDS (its effect beside it) is a fault
    kind, parsed, checked, labelled and applied by its stage with nothing else changed. A vision bias (every
    frame of one axis offset from start_s on) shifts that axis's held frames by the bias once the gate has
    re-acquired the track, and nothing before start_s; an axis whose every motor fails gets no current from
    the fault's time on, and the supervisor stops the facility."""
    from lgcf.events import EventKind, read_events
    from lgcf.safety.faults import FAULT_KINDS, Combine, FaultKind, Target, Window
    from lgcf.sim.api import simulate

    def vision_bias(frame_t_s, z, f):
        z[frame_t_s >= f.start_s] += f.magnitude_m

    def axis_failure(drive, params, f):
        drive.motor_enable[drive.motors_of(f.axis)] = 0.0

    monkeypatch.setitem(FAULT_KINDS, "vision_bias", FaultKind(
        "vision_bias", ("start_s", "magnitude_m", "axis"), Target.VISION, Window.STEP, Combine.OFFSET, vision_bias,
        "frames + bias"))
    monkeypatch.setitem(FAULT_KINDS, "axis_failure", FaultKind(
        "axis_failure", ("start_s", "axis"), Target.MOTOR, Window.STEP, Combine.LOSS, axis_failure,
        "every motor of the axis off"))

    bias = parse_fault("vision_bias:start_s=4,magnitude_m=0.5,axis=trolley")
    assert bias == Fault("vision_bias", 4.0, magnitude_m=0.5, axis="trolley")
    clean, biased = simulate(1, "lqi", seed=1), simulate(1, "lqi", seed=1, faults=(bias,))
    t = clean.signals["t_s"]
    for name, shift in (("vision_x_m", 0.0), ("vision_y_m", 0.5)):
        d = biased.signals[name] - clean.signals[name]
        assert np.all(d[t < 4.0] == 0.0) and np.allclose(d[t > 6.0], shift, atol=1e-9), name
    with pytest.raises(LgcfError, match="unknown key for kind = 'vision_bias'"):
        parse_fault("vision_bias:start_s=4,duration_s=1")

    failure = parse_fault("axis_failure:start_s=6,axis=trolley")
    with pytest.raises(LgcfError, match="acts on the drives: it needs --fidelity drive"):
        simulate(3, "lqi", "kinematic", faults=(failure,))
    r = simulate(3, "lqi", "drive", seed=0, faults=(failure,))
    events = read_events(r.metrics["events"])
    assert [e.kind for e in events] == [EventKind.FAULT, EventKind.TRIP, EventKind.STANDSTILL]
    assert events[0].t_s == 6.0 and events[0].fault == "axis_failure(start_s=6.0, axis=trolley)"
    after = r.signals["t_s"] > 6.0 + 1e-9
    for m in (4, 5):
        assert np.all(r.signals[f"motor{m}_trolley_current_a"][after] == 0.0)
        assert np.any(r.signals[f"motor{m}_trolley_current_a"][~after] > 1.0)


def doc_table(section: str) -> list[list[str]]:
    """The cells of the table rows of docs/faults.md's ``## <section>`` whose first cell is `code`."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "faults.md").read_text()
    body = text.split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    return [[c.strip() for c in line.split("|")[1:-1]] for line in body.splitlines() if line.startswith("| `")]


def test_the_documented_fault_kinds_are_the_table():
    """docs/faults.md lists every kind of FAULT_KINDS with its fields, target, window, how it combines and
    its effect, no other; and each way of combining with its rule and its kinds."""
    from lgcf.safety.faults import FAULT_KINDS, Combine

    assert [tuple(r) for r in doc_table("Fault kinds")] == [
        (f"`{name}`", ", ".join(k.fields), k.target.value, k.window.name.lower(), k.combine.name.lower(), k.text)
        for name, k in FAULT_KINDS.items()]
    assert [tuple(r) for r in doc_table("How faults combine")] == [
        (f"`{c.name.lower()}`", c.value, ", ".join(f"`{n}`" for n, k in FAULT_KINDS.items() if k.combine is c))
        for c in Combine]


def test_the_documented_event_kinds_are_the_declared_list():
    from lgcf.events import EventKind

    assert [tuple(r) for r in doc_table("Events")] == [
        (f"`{k.value}`", ", ".join(k.details) or "-", k.meaning) for k in EventKind]
