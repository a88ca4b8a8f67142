"""Faults compose: every kind overlapping itself and another kind, checked where one, both and the other only
act, against the combined effect written out here (docs/faults.md, "How faults combine"); and two
overlapping bus sags end to end."""

import numpy as np
import pytest

from lgcf.params import FacilityParams, with_values
from lgcf.paths import load_path
from lgcf.plant import bridge as br
from lgcf.safety.faults import FAULT_KINDS, Fault, apply_rover_faults, parse_fault
from lgcf.sim.rover_sensors import ROVER_SENSORS, faulted_vision

SEED = 0
PARAMS = FacilityParams()


@pytest.fixture(scope="module")
def path3():
    return load_path("3", seed=SEED)


def frames(path, faults, axis=0):
    """The run's vision frames of one axis with ``faults``: (frame times (s), frames (m))."""
    vision = faulted_vision(path, PARAMS, SEED, faults)
    return vision.t_s, (vision.x_m, vision.y_m)[axis]


def angle_readings(path, faults, axis=0):
    """The run's cable-angle samples of one axis with ``faults``: (times (s), raw departure (rad))."""
    t, _, _, raw = ROVER_SENSORS["cable-angle"].samples(path, PARAMS, SEED, faults)[axis][0]
    return t, raw


def telemetry(path, faults, axis=0):
    """The run's telemetry samples of one axis: (times (s), arrival (s), acceleration (m/s^2), speed (m/s))."""
    (t, arrival, accel, _), (_, _, speed, _) = ROVER_SENSORS["telemetry"].samples(path, PARAMS, SEED, faults)[axis]
    return t, arrival, accel, speed


def last_before(t, t_s):
    """Index of the last sample before ``t_s``."""
    return int(np.flatnonzero(t < t_s)[-1])


def between(t, a, b):
    return (t >= a) & (t < b)


# The vision frames.

def test_two_vision_dropouts_lose_the_union_of_their_windows(path3):
    t, clean = frames(path3, ())
    _, z = frames(path3, (Fault("vision_dropout", 1.0, 2.0), Fault("vision_dropout", 2.0, 2.0)))
    lost = between(t, 1.0, 4.0)
    assert np.isnan(z[lost]).all() and np.array_equal(z[~lost], clean[~lost])


@pytest.mark.parametrize("order", [1, -1])
def test_a_dropout_inside_a_freeze_loses_its_frames_and_the_frozen_frame_returns_after_it(path3, order):
    """Dropout 1-3 s, freeze 2-4 s: no frames 1-3 s (dropout only, then both), the frame before 2 s
    from 3 to 4 s (freeze only), whichever is given first."""
    t, clean = frames(path3, ())
    _, z = frames(path3, (Fault("vision_dropout", 1.0, 2.0), Fault("vision_freeze", 2.0, 2.0))[::order])
    assert np.isnan(z[between(t, 1.0, 3.0)]).all()
    assert np.all(z[between(t, 3.0, 4.0)] == clean[last_before(t, 2.0)])
    outside = ~between(t, 1.0, 4.0)
    assert np.array_equal(z[outside], clean[outside])


@pytest.mark.parametrize("order", [1, -1])
def test_two_overlapping_freezes_hold_one_frame_from_the_first_start_to_the_last_end(path3, order):
    """Freezes 1-3 s and 2-4 s: the camera is frozen from 1 s, so every frame from 1 to 4 s (first only,
    both, second only) is the last one before 1 s, in either order."""
    t, clean = frames(path3, ())
    _, z = frames(path3, (Fault("vision_freeze", 1.0, 2.0), Fault("vision_freeze", 2.0, 2.0))[::order])
    assert np.all(z[between(t, 1.0, 4.0)] == clean[last_before(t, 1.0)])
    outside = ~between(t, 1.0, 4.0)
    assert np.array_equal(z[outside], clean[outside])


def test_two_outliers_on_one_frame_add(path3):
    t, clean = frames(path3, ())
    faults = (Fault("vision_outlier", 2.0, magnitude_m=0.5), Fault("vision_outlier", 1.99, magnitude_m=0.25),
              Fault("vision_outlier", 5.0, magnitude_m=-0.3))
    _, z = frames(path3, faults)
    both, one = int(np.searchsorted(t, 2.0)), int(np.searchsorted(t, 5.0))
    assert z[both] - clean[both] == pytest.approx(0.75, abs=1e-12)
    assert z[one] - clean[one] == pytest.approx(-0.3, abs=1e-12)
    rest = np.ones(len(t), bool)
    rest[[both, one]] = False
    assert np.array_equal(z[rest], clean[rest])
    assert np.array_equal(frames(path3, faults, axis=1)[1], frames(path3, (), axis=1)[1])


@pytest.mark.parametrize("order", [1, -1])
def test_an_outlier_shows_outside_a_freeze_is_held_from_just_before_it_and_hidden_inside_it(path3, order):
    """Freeze 2-4 s; outliers at 1 s (outlier only), on the last frame before 2 s (the freeze holds it)
    and at 3 s (both: the frozen camera sends the held frame, no outlier)."""
    t, clean = frames(path3, ())
    held = last_before(t, 2.0)
    faults = (Fault("vision_freeze", 2.0, 2.0), Fault("vision_outlier", 1.0, magnitude_m=0.5),
              Fault("vision_outlier", float(t[held]) - 1e-3, magnitude_m=0.25),
              Fault("vision_outlier", 3.0, magnitude_m=0.5))
    _, z = frames(path3, faults[::order])
    alone = int(np.searchsorted(t, 1.0))
    assert z[alone] - clean[alone] == pytest.approx(0.5, abs=1e-12)
    assert np.all(z[between(t, 2.0, 4.0)] == clean[held] + 0.25) and z[held] == clean[held] + 0.25
    rest = ~between(t, 2.0, 4.0)
    rest[[alone, held]] = False
    assert np.array_equal(z[rest], clean[rest])


# The cable-angle readings.

def test_two_angle_dropouts_lose_the_union_of_their_windows(path3):
    t, clean = angle_readings(path3, ())
    _, raw = angle_readings(path3, (Fault("angle_dropout", 1.0, 2.0), Fault("angle_dropout", 2.0, 2.0)))
    lost = between(t, 1.0, 4.0)
    assert np.isnan(raw[lost]).all() and np.array_equal(raw[~lost], clean[~lost])


@pytest.mark.parametrize("order", [1, -1])
def test_an_angle_dropout_inside_a_stuck_reading(path3, order):
    t, clean = angle_readings(path3, ())
    _, raw = angle_readings(path3, (Fault("angle_dropout", 1.0, 2.0), Fault("angle_stuck", 2.0, 2.0))[::order])
    assert np.isnan(raw[between(t, 1.0, 3.0)]).all()
    assert np.all(raw[between(t, 3.0, 4.0)] == clean[last_before(t, 2.0)])
    outside = ~between(t, 1.0, 4.0)
    assert np.array_equal(raw[outside], clean[outside])


@pytest.mark.parametrize("order", [1, -1])
def test_two_overlapping_stuck_readings_hold_one_reading(path3, order):
    t, clean = angle_readings(path3, ())
    _, raw = angle_readings(path3, (Fault("angle_stuck", 1.0, 2.0), Fault("angle_stuck", 2.0, 2.0))[::order])
    assert np.all(raw[between(t, 1.0, 4.0)] == clean[last_before(t, 1.0)])
    outside = ~between(t, 1.0, 4.0)
    assert np.array_equal(raw[outside], clean[outside])


def test_two_angle_biases_add_on_their_axis_only(path3):
    t, clean = angle_readings(path3, ())
    faults = (Fault("angle_bias", 2.0, angle_rad=0.01), Fault("angle_bias", 3.0, angle_rad=-0.004),
              Fault("angle_bias", 1.0, angle_rad=0.02, axis="trolley"))
    d = angle_readings(path3, faults)[1] - clean
    assert np.all(d[t < 2.0] == 0.0)
    assert np.allclose(d[between(t, 2.0, 3.0)], 0.01, rtol=0, atol=1e-15)
    assert np.allclose(d[t >= 3.0], 0.006, rtol=0, atol=1e-15)
    d = angle_readings(path3, faults, axis=1)[1] - angle_readings(path3, (), axis=1)[1]
    assert np.all(d[t < 1.0] == 0.0) and np.allclose(d[t >= 1.0], 0.02, rtol=0, atol=1e-15)


@pytest.mark.parametrize("order", [1, -1])
def test_a_bias_before_and_during_a_stuck_reading(path3, order):
    """Bias 0.01 rad from 1 s, stuck 2-4 s, bias 0.02 rad from 3 s: the first bias alone 1-2 s, the
    stuck reading (with the first bias it carried) 2-4 s, both biases from 4 s (the stuck reading ends)."""
    t, clean = angle_readings(path3, ())
    faults = (Fault("angle_stuck", 2.0, 2.0), Fault("angle_bias", 3.0, angle_rad=0.02),
              Fault("angle_bias", 1.0, angle_rad=0.01))
    _, raw = angle_readings(path3, faults[::order])
    assert np.array_equal(raw[t < 1.0], clean[t < 1.0])
    assert np.allclose(raw[between(t, 1.0, 2.0)] - clean[between(t, 1.0, 2.0)], 0.01, rtol=0, atol=1e-15)
    held = last_before(t, 2.0)
    assert np.all(raw[between(t, 2.0, 4.0)] == clean[held] + 0.01)
    assert np.allclose(raw[t >= 4.0] - clean[t >= 4.0], 0.03, rtol=0, atol=1e-15)


# The telemetry packets.

def test_two_telemetry_losses_lose_the_union_of_their_windows(path3):
    t, arrival0, _, _ = telemetry(path3, ())
    _, arrival, _, _ = telemetry(path3, (Fault("telemetry_loss", 1.0, 2.0), Fault("telemetry_loss", 2.0, 2.0)))
    lost = between(t, 1.0, 4.0)
    assert np.all(arrival[lost] == np.inf) and np.array_equal(arrival[~lost], arrival0[~lost])


def test_two_latency_spikes_add_and_a_lost_packet_stays_lost(path3):
    """Latency 0.2 s over 1-3 s, 0.3 s over 2-4 s, loss over 3.5-5 s: +0.2, +0.5, +0.3, lost (latency and
    loss, then loss alone)."""
    t, arrival0, _, _ = telemetry(path3, ())
    faults = (Fault("telemetry_latency", 2.0, 2.0, latency_s=0.3), Fault("telemetry_loss", 3.5, 1.5),
              Fault("telemetry_latency", 1.0, 2.0, latency_s=0.2))
    _, arrival, _, _ = telemetry(path3, faults)
    came = np.isfinite(arrival0)  # the link's own losses stay lost
    assert np.all(arrival[~came] == np.inf)
    for a, b, extra in ((1.0, 2.0, 0.2), (2.0, 3.0, 0.5), (3.0, 3.5, 0.3)):
        window = between(t, a, b) & came
        assert window.sum() > 10 and np.allclose(arrival[window] - arrival0[window], extra, rtol=0, atol=1e-12)
    assert np.all(arrival[between(t, 3.5, 5.0)] == np.inf)
    outside = ~between(t, 1.0, 5.0)
    assert np.array_equal(arrival[outside], arrival0[outside])


def test_two_telemetry_biases_add_and_a_lost_packet_keeps_its_values_unseen(path3):
    """Biases 0.5 m/s^2 from 2 s and -0.2 m/s^2 from 3 s on the crane's axis, loss 2.5-3.5 s: the speed
    carries each bias's integral from its start."""
    t, arrival0, accel0, speed0 = telemetry(path3, ())
    faults = (Fault("telemetry_bias", 3.0, accel_mps2=-0.2), Fault("telemetry_bias", 2.0, accel_mps2=0.5),
              Fault("telemetry_loss", 2.5, 1.0))
    _, arrival, accel, speed = telemetry(path3, faults)
    expected_accel = np.where(t >= 2.0, 0.5, 0.0) + np.where(t >= 3.0, -0.2, 0.0)
    expected_speed = 0.5 * np.clip(t - 2.0, 0, None) - 0.2 * np.clip(t - 3.0, 0, None)
    assert np.allclose(accel - accel0, expected_accel, rtol=0, atol=1e-12)
    assert np.allclose(speed - speed0, expected_speed, rtol=0, atol=1e-9)
    lost = between(t, 2.5, 3.5)
    assert np.all(arrival[lost] == np.inf) and np.array_equal(arrival[~lost], arrival0[~lost])
    assert np.array_equal(telemetry(path3, faults, axis=1)[2], telemetry(path3, (), axis=1)[2])


# The rover's acceleration.

def test_two_overruns_add_and_the_vision_sees_the_faster_rover_with_an_outlier_on_top(path3):
    """Overruns of the crane's axis 1.0 m/s^2 over 1-3 s and 0.5 m/s^2 over 2-4 s: +1.0, +1.5, +0.5; an
    outlier at 2.5 s (both kinds) and at 0.5 s (outlier only) adds to the frames of the faster rover."""
    overruns = (Fault("rover_overrun", 2.0, 2.0, accel_mps2=0.5), Fault("rover_overrun", 1.0, 2.0, accel_mps2=1.0))
    fast = apply_rover_faults(path3, overruns)
    t = path3.t_s
    extra = fast.ax_mps2 - path3.ax_mps2
    for a, b, value in ((0.0, 1.0, 0.0), (1.0, 2.0, 1.0), (2.0, 3.0, 1.5), (3.0, 4.0, 0.5), (4.0, 99.0, 0.0)):
        assert np.allclose(extra[between(t, a, b)], value, rtol=0, atol=1e-12), (a, b)
    assert np.array_equal(fast.ay_mps2, path3.ay_mps2)
    # the rover's extra displacement, integrated here: 0.5 a (t - t0)^2 in each window, linear after
    shift = sum(a * np.where(t < t0, 0.0, np.where(t < t1, 0.5 * (t - t0) ** 2, (t1 - t0) * (t - 0.5 * (t0 + t1))))
                for a, t0, t1 in ((1.0, 1.0, 3.0), (0.5, 2.0, 4.0)))
    assert np.allclose(fast.x_m - path3.x_m, shift, rtol=0, atol=5e-3)
    outliers = (Fault("vision_outlier", 2.5, magnitude_m=0.4), Fault("vision_outlier", 0.5, magnitude_m=0.4))
    ft, on_fast = frames(fast, ())
    _, both = frames(fast, outliers)
    hit = np.searchsorted(ft, [0.5, 2.5])
    d = both - on_fast
    assert np.allclose(d[hit], 0.4, rtol=0, atol=1e-12) and np.all(np.delete(d, hit) == 0.0)
    assert np.allclose(on_fast - frames(path3, ())[1], np.interp(ft, t, shift), rtol=0, atol=5e-3)


# The drive kernel's inputs, as the run's fault clock sets them at each start and end.

PLANAR = with_values(FacilityParams(), {"bridge.model": "planar"})


def clock(params, faults):
    """The run's drive arrays and fault clock (lgcf.sim.closed_loop) for ``faults``."""
    from lgcf.sim.closed_loop import DriveFaultClock
    from lgcf.sim.drive_arrays import build_drive

    drv = build_drive(params, position0_m=np.zeros(2))
    return drv, DriveFaultClock(drv, params, faults)


def bus_v(drv):
    from lgcf.layout import MP_UDC

    return drv.motor_params[:, MP_UDC].copy()


def noise(drv):
    from lgcf.layout import CF_SIG_OMEGA, CF_SIG_THETA

    return drv.config[CF_SIG_THETA], drv.config[CF_SIG_OMEGA]


def flags(drv):
    from lgcf.layout import AI_SCALE_VALID, MI_ENABLE, MI_ENCODER_VALID

    return drv.motor_input[:, MI_ENABLE].copy(), drv.motor_input[:, MI_ENCODER_VALID].copy(), \
        drv.axis_input[:, AI_SCALE_VALID].copy()


def nominal_bus_v(params):
    """Each motor's nominal bus voltage (V), from the plant's parameters: crane motors, then trolley."""
    plant = params.plant_params()
    return np.array([plant.axis(a).motor.dc_bus_v for a in ("crane", "trolley") for _ in range(plant.axis(a).n_motors)])


def test_two_bus_sags_multiply_while_both_act_and_the_second_acts_alone_after_the_first():
    """Sags of 0.1 at 1-4 s and 0.2 at 2-8 s: 0.9, 0.9 x 0.8, 0.8, then nominal."""
    drv, c = clock(PARAMS, (Fault("bus_sag", 1.0, 3.0, fraction=0.1), Fault("bus_sag", 2.0, 6.0, fraction=0.2)))
    v0 = nominal_bus_v(PARAMS)
    for t_s, factor in ((0.0, 1.0), (1.5, 0.9), (3.0, 0.72), (5.0, 0.8), (9.0, 1.0)):
        c.advance(t_s)
        assert bus_v(drv) == pytest.approx(v0 * factor, rel=1e-15), t_s


def test_a_bus_sag_and_an_encoder_burst_overlapping():
    drv, c = clock(PARAMS, (Fault("bus_sag", 1.0, 3.0, fraction=0.3), Fault("encoder_burst", 2.0, 6.0, factor=40.0)))
    v0, s = nominal_bus_v(PARAMS), PARAMS.sensors
    n0 = (s.encoder_angle_noise_rad, s.encoder_speed_noise_radps)
    for t_s, sag, burst in ((1.5, 0.7, 1.0), (3.0, 0.7, 40.0), (5.0, 1.0, 40.0), (9.0, 1.0, 1.0)):
        c.advance(t_s)
        assert bus_v(drv) == pytest.approx(v0 * sag, rel=1e-15), t_s
        assert noise(drv) == pytest.approx((n0[0] * burst, n0[1] * burst), rel=1e-15), t_s


def test_two_encoder_bursts_multiply_and_a_lost_encoder_stays_lost_after_a_burst():
    """Bursts x10 at 1-4 s and x5 at 2-8 s: x10, x50, x5; an encoder lost at 3 s (during both) stays lost
    after them."""
    s = PARAMS.sensors
    drv, c = clock(PARAMS, (Fault("encoder_burst", 1.0, 3.0, factor=10.0), Fault("encoder_burst", 2.0, 6.0, factor=5.0),
                            Fault("encoder_loss", 3.0, axis="trolley", motor=1)))
    for t_s, factor, lost in ((1.5, 10.0, False), (3.0, 50.0, True), (5.0, 5.0, True), (9.0, 1.0, True)):
        c.advance(t_s)
        assert noise(drv) == pytest.approx((s.encoder_angle_noise_rad * factor, s.encoder_speed_noise_radps * factor),
                                           rel=1e-15), t_s
        enable, valid, _ = flags(drv)
        assert list(valid) == [1.0] * 5 + [0.0 if lost else 1.0] and np.all(enable == 1.0), t_s


def test_encoder_losses_and_motor_failures_unite():
    """Encoder of crane motor 0 lost at 1 s and again at 2 s, crane motor 1's at 3 s; motor 0 fails at 2 s
    and motor 2 during a bus sag (1.5-2.5 s) at 2.2 s: every loss from its start, the sag alone before."""
    faults = (Fault("encoder_loss", 1.0), Fault("encoder_loss", 2.0), Fault("encoder_loss", 3.0, motor=1),
              Fault("motor_failure", 2.0), Fault("bus_sag", 1.5, 1.0, fraction=0.5), Fault("motor_failure", 2.2, motor=2))
    drv, c = clock(PARAMS, faults)
    v0 = nominal_bus_v(PARAMS)
    for t_s, valid, enable, sag in ((1.2, [0, 1, 1, 1], [1, 1, 1, 1], 1.0), (1.7, [0, 1, 1, 1], [1, 1, 1, 1], 0.5),
                                    (2.3, [0, 1, 1, 1], [0, 1, 0, 1], 0.5), (3.5, [0, 0, 1, 1], [0, 1, 0, 1], 1.0)):
        c.advance(t_s)
        e, v, _ = flags(drv)
        assert list(v) == valid + [1, 1] and list(e) == enable + [1, 1], t_s
        assert bus_v(drv) == pytest.approx(v0 * sag, rel=1e-15), t_s


def rails_adhesion(drv):
    """The adhesion scale of the crane's wheels on each rail: (left, right), each one value."""
    w = drv.wheels
    left, right = (w[w[:, br.WH_RAIL] == r, br.WH_ADH_SCALE] for r in (0, 1))
    assert np.ptp(left) == 0 and np.ptp(right) == 0
    return float(left[0]), float(right[0])


def test_two_adhesion_drops_on_one_rail_multiply_and_the_other_rail_keeps_its_own():
    faults = (Fault("adhesion_drop", 1.0, 3.0, rail="left", fraction=0.5),
              Fault("adhesion_drop", 2.0, 6.0, rail="left", fraction=0.2),
              Fault("adhesion_drop", 3.0, 3.0, rail="right", fraction=0.4))
    drv, c = clock(PLANAR, faults)
    for t_s, left, right in ((1.5, 0.5, 1.0), (2.5, 0.4, 1.0), (3.5, 0.4, 0.6), (5.0, 0.8, 0.6), (7.0, 0.8, 1.0),
                             (9.0, 1.0, 1.0)):
        c.advance(t_s)
        assert rails_adhesion(drv) == pytest.approx((left, right), rel=1e-15), t_s
        assert np.all(drv.wheels[drv.wheels[:, br.WH_RAIL] < 0, br.WH_ADH_SCALE] == 1.0), t_s


def wheel_k(params, motor, offsets_m):
    """k = r_g / r_w of crane wheel ``motor`` with its built-in diameter offset and ``offsets_m`` added."""
    plant = params.plant_params()
    built = plant.bridge.crane_wheel_diameter_offsets_m[motor]
    return plant.crane.gear_ratio / (plant.crane.wheel_radius_m + 0.5 * (built + sum(offsets_m)))


def test_wheel_wear_offsets_add_an_adhesion_drop_on_its_rail_and_a_rolling_wheel_keeps_rolling():
    """Crane wheel 2 (right rail) wears by 2 mm at 2 s and 3 mm more at 4 s; an adhesion drop on the
    right rail 1-3 s: drop alone, both, the wear alone; the wheel's shaft follows its side while rolling,
    and an event that leaves its radius alone leaves its shaft alone."""
    faults = (Fault("adhesion_drop", 1.0, 2.0, rail="right", fraction=0.3),
              Fault("wheel_diameter", 4.0, motor=2, offset_m=0.003), Fault("wheel_diameter", 2.0, motor=2, offset_m=0.002))
    drv, c = clock(PLANAR, faults)
    side = int(drv.wheels[2, br.WH_SIDE])
    drv.sides[side, br.SD_SPEED] = 1.5
    for t_s, adhesion, offsets in ((1.5, 0.7, ()), (2.5, 0.7, (0.002,)), (3.5, 1.0, (0.002,)), (5.0, 1.0, (0.002, 0.003))):
        drv.wheels[2, br.WH_OMEGA] = -1.0  # a marker: only a radius change moves the shaft
        c.advance(t_s)
        assert rails_adhesion(drv)[1] == pytest.approx(adhesion, rel=1e-15), t_s
        assert drv.wheels[2, br.WH_K] == pytest.approx(wheel_k(PLANAR, 2, offsets), rel=1e-13), t_s
        changed = t_s in (2.5, 5.0)
        assert drv.wheels[2, br.WH_OMEGA] == (1.5 * drv.wheels[2, br.WH_K] if changed else -1.0), t_s
    assert [drv.wheels[m, br.WH_K] for m in (0, 1, 3)] == pytest.approx([wheel_k(PLANAR, m, ()) for m in (0, 1, 3)],
                                                                      rel=1e-15)


def test_scale_losses_unite_and_outlast_an_adhesion_drop():
    faults = (Fault("scale_loss", 2.0, rail="right"), Fault("scale_loss", 3.0, rail="right"),
              Fault("adhesion_drop", 1.0, 2.0, rail="left", fraction=0.5), Fault("scale_loss", 4.0, rail="left"))
    drv, c = clock(PLANAR, faults)
    for t_s, scales, left in ((1.5, [1, 1, 1], 0.5), (2.5, [1, 0, 1], 0.5), (3.5, [1, 0, 1], 1.0), (5.0, [0, 0, 1], 1.0)):
        c.advance(t_s)
        assert list(flags(drv)[2]) == scales and rails_adhesion(drv)[0] == pytest.approx(left, rel=1e-15), t_s


def test_every_kind_is_composed_above():
    """Each kind of FAULT_KINDS appears in this file's tests overlapping itself (or another of its kind)."""
    from pathlib import Path

    text = Path(__file__).read_text()
    assert [k for k in FAULT_KINDS if text.count(f'Fault("{k}"') < 2] == []


@pytest.mark.slow
def test_two_overlapping_bus_sags_end_to_end():
    """Sags of 0.5 at 1-4 s and 0.25 at 2-8 s on path 3 at drive fidelity: the run equals, bit for bit, the
    run with three sags in a row (0.5 over 1-2 s, the product's 0.625 over 2-4 s, 0.25 over 4-8 s: each
    instant's bus voltage written out), and differs from the first sag alone; the events say when each
    sag starts and ends."""
    from lgcf.events import EventKind, read_events
    from lgcf.sim.api import simulate

    def run(*texts):
        return simulate(3, "pi", "drive", PARAMS, seed=1, faults=tuple(parse_fault(t) for t in texts))

    both = run("bus_sag:start_s=1,duration_s=3,fraction=0.5", "bus_sag:start_s=2,duration_s=6,fraction=0.25")
    in_a_row = run("bus_sag:start_s=1,duration_s=1,fraction=0.5", "bus_sag:start_s=2,duration_s=2,fraction=0.625",
                   "bus_sag:start_s=4,duration_s=4,fraction=0.25")
    first = run("bus_sag:start_s=1,duration_s=3,fraction=0.5")
    for name, signal in both.signals.items():
        assert np.array_equal(signal, in_a_row.signals[name]), name
    moving = [n for n in both.signals if n.endswith("_current_a")]
    assert any(not np.array_equal(both.signals[n], first.signals[n]) for n in moving)
    events = [(e.t_s, e.kind) for e in read_events(both.metrics["events"]) if e.kind.value.startswith("fault")]
    assert events == [(1.0, EventKind.FAULT), (2.0, EventKind.FAULT), (4.0, EventKind.FAULT_CLEARED),
                      (8.0, EventKind.FAULT_CLEARED)]


def test_a_kind_whose_window_and_combining_disagree_is_refused():
    """A hold window combines as a hold and a hold only as that window; a dropout is a loss; a drive part's
    loss lasts (its flag is never restored)."""
    from lgcf.safety.faults import Combine, FaultKind, Target, Window

    def effect(*args):
        return None

    for window, combine, target in ((Window.HOLD, Combine.OFFSET, Target.VISION),
                                    (Window.SPAN, Combine.HOLD, Target.VISION),
                                    (Window.DROPOUT, Combine.FACTOR, Target.TELEMETRY),
                                    (Window.SPAN, Combine.LOSS, Target.MOTOR)):
        with pytest.raises(ValueError, match="fault kind odd"):
            FaultKind("odd", ("start_s", "duration_s"), target, window, combine, effect, "-")
    assert FaultKind("odd", ("start_s", "duration_s"), Target.VISION, Window.DROPOUT, Combine.LOSS, effect, "-")
