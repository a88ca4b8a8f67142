"""The controllers' nominal parameters apart from the true plant's (``[plant]`` overrides).

References: the design rule of :mod:`lgcf.drive.tuning` written out from the nominal values, and Newton's
law with the true plant's mass for the current that the plant draws.
"""

import math

import numpy as np
import pytest

from lgcf import layout as ly
from lgcf.params import FacilityParams, ParameterError, load_params, with_plant_values, with_values
from lgcf.sim import drive_arrays as da
from lgcf.sim.api import simulate
from lgcf.studies.sweep.scenario import scenario_from_dict

QUIET = {"sensors.encoder_speed_noise_radps": 0.0, "sensors.current_noise_a": 0.0,
         "sensors.encoder_angle_noise_rad": 0.0, "sensors.scale_noise_m": 0.0}


def test_plant_table_round_trips_and_defaults_to_the_nominal(tmp_path):
    p = FacilityParams()
    assert p.plant == () and p.plant_params() is p
    f = tmp_path / "p.toml"
    f.write_text("[crane]\nmass_kg = 13000\n[plant.crane]\nmass_kg = 14000\n[plant.trolley.motor]\nflux_wb = 0.9\n")
    q = load_params(f)
    assert q.crane.mass_kg == 13000 and q.plant_params().crane.mass_kg == 14000
    assert q.trolley.motor.flux_wb == 0.8815 and q.plant_params().trolley.motor.flux_wb == 0.9
    assert FacilityParams.from_dict(q.to_dict()) == q
    with pytest.raises(ParameterError, match="plant.crane.n_motors: not a plant quantity"):
        with_plant_values(p, {"crane.n_motors": 3})
    with pytest.raises(ParameterError, match="plant.crane.mass_kg = -1.0: out of range"):
        with_plant_values(p, {"crane.mass_kg": -1.0})


def gain_columns(d):
    return (d.motor_nominal[:, [ly.MP_KP_I, ly.MP_KI_I, ly.MP_IQ_MAX]],
            d.axis_nominal[:, [ly.AP_KP_W, ly.AP_KI_W, ly.AP_FF_INERTIA]])


def test_controllers_are_tied_to_the_nominal():
    """Plant mass and motor parameters apart from the nominal: the plant arrays hold the true values, the
    controllers' arrays and gains are those of the nominal (speed PI kp = alpha_s J_eq / k_t with the nominal
    J_eq, feed-forward inertia (m + q J k^2) / k with the nominal m); moving the nominal moves the gains."""
    nominal = FacilityParams()
    p = with_plant_values(nominal, {"crane.mass_kg": 14400.0, "crane.motor.resistance_ohm": 0.41,
                                    "crane.motor.flux_wb": 0.9})
    d, d0 = da.build_drive(p), da.build_drive(nominal)
    for a, b in zip(gain_columns(d), gain_columns(d0), strict=True):
        assert np.array_equal(a, b)
    assert np.array_equal(d.motor_nominal, d0.motor_nominal) and np.array_equal(d.axis_nominal, d0.axis_nominal)
    assert d.axis_params[0, ly.AP_MASS] == 14400.0 and d.axis_nominal[0, ly.AP_MASS] == 12000.0
    assert d.motor_params[0, ly.MP_R] == 0.41 and d.motor_nominal[0, ly.MP_R] == 0.376
    assert d.motor_params[0, ly.MP_KT] == pytest.approx(1.5 * 0.9)
    ax, m = nominal.crane, nominal.crane.motor
    k = ax.gear_ratio / ax.wheel_radius_m
    j_eq = m.inertia_kgm2 + ax.mass_kg / (k * k * ax.n_motors)
    assert d.axis_nominal[0, ly.AP_KP_W] == pytest.approx(nominal.drive.speed_bandwidth_radps * j_eq / (1.5 * 0.972))
    assert d.axis_nominal[0, ly.AP_FF_INERTIA] == pytest.approx((12000.0 + 4 * m.inertia_kgm2 * k * k) / k)
    both = with_values(p, {"crane.mass_kg": 14400.0})  # nominal moved too: the gains follow it
    d2 = da.build_drive(both)
    j_eq2 = m.inertia_kgm2 + 14400.0 / (k * k * ax.n_motors)
    assert d2.axis_nominal[0, ly.AP_KP_W] == pytest.approx(nominal.drive.speed_bandwidth_radps * j_eq2 / (1.5 * 0.972))
    assert d2.axis_nominal[0, ly.AP_FF_INERTIA] == pytest.approx((14400.0 + 4 * m.inertia_kgm2 * k * k) / k)


def test_heavier_plant_draws_newtons_current_with_nominal_feedforward():
    """A 1 m/s^2 ramp with the plant 20 % heavier than the nominal: the speed PI makes up what the nominal
    feed-forward lacks, so the current is Newton's law with the true mass; the feed-forward state holds the
    nominal mass's share."""
    from tests.test_drive_loops import ramp  # the closed loop's tick runner along a ramp

    p = with_plant_values(with_values(FacilityParams(), QUIET), {"trolley.mass_kg": 2400.0})
    axs, ms, _ = ramp(p, "trolley", 1.0, 1.0)
    ax, m = p.plant_params().trolley, p.trolley.motor
    k = ax.gear_ratio / ax.wheel_radius_m
    v = axs[0, ly.AS_SPEED]
    f_r = ax.rolling_friction * ax.mass_kg * p.gravity_mps2 * math.tanh(v / p.drive.friction_smoothing_mps)
    newton = (((ax.mass_kg + 2 * m.inertia_kgm2 * k * k) * 1.0 + f_r) / k + 2 * m.damping_nms * k * v) / (2 * 1.5 * 0.8815)
    assert ms[:, ly.MS_IQ] == pytest.approx(newton, rel=0.01)
    f_r_nom = ax.rolling_friction * 2000.0 * p.gravity_mps2 * math.tanh(v / p.drive.friction_smoothing_mps)
    nominal_ff = (((2000.0 + 2 * m.inertia_kgm2 * k * k) + f_r_nom) / k + 2 * m.damping_nms * k * v) / (2 * 1.5 * 0.8815)
    assert axs[0, ly.AS_I_FF] == pytest.approx(nominal_ff, rel=0.01)


def test_plant_mass_alone_changes_the_tracking():
    """Path 1 at drive fidelity (LQI, seed 0): a crane 20 % heavier than its nominal changes the crane's
    tracking; the same mass in the nominal too changes it again (the controllers now know it)."""
    base = simulate(1, "lqi", "drive", FacilityParams(), 0).metrics["crane"]["max_error_m"]
    plant_only = simulate(1, "lqi", "drive", with_plant_values(FacilityParams(), {"crane.mass_kg": 14400.0}),
                          0).metrics["crane"]["max_error_m"]
    both = simulate(1, "lqi", "drive", with_values(FacilityParams(), {"crane.mass_kg": 14400.0}),
                    0).metrics["crane"]["max_error_m"]
    assert abs(plant_only - base) > 1e-3
    assert abs(both - plant_only) > 1e-6


def test_kinematic_lag_is_the_plants():
    """At kinematic fidelity the speed-loop lag is physical: a plant override of it changes the run."""
    p = with_plant_values(FacilityParams(), {"position_loop.speed_loop_tau_s": 0.05})
    lagged = simulate(1, "pi", "kinematic", p, 0).metrics["max_error_m"]
    assert lagged != simulate(1, "pi", "kinematic", FacilityParams(), 0).metrics["max_error_m"]
    assert lagged == simulate(1, "pi", "kinematic", with_values(FacilityParams(),
                                                                  {"position_loop.speed_loop_tau_s": 0.05}),
                              0).metrics["max_error_m"]


def test_sweep_distributions_act_on_the_plant_unless_told():
    s = scenario_from_dict({
        "runs": 2, "fidelity": "drive", "overrides": {"plant": {"trolley": {"mass_kg": 2100.0}}},
        "distributions": {"crane.mass_kg": {"kind": "uniform_rel", "low": -0.2, "high": 0.2},
                          "crane.rolling_friction": {"kind": "uniform", "low": 0.03, "high": 0.08,
                                                     "target": "both"},
                          "sensors.vision_delay_samples": {"kind": "choice", "values": [0, 1, 2]}}})
    assert [d.target for d in s.distributions] == ["plant", "both", "both"]
    _, values = s.draw(0)
    p = s.run_params(values)
    assert p.crane.mass_kg == 12000.0 and p.plant_params().crane.mass_kg == values["crane.mass_kg"]
    assert p.crane.rolling_friction == p.plant_params().crane.rolling_friction == values["crane.rolling_friction"]
    assert p.sensors.vision_delay_samples == values["sensors.vision_delay_samples"]
    assert p.trolley.mass_kg == 2000.0 and p.plant_params().trolley.mass_kg == 2100.0
    with pytest.raises(Exception, match='target = "plant": sensors.scale_noise_m is not a plant quantity'):
        scenario_from_dict({"distributions": {"sensors.scale_noise_m": {"kind": "uniform", "low": 0.0,
                                                                         "high": 0.1, "target": "plant"}}})
    true_sensor = scenario_from_dict({"runs": 1, "distributions": {"sensors.vision_noise_m": {
        "kind": "uniform", "low": 0.02, "high": 0.03, "target": "plant"}}})
    _, values = true_sensor.draw(0)
    p = true_sensor.run_params(values)
    assert p.sensors.vision_noise_m == 0.01 and p.plant_params().sensors.vision_noise_m == values["sensors.vision_noise_m"]


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_command_delay_shifts_the_applied_speed(delay):
    """Kinematic, ideal speed loop: the axis moves with v(k - d) over [t_k, t_k+1) (Eq. 12 read with a delay
    of d steps; d = 0 is Eq. 15-16's X(k+1) = X(k) + v(k) Ts)."""
    p = with_values(FacilityParams(), {"position_loop.command_delay_steps": delay})
    s = simulate(3, "pi", "kinematic", p, 0).signals
    cmd, speed, pos = s["crane_speed_cmd_mps"], s["crane_speed_mps"], s["crane_position_m"]
    Ts = p.position_loop.Ts
    applied = np.concatenate([np.zeros(delay), cmd[:len(cmd) - delay]])
    assert np.array_equal(speed[1:], applied[:-1])
    assert np.allclose(np.diff(pos), applied[:-1] * Ts, rtol=0, atol=1e-12)


def test_travel_violations_count_against_the_plants_travel():
    """Path 1 starts on the crane's field edge: a plant whose rails end 1 m short of the nominal travel is
    left by the axis (the controllers, planning with the nominal, command up to 39.99 m); the matched plant
    is not."""
    short = with_plant_values(FacilityParams(), {"crane.travel_m": 39.0})
    assert simulate(1, "pi", "kinematic", short, 0).metrics["crane"]["violations_axis"]["position"] > 0
    assert simulate(1, "pi", "kinematic", FacilityParams(), 0).metrics["crane"]["violations_axis"]["position"] == 0
