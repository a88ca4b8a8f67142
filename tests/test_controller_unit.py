"""The controller unit: what it receives is what a real controller receives, its state is explicit, and a
packet log replays a run's commands bit for bit."""

import json
import subprocess
import sys

import numpy as np
import pytest

from lgcf.controller.intake import IS_LATE, IS_OVERFLOW, QUEUE_SLOTS, intake_config, intake_state, intake_step
from lgcf.controller.packets import read_log, replay_log
from lgcf.controller.unit import ControllerUnit
from lgcf.errors import LgcfError
from lgcf.params import FacilityParams, with_plant_values, with_values
from lgcf.paths import DesiredPath, load_path
from lgcf.safety.faults import Fault
from lgcf.sim.api import prepare_run, simulate


def commands(result) -> np.ndarray:
    return np.column_stack([result.signals["crane_speed_cmd_mps"], result.signals["trolley_speed_cmd_mps"]])


def short_path(duration=3.0):
    t = np.arange(0, duration, 1e-3)
    a = np.where(t < 1.5, 1.0, 0.0)
    v = np.minimum(t, 1.5)
    p = np.where(t < 1.5, 0.5 * t**2, 1.125 + 1.5 * (t - 1.5))
    return DesiredPath("short", t, p - 38.0, p - 8.0, v, v, a, a)


@pytest.mark.parametrize("controller, fidelity, faults", [
    ("pi", "kinematic", ()),
    ("empc-preview", "kinematic", (Fault("vision_dropout", start_s=3.0, duration_s=1.0),
                                   Fault("vision_outlier", start_s=6.0))),
    ("lqi", "kinematic", (Fault("vision_freeze", start_s=2.0, duration_s=0.5),)),
    ("empc", "drive", ()),
])
def test_a_packet_log_replays_the_runs_commands_bit_for_bit(controller, fidelity, faults):
    path = short_path() if fidelity == "drive" else 3
    result = simulate(path, controller, fidelity, faults=faults, packet_log=True)
    replay = replay_log(result.packet_log, "log")
    assert np.array_equal(replay.commands_mps, commands(result))
    assert np.array_equal(replay.reference_m[:, 0], result.signals["reference_x_m"])
    assert [e.as_dict() for e in replay.events] == [e for e in result.metrics["events"] if e["event"] != "fault"]


def test_a_planar_bridges_log_replays_its_skew_stop():
    """The measured skew and the scales' state reach the unit as inputs: a replay trips where the run did."""
    params = with_values(FacilityParams(), {"bridge.model": "planar", "bridge.sync": "independent",
                                            "supervisor.skew_warning_m": 2e-5, "supervisor.skew_stop_m": 5e-5})
    result = simulate(short_path(), "pi", "drive", params, packet_log=True)
    replay = replay_log(result.packet_log, "log")
    assert np.array_equal(replay.commands_mps, commands(result))
    kinds = [e["event"] for e in result.metrics["events"]]
    assert "trip" in kinds and [e.as_dict()["event"] for e in replay.events] == kinds


def test_the_unit_reads_nothing_of_the_future():
    """A fault on the camera from 6 s on changes no command before its first frame could arrive."""
    clean = commands(simulate(3, "empc-preview"))
    faulty = simulate(3, "empc-preview", faults=(Fault("vision_outlier", start_s=6.0),))
    t = faulty.signals["t_s"]
    first_arrival = 6.0 + FacilityParams().sensors.vision_period_s  # the frame taken at 6 s, one frame late
    before = t < first_arrival - 1e-9
    assert np.array_equal(commands(faulty)[before], clean[before])
    assert not np.array_equal(commands(faulty), clean)


def test_the_units_state_is_explicit_copyable_and_restorable():
    params = FacilityParams()
    run = prepare_run(load_path("2", seed=1, params=params), params, "empc-preview", 1)
    unit, packets, Ts = run.unit, run.packets, params.position_loop.Ts
    arrival = packets[:, 0]

    def step(u, k):
        new = packets[(arrival > (k - 1) * Ts + 1e-12) & (arrival <= k * Ts + 1e-12)]
        return u.step(k, new, run.x0_m + 0.001 * k, (0.01 * k, 0.0))

    unit.reset()
    for k in range(300):
        step(unit, k)
    twin, saved = unit.copy(), unit.state()
    fresh = ControllerUnit(params, "empc-preview", run.rover_m[0], run.x0_m, "vision")
    fresh.load_state(json.loads(json.dumps({k: v.tolist() for k, v in saved.items()})))  # through JSON
    for k in range(300, 600):
        v = step(unit, k)
        assert np.array_equal(v, step(twin, k)) and np.array_equal(v, step(fresh, k)), k
    unit.reset()
    restarted = ControllerUnit(params, "empc-preview", run.rover_m[0], run.x0_m, "vision")
    for k in range(50):
        assert np.array_equal(step(unit, k), step(restarted, k))


def test_the_unit_is_built_from_the_nominal_parameters_only():
    nominal = FacilityParams()
    other_truth = with_plant_values(nominal, {"sensors.vision_noise_m": 0.05, "crane.mass_kg": 15000.0,
                                              "sensors.vision_delay_samples": 2})
    a = ControllerUnit(nominal, "empc-preview", (0.0, 0.0), (0.0, 0.0), "vision")
    b = ControllerUnit(other_truth, "empc-preview", (0.0, 0.0), (0.0, 0.0), "vision")
    for x, y in zip((*a._u1, *a._u2), (*b._u1, *b._u2), strict=True):
        assert np.array_equal(x, y, equal_nan=True)


def test_late_and_overflowing_packets_are_counted_not_used():
    params = FacilityParams()
    cfg = intake_config(params, (0.0, 0.0))
    state = intake_state(cfg)
    slots, held = np.zeros((8, 3)), np.zeros((2, 2))
    T = params.sensors.vision_period_s
    frame = lambda j, arrival, x: np.array([[arrival, 0.0, j * T, x, x]])  # noqa: E731
    intake_step(cfg, state, frame(0, T, 1.0), T, slots, held)  # frame 0 decided at its arrival
    assert held[0, 0] == 1.0
    intake_step(cfg, state, np.zeros((0, 5)), 3 * T, slots, held)  # frames 1 and 2 due, never came: dropouts
    intake_step(cfg, state, frame(1, 3 * T, 5.0), 3 * T, slots, held)  # frame 1 arrives after its slot
    assert state[IS_LATE] == 1.0 and held[0, 0] == 1.0
    intake_step(cfg, state, frame(3 + QUEUE_SLOTS, 3 * T, 9.0), 3 * T, slots, held)
    assert state[IS_OVERFLOW] == 1.0


def test_a_log_that_is_not_one_is_refused_in_one_line():
    with pytest.raises(LgcfError, match="not an lgcf packet log"):
        read_log("t,x\n1,2\n", "f.csv")
    with pytest.raises(LgcfError, match="format = 7, must be 1"):
        read_log("# lgcf packet log, format = 7\n", "f.csv")
    text = simulate(short_path(0.5), "pi", packet_log=True).packet_log
    with pytest.raises(LgcfError, match="stream 'radar'"):
        read_log(text.replace(",axes,", ",radar,", 1), "f.csv")
    with pytest.raises(LgcfError, match="packet log: sensors = 'vision,telemetry'"):
        simulate(short_path(0.5), "empc-preview", sensors=("vision", "telemetry"), packet_log=True)


def test_simulate_log_packets_then_replay_on_the_command_line(tmp_path):
    def lgcf(*args):
        return subprocess.run([sys.executable, "-m", "lgcf", *args], capture_output=True, text=True, timeout=600)

    done = lgcf("simulate", "--path", "3", "--controller", "lqi", "--log-packets", "--out", str(tmp_path), "--json")
    assert done.returncode == 0, done.stderr
    files = json.loads(done.stdout)["files"]
    log = tmp_path / "simulate_path3_lqi_kinematic_seed0_packets.csv"
    assert log.is_file() and "packets" in files
    done = lgcf("replay", str(log), "--out", str(tmp_path / "replay"), "--json")
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    table = np.genfromtxt(summary["files"]["commands"], delimiter=",", names=True)
    from lgcf.sim.results import load_result

    run = load_result(files["results"])
    assert np.array_equal(table["crane_speed_cmd_mps"], run.signals["crane_speed_cmd_mps"])
    assert np.array_equal(table["trolley_speed_cmd_mps"], run.signals["trolley_speed_cmd_mps"])
    assert summary["steps"] == len(run.signals["t_s"])
    bad = lgcf("replay", str(tmp_path / "missing.csv"), "--out", str(tmp_path / "r2"))
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and not (tmp_path / "r2").exists()
