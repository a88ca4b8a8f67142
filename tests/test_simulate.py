"""Kinematic closed loop: constraints respected, seed reproducibility, results round trip, controller ranking."""

import numpy as np
import pytest

from lgcf.events import EventKind, read_events
from lgcf.params import FacilityParams, with_values
from lgcf.paths import builtin_path
from lgcf.sim.api import simulate
from lgcf.sim.results import load_result


@pytest.mark.parametrize("path", [1, 2, 3, 4])
@pytest.mark.parametrize("controller", ["pi", "lqi"])
def test_paths_run_within_constraints(path, controller):
    r = simulate(path, controller, seed=1)
    p = FacilityParams()
    s = r.signals
    assert r.metrics["constraint_violations"] == 0
    for name in ("crane", "trolley"):
        ax = p.axis(name)
        assert np.max(np.abs(s[f"{name}_position_m"])) <= ax.travel_m
        assert np.max(np.abs(s[f"{name}_speed_mps"])) <= ax.speed_limit_mps
    # independent recomputation of the combined error from the logged signals
    dP = np.hypot(s["crane_position_m"] - s["rover_x_m"], s["trolley_position_m"] - s["rover_y_m"])
    assert r.metrics["max_error_m"] == pytest.approx(np.max(dP))
    assert r.metrics["rms_error_m"] == pytest.approx(np.sqrt(np.mean(dP**2)))
    assert r.metrics["eps_h"] == pytest.approx(0.625 * np.max(dP))


def test_lqi_tracks_better_than_pi():
    for path in (1, 2, 3, 4):
        pi, lqi = (simulate(path, c, seed=0).metrics for c in ("pi", "lqi"))
        assert lqi["max_error_m"] < pi["max_error_m"] and lqi["rms_error_m"] < pi["rms_error_m"]


def test_same_seed_same_numbers_other_seed_differs():
    a, b, c = simulate(3, "lqi", seed=5), simulate(3, "lqi", seed=5), simulate(3, "lqi", seed=6)
    assert all(np.array_equal(a.signals[k], b.signals[k]) for k in a.signals)
    assert not np.array_equal(a.signals["error_m"], c.signals["error_m"])


def test_noise_free_ideal_loop_follows_a_slow_path_closely():
    """With no sensor noise and no delay, LQI on path 1 must be far better than with the paper's sensors."""
    quiet = with_values(FacilityParams(), {"sensors.vision_noise_m": 0.0, "sensors.vision_delay_samples": 0,
                                           "sensors.scale_noise_m": 0.0,
                                           # noiseless frames of the standing Y axis repeat bit for bit, which
                                           # the supervisor takes for a frozen camera and its watchdog for a
                                           # lost rover (docs/faults.md): lifted here
                                           "supervisor.vision_stale_s": 3600.0})
    noisy = simulate(1, "lqi", params=FacilityParams(), seed=0).metrics["max_error_m"]
    clean = simulate(1, "lqi", params=quiet, seed=0).metrics["max_error_m"]
    assert clean < 0.8 * noisy


def test_speed_loop_lag_increases_error():
    lag = with_values(FacilityParams(), {"position_loop.speed_loop_tau_s": 0.1})
    assert simulate(4, "lqi", params=lag).metrics["rms_error_m"] > simulate(4, "lqi").metrics["rms_error_m"]


def test_reference_past_the_edge_never_crosses_travel():
    """A rover driving out of the field: the crane stops at +40 m within its acceleration limit."""
    class Runaway:
        name = "runaway"
        duration_s = 40.0

        def at(self, t):
            t = np.asarray(t, dtype=float)
            x = np.minimum(20.0 + 4.0 * t, 80.0)
            return x, np.zeros_like(t), np.full_like(t, 4.0), np.zeros_like(t)

    from lgcf.paths import DesiredPath

    t = np.arange(0, 40.0, 1e-3)
    x, y, vx, vy = Runaway().at(t)
    path = DesiredPath("runaway", t, x, y, vx, vy, np.gradient(vx, t), np.zeros_like(t))
    unsupervised = with_values(FacilityParams(), {"supervisor.enabled": 0})
    for c in ("pi", "lqi"):
        r = simulate(path, c, params=unsupervised)
        assert r.metrics["constraint_violations"] == 0 and r.metrics["events"] == []
        assert np.max(r.signals["crane_position_m"]) <= 40.0
        assert r.signals["crane_position_m"][-1] > 39.9  # waits at the edge of travel
        r = simulate(path, c)  # supervised: the growing error trips a controlled stop
        kinds = [e.kind for e in read_events(r.metrics["events"])]
        assert kinds == [EventKind.TRIP, EventKind.STANDSTILL] and r.metrics["constraint_violations"] == 0
        assert np.max(r.signals["crane_position_m"]) <= 40.0 and r.signals["crane_speed_mps"][-1] == 0.0


def test_result_file_loads_back(tmp_path):
    r = simulate(2, "pi", seed=2)
    back = load_result(r.save(tmp_path / "r.npz"))
    assert back.metrics == r.metrics and back.meta["seed"] == 2
    assert np.array_equal(back.signals["error_m"], r.signals["error_m"])


def test_bad_arguments():
    from lgcf.errors import LgcfError

    with pytest.raises(LgcfError, match="fidelity"):
        simulate(1, "pi", fidelity="quantum")
    with pytest.raises(LgcfError, match="seed"):
        simulate(1, "pi", seed=-1)
    with pytest.raises(LgcfError):
        simulate(7, "pi")


def test_builtin_path_is_used_as_given():
    path = builtin_path(1, seed=3)
    assert simulate(path, "lqi", seed=3).metrics == simulate(1, "lqi", seed=3).metrics


def test_scenario_object_runs_like_simulate():
    from lgcf.sim.api import Scenario

    r = Scenario(path=2, controller="empc", seed=3).run()
    assert r.metrics == simulate(2, "empc", seed=3).metrics
    assert set(r.meta["formulation_keys"]) == {"crane", "trolley"}


@pytest.mark.parametrize("path", [1, 2, 3, 4])
def test_preview_on_the_estimator_beats_the_papers_explicit_mpc(path):
    """Beyond the paper: the preview MPC on the rover estimator at least halves the paper's error."""
    paper = simulate(path, "empc", "drive", seed=7).metrics
    preview = simulate(path, "empc-preview", "drive", seed=7).metrics
    assert preview["max_error_m"] < 0.5 * paper["max_error_m"]
    assert preview["rms_error_m"] < 0.25 * paper["rms_error_m"]
    assert preview["constraint_violations"] == 0
