"""Parameters: paper defaults, derived quantities by hand calculation, TOML round trip and refusal of bad values."""

import math

import pytest

from lgcf.params import (
    FacilityParams,
    ParameterError,
    adhesion_coefficient,
    available_torque_nm,
    derived_quantities,
    load_params,
    max_accel_mps2,
    motor_speed_rpm,
    save_params,
    traction_torque_nm,
    with_values,
)


def test_table1_defaults():
    p = FacilityParams()
    cm, tm = p.crane.motor, p.trolley.motor
    assert (cm.rated_current_a, cm.inductance_h, cm.resistance_ohm, cm.flux_wb) == (63, 0.0083, 0.376, 0.9720)
    assert (cm.inertia_kgm2, cm.damping_nms, cm.rated_torque_nm) == (0.2026, 0.00464, 123)
    assert (tm.rated_current_a, tm.inductance_h, tm.resistance_ohm, tm.flux_wb) == (20, 0.0024, 0.369, 0.8815)
    assert (tm.inertia_kgm2, tm.damping_nms, tm.rated_torque_nm) == (0.0182, 0.003, 37.4)
    assert cm.dc_bus_v == tm.dc_bus_v == 380 and cm.pole_pairs == tm.pole_pairs == 1
    assert (p.crane.mass_kg, p.crane.n_motors, p.trolley.mass_kg, p.trolley.n_motors) == (12000, 4, 2000, 2)
    assert p.crane.travel_m == 40 and p.trolley.travel_m == 10


def test_table2_and_eq34_defaults():
    p = FacilityParams()
    assert p.position_loop.Ts == 0.005
    assert p.loop("crane").mpc.prediction_horizon == 12 and p.loop("trolley").mpc.prediction_horizon == 6
    for axis in ("crane", "trolley"):
        mpc = p.loop(axis).mpc
        assert mpc.control_horizon == 2 and mpc.q_state == (1e-5, 1e-5)
        assert mpc.q_output == 10000 and mpc.r_input == 0.08
        assert p.loop(axis).lqi.r == 0.1
    assert p.loop("crane").lqi.q == (40000, 1e-5, 1) and p.loop("trolley").lqi.q == (10000, 1e-5, 1)


def test_motor_speed_at_design_speed_eq4():
    p = FacilityParams()
    # n = 60 r_g v / (2 pi r_w): 60 * 10 * 5 / (2 pi 0.2) by hand
    assert motor_speed_rpm(5.0, p.crane) == pytest.approx(3000 / (0.4 * math.pi))
    assert motor_speed_rpm(5.0, p.crane) == pytest.approx(2387.3, abs=0.05)
    assert motor_speed_rpm(3.5, p.trolley) == pytest.approx(1671.1, abs=0.05)
    assert derived_quantities(p)["crane"]["motor_speed_at_design_rpm"] < p.crane.motor.rated_speed_rpm


def test_adhesion_eq8_in_kmh():
    assert adhesion_coefficient(0.0) == pytest.approx(0.36)
    assert adhesion_coefficient(5.0) == pytest.approx(0.24 + 12 / (100 + 8 * 18))


def test_traction_and_available_torque_eq9_eq10():
    p = FacilityParams()
    mu = 0.24 + 12 / 244
    assert traction_torque_nm(p.crane) == pytest.approx(mu * 12000 * 9.81 * 0.2 / 40)
    assert available_torque_nm(p.crane) == 123.0  # rated torque binds: 123 < 170.2
    assert available_torque_nm(p.trolley) == 37.4


def test_crane_a_max_reproduces_paper():
    p = FacilityParams()
    a = max_accel_mps2(p.crane)
    assert a == pytest.approx((4 * 123 * 10 / 0.2 - 0.05 * 12000 * 9.81) / 12000)
    assert a == pytest.approx(1.558, rel=1e-3)


def test_trolley_a_max_cannot_reach_paper_value():
    p = FacilityParams()
    a = max_accel_mps2(p.trolley)
    assert a == pytest.approx((2 * 37.4 * 10 / 0.2 - 0.05 * 2000 * 9.81) / 2000)
    assert abs(a - 2.608) > 1.0
    # the torque per motor 2.608 m/s^2 would need, against the rated torque
    needed = (2.608 + 0.05 * 9.81) * 2000 * 0.2 / (2 * 10)
    assert needed / p.trolley.motor.rated_torque_nm == pytest.approx(1.657, abs=1e-3)
    # the trolley's rated torque is exactly the torque at the Eq. 7 current limit
    m = p.trolley.motor
    assert 1.5 * m.flux_wb * math.sqrt(2) * m.rated_current_a == pytest.approx(37.4, rel=1e-4)
    assert p.trolley.accel_limit_mps2 == 2.608  # controller limit keeps the paper's value


def test_toml_round_trip(tmp_path):
    p = with_values(FacilityParams(), {"crane.mass_kg": 14000.0, "position_loop.crane.mpc.r_input": 0.2})
    f = save_params(p, tmp_path / "p.toml")
    assert load_params(f) == p


def test_partial_toml_overrides_defaults(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[trolley]\nmass_kg = 2500\n[position_loop]\nTs = 0.01\n")
    p = load_params(f)
    assert p.trolley.mass_kg == 2500.0 and isinstance(p.trolley.mass_kg, float)
    assert p.position_loop.Ts == 0.01 and p.crane == FacilityParams().crane


@pytest.mark.parametrize(
    "text, field, fragment",
    [
        ("[crane]\nmass_kg = -5\n", "crane.mass_kg", "out of range, must be a number in [1, 1e+10] kg"),
        ("[crane]\nmass_kg = nan\n", "crane.mass_kg", "not finite"),
        ("[position_loop.crane.mpc]\nprediction_horizon = 0\n", "position_loop.crane.mpc.prediction_horizon", "[1, 200]"),
        ("[position_loop.trolley.mpc]\ncontrol_horizon = 7\n", "position_loop.trolley.mpc.control_horizon", "prediction_horizon = 6"),
        ("[crane]\nmas_kg = 1\n", "crane.mas_kg", "unknown key"),
        ("[crane]\nn_motors = \"four\"\n", "crane.n_motors", "wrong type"),
        ("[crane]\nn_motors = 2.5\n", "crane.n_motors", "integer"),
        ("[sensors]\nvision_noise_m = -0.01\n", "sensors.vision_noise_m", "[0, 10] m"),
        ("crane = 3\n", "crane", "table"),
        ("[crane.motor]\nrated_current_a = true\n", "crane.motor.rated_current_a", "wrong type"),
        # Physical and practical ranges: values that hung, exhausted memory or overflowed
        ("[position_loop]\nTs = 1e-7\n", "position_loop.Ts", "out of range, must be a number in [0.001, 1] s"),
        ("[sensors]\ndrive_period_s = 1e-9\n", "sensors.drive_period_s", "must be a number in [1e-05, 0.001] s"),
        ("[sensors]\ndrive_period_s = 1\n", "sensors.drive_period_s", "must be a number in [1e-05, 0.001] s"),
        ("[sensors]\nvision_period_s = 1e-9\n", "sensors.vision_period_s", "[0.001, 1] s"),
        ("[position_loop.crane.mpc]\nprediction_horizon = 200\ncontrol_horizon = 200\n",
         "position_loop.crane.mpc.control_horizon = 200", "must be an integer in [1, 8]"),
        ("[position_loop.crane.preview]\ncontrol_horizon = 50\n", "position_loop.crane.preview.control_horizon", "[1, 8]"),
        ("[trolley]\ngear_ratio = 1e300\n", "trolley.gear_ratio = 1e+300", "must be a number in [0.1, 1000]"),
        ("[trolley]\ngear_ratio = 1e-300\n", "trolley.gear_ratio = 1e-300", "must be a number in [0.1, 1000]"),
        ("[crane]\nmass_kg = 1e300\n", "crane.mass_kg", "[1, 1e+10] kg"),
    ],
)
def test_bad_values_are_refused_naming_field(tmp_path, text, field, fragment):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ParameterError) as info:
        load_params(f)
    msg = str(info.value)
    assert field in msg and fragment in msg and "\n" not in msg


def test_invalid_toml_and_missing_file(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[crane\nmass_kg = 1\n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_params(f)
    with pytest.raises(ParameterError, match="no such file"):
        load_params(tmp_path / "missing.toml")


def test_direct_construction_validates():
    from lgcf.params import AxisParams, MPCParams

    with pytest.raises(ParameterError, match="mass_kg"):
        AxisParams(mass_kg=0.0)
    with pytest.raises(ParameterError, match="control_horizon"):
        MPCParams(prediction_horizon=3, control_horizon=4)
    with pytest.raises(ParameterError, match="axis"):
        FacilityParams().axis("bridge")


def test_cable_force_is_derived_from_the_rover_unless_set():
    """bridge.cable_force_n not set: compensated_fraction x rover.mass_kg x g (5/6 x 700 kg x 9.81 m/s^2);
    set, it is taken as it is; a complete saved file leaves it out and reads back the same."""
    p = FacilityParams()
    assert p.bridge.cable_force_n is None and p.cable_force_n == pytest.approx(5 / 6 * 700 * 9.81, rel=1e-12)
    assert with_values(p, {"rover.mass_kg": 900.0}).cable_force_n == pytest.approx(5 / 6 * 900 * 9.81, rel=1e-12)
    assert with_values(p, {"bridge.cable_force_n": 0.0}).cable_force_n == 0.0
    assert "cable_force_n" not in p.to_dict()["bridge"]


def test_a_file_setting_the_cable_force_and_the_rover_apart_is_refused(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[rover]\nmass_kg = 700.0\n[bridge]\ncable_force_n = 8000.0\n")
    with pytest.raises(ParameterError, match=r"bridge.cable_force_n = 8000.0: contradicts rover.mass_kg = 700.0 "
                                             r"\(compensated_fraction x rover.mass_kg x gravity_mps2 = 5722.5 N\)"):
        load_params(f)
    f.write_text("[rover]\nmass_kg = 700.0\n[bridge]\ncable_force_n = 5720.0\n")  # within 1 %
    assert load_params(f).cable_force_n == 5720.0
