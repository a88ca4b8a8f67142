"""Closed inner loops in the compiled kernel against independent references.

References are closed forms of the dq and drive-train equations computed here from the parameters, never
numbers taken from the simulation.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from lgcf import layout as ly
from lgcf.drive.tuning import drive_gains
from lgcf.params.schema import FacilityParams, with_values
from lgcf.sensors.axis import noise_width
from lgcf.sim import drive_arrays as da
from lgcf.sim.closed_loop import drive_ticks
from lgcf.sim.drive_run import run_drive, step_profile

QUIET = {"sensors.encoder_speed_noise_radps": 0.0, "sensors.current_noise_a": 0.0,
         "sensors.encoder_angle_noise_rad": 0.0, "sensors.scale_noise_m": 0.0}


def params(**values):
    return with_values(FacilityParams(), {k.replace("__", "."): v for k, v in values.items()})


def quiet(**values):
    return with_values(params(**values), QUIET)


def hold(p, axis, speed_mps, duration_s, **kw):
    n = round(duration_s / p.sensors.drive_period_s)
    return run_drive(p, np.full((n, 1), speed_mps), axes=(axis,), speed0_mps=speed_mps, **kw)


def load_current(p, axis, speed_mps, load_nm):
    """Steady-state i_q per motor: (T_load + B omega + F_r r_w / (r_g q)) / (1.5 P_n psi_f)."""
    ax = p.axis(axis)
    m = ax.motor
    omega = ax.gear_ratio * speed_mps / ax.wheel_radius_m
    f_r = ax.rolling_friction * ax.mass_kg * p.gravity_mps2 * math.tanh(speed_mps / p.drive.friction_smoothing_mps)
    torque = load_nm + m.damping_nms * omega + f_r * ax.wheel_radius_m / (ax.gear_ratio * ax.n_motors)
    return torque / (1.5 * m.pole_pairs * m.flux_wb), omega


@pytest.mark.parametrize("axis,speed,load", [("trolley", 1.5, 20.0), ("crane", 2.0, 80.0), ("trolley", -1.0, -10.0)])
def test_steady_state_at_constant_load_torque(axis, speed, load):
    p = quiet(crane__rolling_friction=0.0, trolley__rolling_friction=0.0)
    r = hold(p, axis, speed, 1.5, load_torque_nm=load, log_every=10)
    m = p.axis(axis).motor
    i_q, omega = load_current(p, axis, speed, load)
    assert i_q == pytest.approx((load + m.damping_nms * omega) / m.torque_constant_nm_per_a)
    w_e = m.pole_pairs * omega
    s = r.summary(axis, window_s=0.1)
    assert s["final_speed_radps"] == pytest.approx(omega, rel=1e-4)
    assert s["iq_a"] == pytest.approx(i_q, rel=5e-3)
    assert abs(s["id_a"]) < 0.05
    assert s["ud_v"] == pytest.approx(m.resistance_ohm * s["id_a"] - w_e * m.inductance_h * i_q, rel=1e-2)
    assert s["uq_v"] == pytest.approx(m.resistance_ohm * i_q + w_e * m.flux_wb, rel=1e-2)


def test_no_load_voltage_is_proportional_to_speed():
    p = quiet(trolley__rolling_friction=0.0)
    m = p.trolley.motor
    for speed in (0.5, 1.5, 3.0):
        s = hold(p, "trolley", speed, 0.5, log_every=10).summary("trolley", window_s=0.1)
        w_e = m.pole_pairs * s["final_speed_radps"]
        assert math.hypot(s["ud_v"], s["uq_v"]) == pytest.approx(w_e * m.flux_wb, rel=2e-3)
        damping_current = m.damping_nms * s["final_speed_radps"] / m.torque_constant_nm_per_a
        assert s["iq_a"] == pytest.approx(damping_current, rel=0.02) and abs(s["id_a"]) < 0.05


@pytest.mark.parametrize("bandwidth_hz", [300.0, 150.0, 500.0])
def test_current_step_matches_designed_bandwidth(bandwidth_hz):
    """Locked rotor (huge mass, no friction): a speed step puts i_q* at the current limit at once; i_q must
    follow the designed first-order loop, i_q / i_q* = 1 - exp(-alpha_c t), despite the one-period delay."""
    alpha = 2 * math.pi * bandwidth_hz
    p = quiet(trolley__mass_kg=1e9, trolley__rolling_friction=0.0, drive__current_bandwidth_radps=alpha)
    r = run_drive(p, np.full((300, 1), 1.0), axes=("trolley",))
    limit = p.drive.current_limit_margin * p.trolley.motor.current_limit_a
    np.testing.assert_allclose(r.axis_diag(ly.AD_IQ_REF), limit)
    np.testing.assert_allclose(r.motor_state(ly.MS_IQ) / limit, 1 - np.exp(-alpha * r.t_s), atol=1e-3)


def test_current_step_with_sensor_noise_keeps_its_rise_time():
    alpha = params().drive.current_bandwidth_radps
    p = params(trolley__mass_kg=1e9, trolley__rolling_friction=0.0)
    r = run_drive(p, np.full((300, 1), 1.0), axes=("trolley",), seed=7)
    y = r.motor_state(ly.MS_IQ) / (p.drive.current_limit_margin * p.trolley.motor.current_limit_a)
    t10, t90 = (r.t_s[np.argmax(y >= f)] for f in (0.1, 0.9))
    assert t90 - t10 == pytest.approx(math.log(9) / alpha, rel=0.1)


def power_terms(r, p, axis, window_s):
    """Window means of input power and each loss / output (W), summed over the axis's motors."""
    ax = p.axis(axis)
    m = ax.motor
    sel = r.t_s >= r.t_s[-1] - window_s
    rows = list(r.arrays.motors_of(axis))
    p_in = r.motor_diag_log[sel][:, rows, ly.MD_P_ELEC].sum(axis=1).mean()
    i2 = (r.motor_state_log[sel][:, rows, ly.MS_ID] ** 2 + r.motor_state_log[sel][:, rows, ly.MS_IQ] ** 2).sum(axis=1)
    copper = 1.5 * m.resistance_ohm * i2.mean()
    omega = r.axis_state_log[sel, 0, ly.AS_OMEGA]
    v = r.axis_state_log[sel, 0, ly.AS_SPEED]
    load = (r.arrays.axis_input[0, ly.AI_LOAD_TORQUE] * omega).mean()
    damping = (ax.n_motors * m.damping_nms * omega**2).mean()
    friction = (ax.rolling_friction * ax.mass_kg * p.gravity_mps2 * np.tanh(v / p.drive.friction_smoothing_mps)
                * v).mean()
    return p_in, copper, load, damping, friction


@pytest.mark.parametrize("pwm", ["average", "switching"])
def test_power_balance_within_one_percent(pwm):
    p = params()
    r = hold(p, "crane", 3.0, 1.0, load_torque_nm=60.0, pwm=pwm, seed=4)
    p_in, copper, load, damping, friction = power_terms(r, p, "crane", 0.5)
    assert load > 0.5 * p_in and copper > 0.01 * p_in  # every term matters
    assert copper + load + damping + friction == pytest.approx(p_in, rel=0.01)


@pytest.mark.parametrize("axis,speed,load", [("crane", 3.0, 60.0), ("trolley", 2.0, 15.0)])
def test_average_and_switching_agree_on_fundamental_currents(axis, speed, load):
    p = quiet(drive__dead_time_s=1e-6)
    res = {pwm: hold(p, axis, speed, 1.0, load_torque_nm=load, pwm=pwm, log_every=5).summary(axis, 0.2)
           for pwm in ("average", "switching")}
    i_mag = math.hypot(res["average"]["id_a"], res["average"]["iq_a"])
    assert res["switching"]["iq_a"] == pytest.approx(res["average"]["iq_a"], rel=0.02)
    assert abs(res["switching"]["id_a"] - res["average"]["id_a"]) <= 0.02 * i_mag
    assert res["switching"]["final_speed_mps"] == pytest.approx(speed, rel=1e-3)


@pytest.mark.parametrize("axis,pwm,load", [("crane", "average", 0.0), ("trolley", "average", 10.0),
                                           ("trolley", "switching", 0.0)])
def test_eq7_limits_never_exceeded_on_full_speed_steps(axis, pwm, load):
    p = params()
    ax = p.axis(axis)
    n = round((4.5 if axis == "crane" else 3.0) / p.sensors.drive_period_s)
    cmd = step_profile(np.arange(n) * p.sensors.drive_period_s, ax.design_speed_mps)
    r = run_drive(p, cmd[:, None], axes=(axis,), pwm=pwm, load_torque_nm=load, log_every=50, seed=2)
    s = r.summary(axis)
    assert s["max_current_a"] <= ax.motor.current_limit_a
    assert s["max_current_a"] >= 0.9 * ax.motor.current_limit_a  # the limit was reached, not avoided
    assert s["max_voltage_v"] <= ax.motor.voltage_limit_v * (1 + 1e-12)


def no_fw_top_speed(p):
    """Crane speed where the steady voltage with i_d = 0 reaches U_dc/sqrt(3) (dq equations + friction)."""
    ax = p.crane
    m = ax.motor

    def excess(v):
        i_q, omega = load_current(p, "crane", v, 0.0)
        w_e = m.pole_pairs * omega
        return math.hypot(w_e * m.inductance_h * i_q, m.resistance_ohm * i_q + w_e * m.flux_wb) - m.voltage_limit_v

    return brentq(excess, 1.0, 6.0)


def test_field_weakening_at_the_crane_design_speed():
    """Back-EMF at 5 m/s (243 V) exceeds U_dc/sqrt(3) (219 V): with field weakening the crane holds 5 m/s
    inside both Eq. 7 limits; without it, it stalls at the speed where the voltage circle is reached."""
    base = params()
    v_max = no_fw_top_speed(base)
    assert 4.0 < v_max < 4.5
    fw = hold(base, "crane", 5.0, 1.0, log_every=10, seed=5).summary("crane", 0.2)
    assert fw["final_speed_mps"] == pytest.approx(5.0, rel=1e-3)
    assert fw["id_a"] < -15.0
    assert fw["max_voltage_v"] <= base.crane.motor.voltage_limit_v * (1 + 1e-12)
    no_fw = params(drive__field_weakening=0)
    n = round(6.0 / no_fw.sensors.drive_period_s)  # from rest: the top speed is approached from below
    r = run_drive(no_fw, np.full((n, 1), 5.0), axes=("crane",), log_every=10, seed=5)
    s = r.summary("crane", 0.2)
    assert s["final_speed_mps"] == pytest.approx(v_max, rel=3e-3)
    assert abs(s["id_a"]) < 0.5


def test_adhesion_limit_forces_slip():
    """A wet rail (adhesion scaled to 0.1) cannot pass the trolley's full torque: the wheels spin, the
    traction force stays at the Eq. 8 limit and the axis accelerates only as that force allows."""
    p = quiet(drive__adhesion_scale=0.1)
    ax = p.trolley
    n = round(0.5 / p.sensors.drive_period_s)
    r = run_drive(p, np.full((n, 1), 2.0), axes=("trolley",))
    v = r.axis_state(ly.AS_SPEED)
    v_start = np.concatenate([[0.0], v[:-1]])  # the force of tick k acts from the speed at its start
    mu_j = 0.24 + 12.0 / (100.0 + 8.0 * 3.6 * np.abs(v_start))
    f_adh = 0.1 * mu_j * ax.mass_kg * p.gravity_mps2
    assert r.axis_state(ly.AS_SLIP).mean() > 0.5
    assert np.all(np.abs(r.axis_diag(ly.AD_F_TRACTION)) <= f_adh * (1 + 1e-12))
    wheel_speed = r.axis_state(ly.AS_OMEGA) * ax.wheel_radius_m / ax.gear_ratio
    assert wheel_speed[-1] > 2 * v[-1]
    accel = (v - v_start) / p.sensors.drive_period_s
    assert np.all(accel <= f_adh / ax.mass_kg * (1 + 1e-9))
    dry = run_drive(quiet(), np.full((n, 1), 2.0), axes=("trolley",))
    assert not dry.axis_state(ly.AS_SLIP).any()


def test_failed_motor_leaves_the_others_to_carry_the_load():
    p = quiet()
    d = da.build_drive(p, axes=("crane",), speed0_mps=2.0)
    d.motor_input[1, ly.MI_ENABLE] = 0.0
    n = round(1.5 / p.sensors.drive_period_s)
    r = run_drive(p, np.full((n, 1), 2.0), arrays=d, log_every=10)
    i_q4, _ = load_current(p, "crane", 2.0, 0.0)
    assert r.summary("crane", 0.2)["final_speed_mps"] == pytest.approx(2.0, rel=1e-4)
    assert r.window_mean(r.motor_state(ly.MS_IQ, 0), 0.2) == pytest.approx(i_q4 * 4 / 3, rel=5e-3)
    assert np.all(r.motor_state(ly.MS_IQ, 1) == 0.0)


def test_gains_follow_the_design_rule():
    p = params()
    m = p.crane.motor
    alpha = p.drive.current_bandwidth_radps
    fine = drive_gains(p.crane, p.drive, 1e-8)  # the discrete rule tends to the continuous IMC rule
    assert fine.kp_current_v_per_a == pytest.approx(alpha * m.inductance_h, rel=1e-3)
    assert fine.ki_current_v_per_as == pytest.approx(alpha * m.resistance_ohm, rel=1e-3)
    g = drive_gains(p.crane, p.drive, p.sensors.drive_period_s)
    j_eq = m.inertia_kgm2 + 12000 * 0.2**2 / (10**2 * 4)
    assert g.kp_speed_a_per_radps == pytest.approx(p.drive.speed_bandwidth_radps * j_eq / (1.5 * 0.972))


def test_energy_balance_over_an_acceleration():
    """From rest to 1.5 m/s (current limit, then the speed loop): the electrical energy in equals the kinetic
    energy gained (axis mass and rotors) plus copper, friction and damping losses, within 1 %."""
    p = quiet()
    ax = p.trolley
    m = ax.motor
    ts = p.sensors.drive_period_s
    r = run_drive(p, np.full((round(2.0 / ts), 1), 1.5), axes=("trolley",))
    rows = list(r.arrays.motors_of("trolley"))
    e_in = r.motor_diag_log[:, rows, ly.MD_P_ELEC].sum() * ts
    i2 = (r.motor_state_log[:, rows, ly.MS_ID] ** 2 + r.motor_state_log[:, rows, ly.MS_IQ] ** 2).sum(axis=1)
    i2_start = np.concatenate([[0.0], i2[:-1]])
    copper = 1.5 * m.resistance_ohm * 0.5 * (i2 + i2_start).sum() * ts  # trapezoid over each period
    omega, v = r.axis_state(ly.AS_OMEGA), r.axis_state(ly.AS_SPEED)
    friction = (ax.rolling_friction * ax.mass_kg * p.gravity_mps2 * np.tanh(v / p.drive.friction_smoothing_mps)
                * v).sum() * ts
    damping = (ax.n_motors * m.damping_nms * omega**2).sum() * ts
    kinetic = 0.5 * ax.mass_kg * v[-1] ** 2 + 0.5 * ax.n_motors * m.inertia_kgm2 * omega[-1] ** 2
    assert v[-1] == pytest.approx(1.5, rel=1e-3)
    assert kinetic > 0.3 * e_in and friction > 0.1 * e_in
    assert kinetic + copper + friction + damping == pytest.approx(e_in, rel=0.01)


def test_torque_scale_models_unequal_sharing():
    """One crane motor delivering half its torque: the shared i_q* rises so that 3.5 motors' worth of torque
    carries the load, i_q = T_needed / (3.5 k_t)."""
    p = quiet()
    d = da.build_drive(p, axes=("crane",), speed0_mps=2.0)
    d.motor_input[2, ly.MI_TORQUE_SCALE] = 0.5
    r = run_drive(p, np.full((round(1.5 / p.sensors.drive_period_s), 1), 2.0), arrays=d, log_every=10)
    i_q4, _ = load_current(p, "crane", 2.0, 0.0)
    assert r.window_mean(r.motor_state(ly.MS_IQ, 0), 0.2) == pytest.approx(i_q4 * 4 / 3.5, rel=5e-3)
    assert r.window_mean(r.motor_diag(ly.MD_TORQUE, 2), 0.2) == pytest.approx(
        0.5 * r.window_mean(r.motor_diag(ly.MD_TORQUE, 0), 0.2), rel=1e-3)


def ramp(p, axis, accel_mps2, duration_s):
    """Drive ``axis`` through the closed loop's tick runner along a speed ramp from rest; returns the
    drive arrays and the largest |commanded - true speed| at the ends of the position steps (m/s)."""
    drv = da.build_drive(p, (axis,))
    drive = drv.kernel_args()
    axs = drv.axis_state
    Ts = p.position_loop.Ts
    tps = round(Ts / p.sensors.drive_period_s)
    noise = np.zeros((tps, noise_width(drv.n_motors, 1)))
    v = np.zeros(1)
    lag = 0.0
    for _ in range(round(duration_s / Ts)):
        v_from, v = v, v + accel_mps2 * Ts
        drive_ticks(drive, v_from, v, noise, 0, tps)
        lag = max(lag, abs(v[0] - axs[0, ly.AS_SPEED]))
    return axs, drv.motor_state, lag


@pytest.mark.parametrize("axis", ["crane", "trolley"])
def test_acceleration_feedforward_supplies_newtons_current_on_a_ramp(axis):
    """With the feed-forward the speed loop follows a 1 m/s^2 ramp from rest with a small error and the
    current is Newton's: i_q = ((m + J k^2) a / k + F_r / k + B k v) / (n k_t); without it (the paper's
    speed PI alone) the speed lags several times more at the start of the ramp."""
    a = 1.0
    lag = {ff: ramp(quiet(drive__accel_feedforward=ff), axis, a, 1.0)[2] for ff in (0, 1)}
    p = quiet()
    axs, ms, _ = ramp(p, axis, a, 1.0)
    ax, m = p.axis(axis), p.axis(axis).motor
    k = ax.gear_ratio / ax.wheel_radius_m
    v = axs[0, ly.AS_SPEED]
    f_r = ax.rolling_friction * ax.mass_kg * p.gravity_mps2 * math.tanh(v / p.drive.friction_smoothing_mps)
    torque = ((ax.mass_kg + ax.n_motors * m.inertia_kgm2 * k * k) * a + f_r) / k + ax.n_motors * m.damping_nms * k * v
    i_q = torque / (ax.n_motors * 1.5 * m.pole_pairs * m.flux_wb)
    assert ms[:, ly.MS_IQ] == pytest.approx(i_q, rel=0.01)
    assert lag[1] < 0.005
    assert lag[0] > 3 * lag[1]


@pytest.mark.parametrize("limit", ["eq10", "current"])
def test_crane_torque_capped_by_eq10(limit):
    """Crane step from rest to 3 m/s: the speed PI sits at its i_q cap while accelerating; the cap is
    T_out / k_t = 123 N m / (1.5 psi_f) of Eq. 10 (T_out = min(T_e, T_j), T_j at the design speed) or the Eq. 7
    current limit times its margin, 0.98 sqrt(2) I_N."""
    p = quiet(drive__torque_limit=limit)
    m = p.crane.motor
    n = round(0.5 / p.sensors.drive_period_s)
    r = run_drive(p, np.full((n, 1), 3.0), axes=("crane",), log_every=10)
    cap = 123.0 / (1.5 * m.flux_wb) if limit == "eq10" else 0.98 * math.sqrt(2) * 63.0
    i_q_ref = r.axis_diag(ly.AD_IQ_REF)
    assert i_q_ref.max() == pytest.approx(cap, rel=1e-12)
    assert np.mean(i_q_ref[r.t_s > 0.1] == i_q_ref.max()) > 0.9  # at the cap for the whole acceleration
    assert r.motor_state(ly.MS_IQ)[r.t_s > 0.1].max() <= cap * 1.01


@pytest.mark.parametrize("axis,limit", [("crane", "eq10"), ("crane", "current"), ("trolley", "eq10")])
def test_drive_acceleration_limit_is_what_the_drives_deliver(axis, limit):
    """A step from rest to half the speed limit: while the speed PI sits at its i_q cap the axis accelerates at
    drive_accel_limit_mps2, which the supervisor's controlled stop plans with (Newton's law with the rotors'
    inertia; the measured slope over the middle of the acceleration)."""
    from lgcf.params import drive_accel_limit_mps2

    p = quiet(drive__torque_limit=limit)
    ax = p.axis(axis)
    n = round(1.5 / p.sensors.drive_period_s)
    r = run_drive(p, np.full((n, 1), 0.5 * ax.speed_limit_mps), axes=(axis,), log_every=10)
    v = r.axis_state(ly.AS_SPEED)
    mid = (v > 0.2 * v.max()) & (v < 0.7 * v.max())
    slope = np.polyfit(r.t_s[mid], v[mid], 1)[0]
    assert slope == pytest.approx(drive_accel_limit_mps2(ax, p.drive, p.gravity_mps2), rel=0.01)


def test_speed_loop_reads_the_encoder_speed_of_this_period_unless_delayed():
    """Sec. 2.1 delays theta_e, i_d and i_q by one period, not the speed: on a noise-free speed step the
    undelayed speed loop answers the first tick's friction deceleration one tick earlier than with
    ``sensors.encoder_speed_delayed`` (noise-free, started at the commanded speed with no current)."""
    first_move = {}
    for delayed in (False, True):
        p = with_values(quiet(), {"sensors.encoder_speed_delayed": delayed, "drive.accel_feedforward": 0})
        d = da.build_drive(p, axes=("trolley",), speed0_mps=1.0)
        r = run_drive(p, np.full((5, 1), 1.0), arrays=d)
        i_ref = r.axis_diag(ly.AD_IQ_REF)
        first_move[delayed] = int(np.argmax(i_ref != 0.0))
    assert first_move == {False: 1, True: 2}
