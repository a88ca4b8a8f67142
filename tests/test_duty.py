"""Actuator duty against independent references: synthetic commands, closed-form currents, the energy
balance of a braking, and the figures of a closed-loop run."""

import math

import numpy as np
import pytest

from lgcf import layout as ly
from lgcf.analysis.metrics import accel_limit_fraction, motor_duty, rms_jerk_mps3
from lgcf.params.schema import FacilityParams, with_values
from lgcf.plant.drivetrain import rolling_friction_n
from lgcf.sim.api import simulate
from lgcf.sim.drive_run import run_drive
from lgcf.sim.results import load_result

TS = 0.005


def test_accel_limit_fraction_of_a_synthetic_command():
    a_max = 1.558
    accel = np.array([a_max, a_max, 0.5 * a_max, -a_max, 0.0, -a_max * (1 - 1e-9), 0.999 * a_max, -a_max])
    v = np.cumsum(accel) * TS  # from rest: the first step's acceleration is v[0] / Ts
    assert accel_limit_fraction(v, TS, a_max) == pytest.approx(5 / 8)
    assert accel_limit_fraction(np.zeros(10), TS, a_max) == 0.0


def test_rms_jerk_of_a_constant_jerk_and_of_a_bang_bang_command():
    t = np.arange(400) * TS
    assert rms_jerk_mps3(0.5 * 3.0 * t**2, TS) == pytest.approx(3.0, rel=1e-9)
    a_max = 1.0  # +a, -a alternating: every second difference is +-2 a / Ts
    v = np.cumsum(np.resize([a_max, -a_max], 200)) * TS
    assert rms_jerk_mps3(v, TS) == pytest.approx(2 * a_max / TS, rel=1e-9)


def test_motor_duty_closed_form_constant_and_pulsed_current():
    amplitude, rated = 50.0, 63.0
    n = 24000  # 120 s
    constant = amplitude**2 * np.arange(n + 1) * TS
    duty = motor_duty(constant, TS, rated)
    assert duty["rms_current_a"] == pytest.approx(amplitude / math.sqrt(2), rel=1e-12)
    assert duty["thermal_load"] == pytest.approx(amplitude**2 / 2 / rated**2, rel=1e-12)
    assert duty["window_s"] == pytest.approx(60.0)
    # 10 s at the amplitude, then nothing: the worst 60 s window holds all of it
    pulsed = amplitude**2 * np.minimum(np.arange(n + 1), 2000) * TS
    duty = motor_duty(pulsed, TS, rated)
    assert duty["rms_current_a"] == pytest.approx(amplitude / math.sqrt(2) * math.sqrt(10 / 120), rel=1e-12)
    assert duty["thermal_load"] == pytest.approx(amplitude**2 / 2 * 10 / 60 / rated**2, rel=1e-12)
    # a run shorter than the window: the window is the run
    duty = motor_duty(constant[:2001], TS, rated)
    assert duty["window_s"] == pytest.approx(10.0)
    assert duty["thermal_load"] == pytest.approx(amplitude**2 / 2 / rated**2, rel=1e-12)


def trolley_constants(p):
    ax = p.axis("trolley")
    k = ax.gear_ratio / ax.wheel_radius_m
    return ax, k, ax.n_motors * ax.motor.inertia_kgm2, ax.n_motors * ax.motor.damping_nms


def test_constant_current_run_i2t_is_newtons_current_squared():
    """Trolley at 1 m/s against 5 N m per shaft: each motor carries i_q = (load + friction + damping) / (n k_t)
    (Newton at constant speed, i_d = 0); its integral of |i|^2 over 0.5 s is i_q^2 0.5 s."""
    p = FacilityParams()
    ax, k, _, b_tot = trolley_constants(p)
    v, load = 1.0, 5.0
    n = 15000
    r = run_drive(p, np.full((n, 1), v), axes=("trolley",), speed0_mps=v, load_torque_nm=load, log_every=50, seed=2)
    torque = (ax.n_motors * load + rolling_friction_n(v, ax.rolling_friction, ax.mass_kg, p.gravity_mps2,
                                                      p.drive.friction_smoothing_mps) / k + b_tot * k * v)
    i_q = torque / (ax.n_motors * ax.motor.torque_constant_nm_per_a)
    i2 = r.motor_diag(ly.MD_I2_INT, 0)
    late = r.t_s >= 1.0
    c = i2[late] - i2[late][0]  # 1.0 .. 1.5 s: settled
    duty = motor_duty(c, 50 * p.sensors.drive_period_s, ax.motor.rated_current_a)
    assert duty["rms_current_a"] == pytest.approx(i_q / math.sqrt(2), rel=0.01)
    assert duty["thermal_load"] == pytest.approx(i_q**2 / 2 / ax.motor.rated_current_a**2, rel=0.02)


def test_braking_returns_the_kinetic_energy_less_friction_and_copper_losses():
    """Trolley braking from 2 m/s to rest: the energy returned to the bus equals 1/2 (m v^2 + J omega^2) less
    the rolling friction's work, the viscous and the copper losses (1.5 R int |i|^2 dt), within 2 %."""
    p = with_values(FacilityParams(), {"sensors.current_noise_a": 0.0, "sensors.encoder_speed_noise_radps": 0.0})
    ax, k, j_tot, b_tot = trolley_constants(p)
    v0, n = 2.0, 20000
    r = run_drive(p, np.zeros((n, 1)), axes=("trolley",), speed0_mps=v0, log_every=1, seed=0)
    dt = p.sensors.drive_period_s
    speed = np.concatenate([[v0], r.axis_state(ly.AS_SPEED)])
    assert abs(speed[-1]) < 1e-3
    v_mid = 0.5 * (speed[1:] + speed[:-1])
    friction_j = sum(rolling_friction_n(v, ax.rolling_friction, ax.mass_kg, p.gravity_mps2,
                                        p.drive.friction_smoothing_mps) * v * dt for v in v_mid)
    viscous_j = float(np.sum(b_tot * (k * v_mid) ** 2) * dt)
    copper_j = 1.5 * ax.motor.resistance_ohm * float(r.arrays.motor_diag[:, ly.MD_I2_INT].sum())
    kinetic_j = 0.5 * (ax.mass_kg + j_tot * k * k) * v0**2
    expected = kinetic_j - friction_j - viscous_j - copper_j
    regen = r.arrays.axis_diag[0, ly.AD_E_REGEN]
    assert copper_j > 0.02 * kinetic_j and friction_j > 0.02 * kinetic_j  # the losses matter at this tolerance
    assert regen == pytest.approx(expected, rel=0.02)
    assert r.arrays.axis_diag[0, ly.AD_E_REGEN_RUN_PEAK] == pytest.approx(regen, rel=0.05)  # one braking
    p_peak = r.arrays.axis_diag[0, ly.AD_P_REGEN_PEAK]
    assert r.arrays.axis_diag[0, ly.AD_I_BUS_PEAK] >= p_peak / ax.motor.dc_bus_v * (1 - 1e-12)
    p_bus = r.motor_diag_log[:, :, ly.MD_P_ELEC].sum(axis=1)
    assert p_peak == pytest.approx(-p_bus.min(), rel=1e-12)


def test_windowed_braking_power_is_the_largest_energy_one_window_returns():
    """Trolley braking from 2 m/s to rest: each moving window's peak regenerated power, times the window, is
    the largest energy the bus returned over one window of the same run (the drop of the logged bus energy
    int P_bus dt, per tick, over the window at each sub-block's end), no more than the braking's whole returned
    energy (1/2 m v^2 less the losses, the balance above) and its power no more than one tick's peak."""
    p = with_values(FacilityParams(), {"sensors.current_noise_a": 0.0, "sensors.encoder_speed_noise_radps": 0.0})
    r = run_drive(p, np.zeros((20000, 1)), axes=("trolley",), speed0_mps=2.0, log_every=1, seed=0)
    bus = r.bus_figures("trolley")
    dt = p.sensors.drive_period_s
    energy = np.concatenate([[0.0], np.cumsum(r.motor_diag_log[:, :, ly.MD_P_ELEC].sum(axis=1) * dt)])
    regen = r.arrays.axis_diag[0, ly.AD_E_REGEN]
    assert bus["bus_windows_s"] == pytest.approx([1e-3, 1e-2], rel=1e-12)
    for window, p_w, i_w in zip(bus["bus_windows_s"], bus["regen_peak_power_window_w"],
                                bus["peak_bus_current_window_a"], strict=True):
        n, sub = round(window / dt), round(window / dt / ly.BUS_RING)
        ends = np.arange(n, len(energy), sub)
        returned = energy[ends - n] - energy[ends]  # J returned over the window ending at each sub-block's end
        assert p_w * window == pytest.approx(returned.max(), rel=1e-9)
        assert i_w == pytest.approx(np.abs(returned).max() / window / p.trolley.motor.dc_bus_v, rel=1e-9)
        assert p_w * window <= regen and p_w <= bus["regen_peak_power_w"] * (1 + 1e-12)
    assert bus["regen_peak_power_window_w"][1] < bus["regen_peak_power_window_w"][0]


@pytest.fixture(scope="module")
def drive_run():
    return simulate(3, "lqi", "drive")


def test_closed_loop_duty_figures_agree_with_the_logged_currents(drive_run):
    m = drive_run.metrics
    s = drive_run.signals
    assert m["thermal_window_s"] == pytest.approx(len(s["t_s"]) * TS)  # path 3 is shorter than 60 s
    assert m["bus_windows_s"] == pytest.approx(list(FacilityParams().drive.bus_windows_s))
    for name in ("crane", "trolley"):
        axis = m[name]
        currents = [v for k, v in s.items() if k.startswith("motor") and k.endswith(f"_{name}_current_a")]
        assert len(axis["motor_rms_current_a"]) == len(currents) == FacilityParams().axis(name).n_motors
        for rms, i in zip(axis["motor_rms_current_a"], currents, strict=True):
            assert rms == pytest.approx(math.sqrt(np.mean(i**2) / 2), rel=0.05)  # |i| sampled every step
        for rms, load in zip(axis["motor_rms_current_a"], axis["motor_thermal_load"], strict=True):
            assert load == pytest.approx((rms / axis["rated_current_a"]) ** 2, rel=1e-9)  # window = the run
        assert 0 < axis["regen_peak_energy_j"] <= axis["regen_energy_j"]
        assert axis["peak_bus_current_a"] >= axis["regen_peak_power_w"] / 380.0 * (1 - 1e-12)
        assert 0 <= axis["accel_limit_fraction"] <= 1 and axis["rms_jerk_mps3"] > 0
        a = np.abs(np.diff(s[f"{name}_speed_mps"])) / TS
        p = FacilityParams()
        assert axis["accel_excursions_axis"] == np.count_nonzero(a > p.axis(name).accel_limit_mps2
                                                                 * (1 + p.drive.rated_overshoot))
        assert axis["accel_excursions_axis"] == axis["violations_axis"]["accel"]
        windowed = axis["regen_peak_power_window_w"]
        assert 0 < windowed[1] <= windowed[0] <= axis["regen_peak_power_w"]  # 10 ms within 1 ms within a tick
        assert axis["peak_bus_current_window_a"][0] <= axis["peak_bus_current_a"]
    assert m["crane"]["accel_excursions_axis"] > 0 and m["crane"]["violations"]["accel"] == 0


def test_kinematic_run_has_the_kinematic_figures_and_no_motor_figures():
    m = simulate(3, "lqi", "kinematic").metrics
    assert "thermal_window_s" not in m
    for name in ("crane", "trolley"):
        assert {"accel_limit_fraction", "rms_jerk_mps3", "accel_excursions_axis"} <= set(m[name])
        assert not {"motor_rms_current_a", "motor_thermal_load", "regen_energy_j",
                    "peak_bus_current_a"} & set(m[name])


def test_results_file_keeps_the_duty_figures(drive_run, tmp_path):
    back = load_result(drive_run.save(tmp_path / "r.npz")).metrics
    assert back["crane"]["motor_thermal_load"] == drive_run.metrics["crane"]["motor_thermal_load"]
    assert back["trolley"]["regen_energy_j"] == drive_run.metrics["trolley"]["regen_energy_j"]
    assert back["thermal_window_s"] == drive_run.metrics["thermal_window_s"]
