"""Capabilities as data: a controller and a rover sensor registered here, through the registries alone (nothing
in src names them), run in ``simulate`` and in a two-design design study; every built-in record says what its
controller is."""

import json

import numpy as np
import pytest

from lgcf.errors import LgcfError
from lgcf.estimation.fusion import N_STATE, Channel
from lgcf.params import FacilityParams
from lgcf.position import registry
from lgcf.position.base import PositionController
from lgcf.sim import rover_sensors
from lgcf.sim.api import simulate
from lgcf.studies.design import run_design, spec_from_dict

CAMERA_PERIOD_S, CAMERA_LATENCY_S, CAMERA_NOISE_M, CAMERA_COST = 0.1, 0.02, 0.02, 3.0


class Follower(PositionController):
    """v(k) = v_r + gain (X_ref - X_u), its change limited to a_max Ts (Eq. 17)."""

    def __init__(self, axis, Ts, gain):
        super().__init__(axis, Ts, np.array([gain]), np.zeros(0))

    def command(self, position_m, speed_prev_mps, reference):
        want = reference[1] + self.parameters[0] * (reference[0] - position_m)
        step = self.axis.accel_limit_mps2 * self.Ts
        return float(np.clip(want, speed_prev_mps - step, speed_prev_mps + step))


def make_follower(params, axis):
    return Follower(params.axis(axis), params.position_loop.Ts, 2.0)


def camera_samples(desired, params, seed, faults):
    """A second camera: the rover's position every 0.1 s, 20 ms late, 2 cm of noise from its own generator."""
    t = np.arange(0.0, desired.duration_s, CAMERA_PERIOD_S)
    x, y, _, _ = desired.at(t)
    noise = np.random.default_rng([seed, 0x70]).normal(0.0, CAMERA_NOISE_M, size=(2, len(t)))
    nan = np.full(len(t), np.nan)
    return tuple(((t, t + CAMERA_LATENCY_S, z + n, nan),) for z, n in zip((x, y), noise, strict=True))


def camera_channels(params, bow_gain):
    h = np.zeros(N_STATE)
    h[0] = 1.0
    return (Channel(h, CAMERA_NOISE_M**2, CAMERA_PERIOD_S),)


@pytest.fixture
def toys():
    registry.register(registry.ControllerSpec("toy-follower", make_follower, preview=True))
    rover_sensors.register(rover_sensors.RoverSensorSpec("toy-camera", CAMERA_COST, "the rover's position",
                                                         camera_samples, camera_channels))
    yield
    del registry.CONTROLLERS["toy-follower"]
    del rover_sensors.ROVER_SENSORS["toy-camera"]


def test_a_registered_controller_and_sensor_run_in_simulate(toys):
    """The toy follower takes the fused reference of the vision and the toy camera: the camera's samples are
    used, its reference is nearer the rover than the vision's held frames, and the axes follow the rover."""
    alone = simulate("figure8", "toy-follower", seed=2)
    fused = simulate("figure8", "toy-follower", seed=2, sensors=("toy-camera", "vision"))
    assert fused.meta["sensors"] == ["vision", "toy-camera"]
    stats = fused.meta["sensor_stats"]["toy-camera"]
    n_samples = 2 * len(np.arange(0.0, fused.signals["t_s"][-1], CAMERA_PERIOD_S))
    assert 0.9 * n_samples < stats["used"] + stats["rejected"] <= n_samples
    s = fused.signals
    ref_error = np.hypot(s["reference_x_m"] - s["rover_x_m"], s["reference_y_m"] - s["rover_y_m"])
    held_error = np.hypot(s["vision_x_m"] - s["rover_x_m"], s["vision_y_m"] - s["rover_y_m"])
    assert ref_error.max() < held_error.max()
    assert fused.metrics["max_error_m"] < alone.metrics["max_error_m"]
    assert fused.metrics["max_error_m"] < 0.5


def test_sensors_beyond_the_vision_need_a_preview_controller(toys):
    with pytest.raises(LgcfError, match=r"only a preview controller \(empc-preview, mpc-preview, toy-follower\)"):
        simulate("figure8", "pi", sensors=("vision", "toy-camera"))


def test_a_registered_controller_and_sensor_run_a_design_study(toys, tmp_path):
    """Two designs, the vision alone and with the toy camera, in this process: both run, the camera adds its
    cost grade, and each design's runs are the simulate() runs of its controller and sensors."""
    spec = spec_from_dict({"fidelity": "kinematic", "paths": ["figure8"], "seeds": [2], "search": "grid",
                           "requirements": {"max_error_m": 0.5},
                           "variables": {"controller": ["toy-follower"], "sensors": ["vision", "vision,toy-camera"]}})
    result = run_design(spec, tmp_path / "d", workers=1, progress=False)
    assert result.summary["n_designs"] == 2 and result.summary["executed"] == 2
    rows = {r["sensors"]: r for r in json.loads((tmp_path / "d" / "designs.json").read_text())["designs"]}
    assert rows["vision,toy-camera"]["cost"] - rows["vision"]["cost"] == CAMERA_COST
    vision, camera = spec.designs()
    assert camera.sensors == ("vision", "toy-camera")
    for d in (vision, camera):
        record = json.loads((tmp_path / "d" / "runs" / f"{d.index:05d}.json").read_text())
        assert record["status"] == "ok"
        direct = simulate("figure8", "toy-follower", seed=2, sensors=d.sensors).metrics
        assert record["metrics"]["max_error_m"] == direct["max_error_m"]
    assert result.summary["recommended"]["controller"] == "toy-follower"


@pytest.mark.parametrize("name", tuple(registry.CONTROLLERS))
def test_a_record_says_what_its_controller_is(name):
    """compiled_step: it has a step kernel; explicit_law: it has a law; preview: its command moves with the
    reference speed (the others see only the reference position)."""
    spec, p = registry.controller_spec(name), FacilityParams()
    a, b = (registry.make_controller(name, p, "crane") for _ in range(2))
    assert (a.compiled_form() is not None) == spec.compiled_step
    assert (getattr(a, "law", None) is not None) == spec.explicit_law
    assert (a.step(0.0, 0.0, 0.01, 0.0) != b.step(0.0, 0.0, 0.01, 1.0)) == spec.preview


def test_a_name_is_registered_once():
    with pytest.raises(LgcfError, match="registered already"):
        registry.register(registry.ControllerSpec("pi", make_follower))


def test_the_command_lines_sensor_names_are_the_built_in_records():
    """The parser lists ``lgcf.choices.SENSORS`` without importing the registry: the same names, in order."""
    from lgcf.choices import SENSORS

    assert tuple(rover_sensors.ROVER_SENSORS) == SENSORS
