"""The rover sensors are simulated from their true model (``[plant]``), the estimator works from the nominal
one: each side reads only its own, and with no ``[plant]`` sensing override the two are equal."""

import numpy as np
import pytest

from lgcf.params import FacilityParams, ParameterError, with_plant_values, with_values
from lgcf.paths import load_path
from lgcf.sensors.cable_angle import bow_gain_rad_per_mps2
from lgcf.sim.api import prepare_run, references, simulate
from lgcf.sim.rover_sensors import ROVER_SENSORS, fusion_input

PATH = load_path(3)


def accel_residual_std(params: FacilityParams) -> float:
    """The telemetry acceleration's scatter about the path's true acceleration, both axes (m/s^2)."""
    (accel, _), _ = ROVER_SENSORS["telemetry"].samples(PATH, params, 0, ())
    t, _, z, _ = accel
    truth = np.interp(t, PATH.t_s, PATH.ax_mps2)
    d = np.diff(z - truth)  # differencing removes the slow bias
    return float(np.std(d) / np.sqrt(2))


def test_true_sensor_noise_changes_the_samples_not_the_filters_model():
    nominal = FacilityParams()
    noisy_truth = with_plant_values(nominal, {"telemetry.accel_noise_mps2": 0.5})
    assert accel_residual_std(nominal) == pytest.approx(0.05, rel=0.1)
    assert accel_residual_std(noisy_truth) == pytest.approx(0.5, rel=0.1)
    model = [c.variance for c in ROVER_SENSORS["telemetry"].channels(noisy_truth, 0.0)]
    assert model == [c.variance for c in ROVER_SENSORS["telemetry"].channels(nominal, 0.0)]


def test_nominal_sensor_noise_changes_the_model_not_the_samples():
    """Setting a nominal quantity sets the truth too unless ``[plant]`` keeps the true one apart."""
    nominal = FacilityParams()
    believed = with_plant_values(with_values(nominal, {"telemetry.accel_noise_mps2": 0.5}),
                                 {"telemetry.accel_noise_mps2": 0.05})
    assert accel_residual_std(believed) == pytest.approx(accel_residual_std(nominal), rel=1e-12)
    assert ROVER_SENSORS["telemetry"].channels(believed, 0.0)[0].variance == pytest.approx(0.5**2)


def test_the_true_cable_bows_the_angle_the_nominal_forms_the_rover():
    """A heavier true rope bends the angle more (Eq.: bow = mu L / 2T per m/s^2), which the nominal model
    turns into a rover position as if the rope were nominal: the angle-formed rover moves by the difference."""
    nominal = FacilityParams()
    heavy = with_plant_values(nominal, {"rover.cable_mass_kgpm": 0.8})
    gain = bow_gain_rad_per_mps2(nominal)
    z_nom = fusion_input("cable-angle", PATH, nominal, 0, (), gain).samples[0][0][2]
    z_heavy = fusion_input("cable-angle", PATH, heavy, 0, (), gain).samples[0][0][2]
    t = fusion_input("cable-angle", PATH, nominal, 0, (), gain).samples[0][0][0]
    accel = np.interp(t, PATH.t_s, PATH.ax_mps2)
    steady = np.abs(accel) > 0.5
    extra_bow_m = nominal.rover.cable_height_m * (bow_gain_rad_per_mps2(heavy.plant_params()) - gain)
    assert steady.sum() > 10 and extra_bow_m > 1e-3
    # the rover formed from the heavier rope's angle departs by about L * extra bow gain * a
    shift = (z_heavy - z_nom)[steady] / accel[steady]
    assert np.median(np.abs(shift)) == pytest.approx(extra_bow_m, rel=0.2)


def test_a_late_true_camera_delays_the_held_frames():
    nominal = FacilityParams()
    late = with_plant_values(nominal, {"sensors.vision_delay_samples": 3})
    run = prepare_run(PATH, nominal, "pi")
    t, held_nom = run.t_s, references(run)[1]
    held_late = references(prepare_run(PATH, late, "pi"))[1]
    T = nominal.sensors.vision_period_s
    lag = round(2 * T / nominal.position_loop.Ts)  # two frames more
    np.testing.assert_array_equal(held_late[lag + 100:-1], held_nom[100:-lag - 1])
    assert t[lag] == pytest.approx(2 * T)


def test_defaults_give_the_same_run_as_an_explicitly_equal_truth():
    nominal = FacilityParams()
    equal = with_plant_values(nominal, {"cable_angle.noise_rad": nominal.cable_angle.noise_rad,
                                        "telemetry.latency_max_s": nominal.telemetry.latency_max_s})
    sensors = ("vision", "cable-angle", "telemetry")
    a = simulate(3, "empc-preview", "kinematic", nominal, 0, sensors=sensors)
    b = simulate(3, "empc-preview", "kinematic", equal, 0, sensors=sensors)
    np.testing.assert_array_equal(a.signals["error_m"], b.signals["error_m"])


def test_a_sensing_override_outside_its_range_names_the_field():
    with pytest.raises(ParameterError, match=r"plant\.telemetry\.loss_prob = 0\.95: out of range"):
        with_plant_values(FacilityParams(), {"telemetry.loss_prob": 0.95})
