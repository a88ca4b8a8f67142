"""The rover watchdog: a lost sensor stream or a too uncertain estimate trips the controlled stop, in time,
with a reason; short dropouts and the unfaulted paths do not."""

import numpy as np
import pytest
from scipy.optimize import brentq

from lgcf.errors import LgcfError
from lgcf.events import EventKind, read_events
from lgcf.params import FacilityParams, with_values
from lgcf.safety.faults import Fault
from lgcf.safety.supervisor import REASONS
from lgcf.safety.watchdog import newest_accepted_age, watch_limits, watch_step
from lgcf.sampling import newest_age
from lgcf.sim.api import simulate

FULL = ("vision", "cable-angle", "telemetry")
FOREVER = 1000.0  # s: longer than every path
TS = FacilityParams().position_loop.Ts


def lost(kind: str, start_s: float = 0.0, duration_s: float = FOREVER) -> Fault:
    return Fault(kind, start_s=start_s, duration_s=duration_s)


ALL_LOST = (lost("vision_dropout"), lost("angle_dropout"), lost("telemetry_loss"))


def trips_of(result) -> list:
    return [e for e in read_events(result.metrics["events"]) if e.kind is EventKind.TRIP]


def watchdog_trips(result) -> list:
    """The trips of the rover watchdog (not of the tracking error)."""
    return [e for e in trips_of(result) if e.reason not in REASONS.values()]


def trip_of(result):
    trips = trips_of(result)
    assert len(trips) == 1, result.metrics["events"]
    return trips[0]


def max_error_while_tracking(result, trip_t_s: float) -> float:
    return float(np.max(result.signals["error_m"][result.signals["t_s"] < trip_t_s]))


def dead_reckoning_s(sigma_limit_m: float, accel_var: float, jerk_psd: float) -> float:
    """When a constant-acceleration estimate started at a known rest position with acceleration variance
    ``accel_var`` and white jerk ``jerk_psd`` reaches ``sigma_limit_m`` without a measurement:
    var(p) = accel_var t^4 / 4 + q t^5 / 20."""
    return brentq(lambda t: accel_var * t**4 / 4 + jerk_psd * t**5 / 20 - sigma_limit_m**2, 1e-6, 100.0)


def test_newest_age_counts_from_the_newest_sample_known():
    t = np.arange(8) * 0.5
    sample_t = np.array([0.0, 1.0, 0.5])  # the third arrives out of sequence: the newest stays 1.0
    known_t = np.array([0.5, 1.5, 2.0])
    assert np.allclose(newest_age(t, sample_t, known_t), [0.0, 0.5, 1.0, 0.5, 1.0, 1.5, 2.0, 2.5])
    assert np.allclose(newest_age(t, np.array([]), np.array([])), t)  # nothing ever: counted from the start


def test_the_first_stream_beyond_its_limit_or_the_deviation_trips():
    params = with_values(FacilityParams(), {"supervisor.vision_stale_s": 1.0, "supervisor.telemetry_stale_s": 0.5,
                                            "supervisor.estimate_sigma_limit_m": 0.3})
    n = 10
    age = np.full((n, 2, 2), 0.1)
    sigma = np.full((n, 2), 0.01)
    limits = watch_limits(params, ("vision", "telemetry"))

    def first_trip():
        return next(((k, *watch_step(age[k], sigma[k], limits)) for k in range(n)
                     if watch_step(age[k], sigma[k], limits)[0] >= 0), (-1,))

    assert first_trip()[0] == -1
    age[6:, 1, 1] = 0.6  # the telemetry of the trolley axis stale from step 6
    sigma[4:, 0] = np.nan  # no covariance: not watched
    age[:, 0, 0] = np.nan  # an excluded stream: not watched
    assert first_trip()[:3] == (6, 1, 1)
    sigma[3:, 1] = 0.31
    k, what, axis, value = first_trip()
    assert (k, what, axis) == (3, 2, 1) and value == pytest.approx(0.31)
    assert newest_accepted_age(age[3], 1) == pytest.approx(0.1)  # the trolley's newest accepted sample
    assert np.isnan(newest_accepted_age(np.full((2, 2), np.nan), 0))


def test_the_staleness_limits_are_parameters():
    params = with_values(FacilityParams(), {"supervisor.cable_angle_stale_s": 0.25})
    assert params.supervisor.cable_angle_stale_s == 0.25
    for value in (0.0, -1.0, 1e9):
        with pytest.raises(LgcfError, match="supervisor.vision_stale_s"):
            with_values(FacilityParams(), {"supervisor.vision_stale_s": value})


@pytest.mark.parametrize("controller", ["pi", "empc-preview"])
def test_a_rover_never_seen_trips_within_the_bound(controller):
    """No frame at all: the held reference's stream goes stale at supervisor.vision_stale_s; the preview's
    estimate passes its deviation limit after the dead-reckoning time of its own model, earlier."""
    params = FacilityParams()
    result = simulate(1, controller, "kinematic", params, faults=(lost("vision_dropout"),))
    trip = trip_of(result)
    if controller == "pi":
        bound, text = params.supervisor.vision_stale_s, "vision stale"
    else:
        est = params.estimator
        bound = dead_reckoning_s(params.supervisor.estimate_sigma_limit_m, est.start_accel_sigma_mps2**2,
                                 est.jerk_psd)
        text = "rover estimate too uncertain"
    assert bound <= trip.t_s <= bound + TS + 1e-9
    assert text in trip.reason
    assert any(e.kind is EventKind.STANDSTILL for e in read_events(result.metrics["events"]))
    assert np.all(result.signals["crane_speed_cmd_mps"][result.signals["t_s"] > trip.t_s] == 0.0)


def test_a_rover_never_seen_trips_at_drive_fidelity():
    params = FacilityParams()
    result = simulate(1, "empc-preview", "drive", params, faults=(lost("vision_dropout"),))
    trip = trip_of(result)
    est = params.estimator
    bound = dead_reckoning_s(params.supervisor.estimate_sigma_limit_m, est.start_accel_sigma_mps2**2, est.jerk_psd)
    assert bound <= trip.t_s <= bound + TS + 1e-9 and "too uncertain" in trip.reason
    still = [e for e in read_events(result.metrics["events"]) if e.kind is EventKind.STANDSTILL]
    assert len(still) == 1


def test_all_sensors_lost_trips_on_the_fused_estimate():
    params = FacilityParams()
    result = simulate(1, "empc-preview", "kinematic", params, faults=ALL_LOST, sensors=FULL)
    trip = trip_of(result)
    bound = dead_reckoning_s(params.supervisor.estimate_sigma_limit_m, params.estimator.start_accel_sigma_mps2**2,
                             params.fusion.jerk_psd)
    assert bound <= trip.t_s <= bound + TS + 1e-9 and "too uncertain" in trip.reason


MID_DROPOUT = (lost("vision_dropout", 6.0, 8.0),)


@pytest.mark.parametrize("controller, sensors, faults, last_sample", [
    ("pi", ("vision",), MID_DROPOUT, None),
    ("empc-preview", ("vision",), MID_DROPOUT, "5.950"),  # the last frame before 6 s (20 Hz)
    ("empc-preview", FULL, tuple(lost(k, 6.0, 8.0) for k in ("vision_dropout", "angle_dropout", "telemetry_loss")),
     "5.998"),  # the last cable-angle sample before 6 s (500 Hz)
])
def test_an_8_s_dropout_trips_before_the_frames_return(controller, sensors, faults, last_sample):
    """Before the watchdog the preview's 8 s dropout dead-reckoned until the frames returned at 14 s (path 1:
    9.8 m, 9.2 m with every sensor out); now the stop comes while tracking is still within the error limit,
    and its reason says since when the estimate dead-reckoned. (The held reference of the paper's
    controllers stops coasting after 2.5 s and the tracking-error test trips first.)"""
    params = FacilityParams()
    result = simulate(1, controller, "kinematic", params, faults=faults, sensors=sensors)
    trip = trip_of(result)
    assert 6.0 < trip.t_s <= 6.0 + params.supervisor.vision_stale_s + TS + 1e-9
    assert max_error_while_tracking(result, trip.t_s) < params.supervisor.tracking_error_limit_m
    if last_sample is not None:
        assert trip.reason.startswith("rover estimate too uncertain") and f"since {last_sample} s" in trip.reason


@pytest.mark.parametrize("sensor, kind", [("cable-angle", "angle_dropout"), ("telemetry", "telemetry_loss")])
def test_a_lost_stream_beside_a_good_vision_trips_by_its_staleness(sensor, kind):
    params = FacilityParams()
    result = simulate(3, "empc-preview", "kinematic", params, faults=(lost(kind, 6.0),), sensors=("vision", sensor))
    trip = trip_of(result)
    limit = getattr(params.supervisor, f"{sensor.replace('-', '_')}_stale_s")
    assert 6.0 + limit - 0.1 < trip.t_s <= 6.0 + limit + TS + 1e-9
    assert trip.reason.startswith(f"{sensor} stale")


def test_a_tighter_limit_from_the_parameters_trips_earlier():
    params = with_values(FacilityParams(), {"supervisor.vision_stale_s": 1.0})
    trip = trip_of(simulate(1, "pi", "kinematic", params, faults=(lost("vision_dropout", 6.0, 4.0),)))
    assert 6.0 + 1.0 - 0.1 < trip.t_s <= 6.0 + 1.0 + TS + 1e-9 and "vision stale" in trip.reason


@pytest.mark.slow
@pytest.mark.parametrize("path", ["1", "2", "3", "4", "figure8", "slalom", "estop", "accel-step"])
def test_no_false_alarm_without_faults_or_with_a_short_dropout(path):
    """Paths 1-4 and the stress paths: the watchdog never trips, without a fault or through a 2.5 s vision
    dropout (inside both bounds; the golden dropout run holds the same at drive fidelity), on the held
    reference and the vision-only estimate for seeds 0-2, and through the dropout on every fused configuration
    (seed 0); kinematic runs (a tracking-error trip through the dropout is the supervisor's, not the watchdog's)."""
    short = (Fault("vision_dropout", start_s=6.0, duration_s=2.5),)
    for seed in (0, 1, 2):
        for faults in ((), short):
            for controller in ("pi", "empc-preview"):
                assert not watchdog_trips(simulate(path, controller, seed=seed, faults=faults)), (path, seed, faults)
    for sensors in (("vision", "cable-angle"), FULL, ("vision", "telemetry")):
        assert not watchdog_trips(simulate(path, "empc-preview", faults=short, sensors=sensors)), (path, sensors)
