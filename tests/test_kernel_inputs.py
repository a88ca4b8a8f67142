"""Every public entry point into compiled code checks its inputs before the call (src/lgcf/jit.py): wrong
shapes, NaN and empty arrays give a clear ValueError, or the documented (nan, -1) of an explicit law, never a
read past an array's end (a kernel reads its arrays unchecked)."""

import math

import numpy as np
import pytest

from lgcf.estimation.channels import telemetry_channels, vision_channels
from lgcf.estimation.fusion import SensorSamples, fuse
from lgcf.estimation.rover import estimate_at, estimate_vision, filter_frames
from lgcf.params import FacilityParams
from lgcf.position.registry import CONTROLLERS, make_controller
from lgcf.sensors.vision import VisionStream
from lgcf.sim.drive_run import run_drive

P = FacilityParams()
NAN = math.nan


@pytest.fixture(scope="module")
def controllers():
    return {name: make_controller(name, P, "crane") for name in sorted(CONTROLLERS)}


@pytest.mark.parametrize("reference", [np.array([]), np.zeros(2), np.zeros(4), np.zeros((3, 1)), np.zeros((1, 3)),
                                       "abc", None])
def test_a_reference_row_of_another_shape_is_refused_by_every_controller(controllers, reference):
    for c in controllers.values():
        with pytest.raises(ValueError, match="reference"):
            c.command(0.0, 0.0, reference)
        c.reset()


def test_a_non_finite_input_is_refused_or_takes_the_safe_law(controllers):
    """A guarded controller (an MPC: the safe law outside the feasible set) brakes at a non-finite measurement
    or reference and counts it; the others refuse it naming the input; a non-finite previous command is refused
    by all. Nothing returns NaN."""
    a, Ts = P.crane.accel_limit_mps2, P.position_loop.Ts
    for name, c in controllers.items():
        for args, field in (((NAN, 1.0, np.zeros(3)), "position_m"), ((-math.inf, 1.0, np.zeros(3)), "position_m"),
                            ((0.0, 1.0, np.array([NAN, 0.0, 0.0])), "reference"),
                            ((0.0, 1.0, np.array([math.inf, 0.0, 0.0])), "reference")):
            c.reset()
            if c.takes_non_finite:
                assert c.command(*args) == pytest.approx(1.0 - a * Ts), name
                assert c.outside_feasible() == (1, 0), name
            else:
                with pytest.raises(ValueError, match=field):
                    c.command(*args)
        for speed in (NAN, math.inf, "x"):
            with pytest.raises(ValueError, match="speed_prev_mps"):
                c.command(0.0, speed, np.zeros(3))
        c.reset()
        assert math.isfinite(c.step(0.0, 0.0, 0.01)), name


def test_the_empc_preview_step_with_an_empty_reference_is_refused():
    c = make_controller("empc-preview", P, "crane")
    with pytest.raises(ValueError, match=r"reference: shape \(0,\), must be \(3,\)"):
        c.command(0.0, 0.0, np.array([]))


def test_an_explicit_law_refuses_a_bad_tolerance_and_answers_nan_outside():
    law = make_controller("empc", P, "crane").law
    theta = np.zeros(law.n_theta)
    u, r = law.evaluate(theta)
    assert r >= 0 and math.isfinite(u)
    for tol in (NAN, math.inf, -1e-9, "x"):
        with pytest.raises(ValueError, match="tol"):
            law.evaluate(theta, tol=tol)
        with pytest.raises(ValueError, match="tol"):
            law.evaluate_many(theta[None], tol=tol)
    for bad in (np.array([]), np.zeros(law.n_theta + 1), np.zeros((1, law.n_theta))):
        with pytest.raises(ValueError, match="theta has shape"):
            law.evaluate(bad)
    assert (math.isnan(law.evaluate([NAN] + [0.0] * (law.n_theta - 1))[0]),
            law.evaluate([math.inf] * law.n_theta)[1]) == (True, -1)
    u, r = law.evaluate_many(np.zeros((0, law.n_theta)))
    assert u.shape == r.shape == (0,)
    u, r = law.evaluate_many(np.array([theta, np.full(law.n_theta, NAN)]))
    assert r[0] >= 0 and (math.isnan(u[1]), r[1]) == (True, -1)
    for bad in (theta, np.zeros((2, law.n_theta + 1)), np.zeros((1, 1, law.n_theta))):
        with pytest.raises(ValueError, match="theta has shape"):
            law.evaluate_many(bad)


def vision(n: int = 40) -> VisionStream:
    t = np.arange(n) * P.sensors.vision_period_s
    return VisionStream(t, 0.1 * t, -0.1 * t, P.sensors.vision_period_s, P.sensors.vision_delay_samples)


def test_the_vision_estimator_checks_its_inputs():
    v = vision()
    t = np.arange(0.0, 1.5, P.position_loop.Ts)
    assert np.isfinite(estimate_vision(t, v, (0.0, 0.0), P).state).all()
    missed = VisionStream(v.t_s, np.where(np.arange(len(v.t_s)) % 5 == 2, NAN, v.x_m), v.y_m, v.period_s,
                          v.delay_samples)
    assert np.isfinite(estimate_vision(t, missed, (0.0, 0.0), P).state).all()  # NaN: a missed frame
    cases = [((np.array([]), v, (0.0, 0.0)), "t_s"), ((np.array([0.0, NAN]), v, (0.0, 0.0)), "t_s"),
             ((t, v, (0.0,)), "start_m"), ((t, v, (0.0, NAN)), "start_m"),
             ((t, VisionStream(v.t_s, v.x_m[:-1], v.y_m, v.period_s, v.delay_samples), (0.0, 0.0)), "vision.x_m"),
             ((t, VisionStream(v.t_s, v.x_m, np.full_like(v.y_m, math.inf), v.period_s, v.delay_samples),
               (0.0, 0.0)), "vision.y_m"),
             ((t, VisionStream(np.array([]), v.x_m[:0], v.y_m[:0], v.period_s, v.delay_samples), (0.0, 0.0)),
              "vision.t_s")]
    for args, field in cases:
        with pytest.raises(ValueError, match=field):
            estimate_vision(*args, P)
    for args, field in (((np.array([]), 0.05, 0.01, 0.0), "z_m"), ((v.x_m, NAN, 0.01, 0.0), "T"),
                        ((v.x_m, 0.0, 0.01, 0.0), "T"), ((v.x_m, 0.05, -1.0, 0.0), "noise_m"),
                        ((v.x_m, 0.05, 0.01, NAN), "p0_m"), ((v.x_m[:, None], 0.05, 0.01, 0.0), "z_m")):
        with pytest.raises(ValueError, match=field):
            filter_frames(*args, P.estimator)
    for args, field in (((t, v.t_s[:1], v.x_m[:1], 1), "frame_t_s"), ((t, v.t_s, v.x_m[:-3], 1), "z_m"),
                        ((t[:0], v.t_s, v.x_m, 1), "t_s")):
        with pytest.raises(ValueError, match=field):
            estimate_at(*args)


def sensors(n: int = 200):
    t = np.arange(n) * 0.01
    tel = SensorSamples("telemetry", telemetry_channels(P, 0.0),
                        tuple(((t, t + 0.02, np.zeros(n), np.full(n, NAN)), (t, t + 0.02, np.zeros(n), np.full(n, NAN)))
                              for _ in range(2)))
    m = 20
    tv = np.arange(m) * 0.05
    vis = SensorSamples("vision", vision_channels(P, 0.0),
                        tuple(((tv, tv + 0.05, np.zeros(m), np.full(m, NAN)),) for _ in range(2)), referee=True)
    return vis, tel


def test_the_fusion_checks_its_inputs():
    vis, tel = sensors()
    t = np.arange(0.0, 1.0, 0.01)
    cable = (0.0, math.inf)
    assert np.isfinite(fuse(t, (vis, tel), (0.0, 0.0), P, cable).state).all()
    t_s, arrival, z, raw = tel.samples[0][0]
    lost = arrival.copy()
    lost[::7] = math.inf  # lost packets
    ok = tel._replace(samples=(((t_s, lost, z, raw), tel.samples[0][1]), tel.samples[1]))
    assert np.isfinite(fuse(t, (vis, ok), (0.0, 0.0), P, cable).state).all()

    def with_part(part):
        return tel._replace(samples=((part, tel.samples[0][1]), tel.samples[1]))

    short_h = tel.channels[0]._replace(h=np.zeros(3))
    cases = [((t[:0], (vis, tel), (0.0, 0.0), cable), "t_ctrl"), ((t, (vis, tel), (0.0,), cable), "start_m"),
             ((t, (vis, tel), (0.0, 0.0), (NAN, 1.0)), "bow gain"),
             ((t, (vis, tel), (0.0, 0.0), (0.0, NAN)), "first mode"), ((t, (), (0.0, 0.0), cable), "sensors"),
             ((t, (vis, with_part((t_s[:-1], arrival, z, raw))), (0.0, 0.0), cable), "arrival times"),
             ((t, (vis, with_part((np.r_[t_s[:-1], NAN], arrival, z, raw))), (0.0, 0.0), cable), "sampling times"),
             ((t, (vis, with_part((t_s, np.r_[arrival[:-1], NAN], z, raw))), (0.0, 0.0), cable), "arrival times"),
             ((t, (vis, with_part((t_s, arrival, z[:-1], raw))), (0.0, 0.0), cable), "values"),
             ((t, (vis, with_part((t_s[:0], arrival[:0], z[:0], raw[:0]))), (0.0, 0.0), cable), "sampling times"),
             ((t, (vis, with_part((t_s, arrival, z))), (0.0, 0.0), cable), "must be"),
             ((t, (vis, tel._replace(samples=tel.samples[:1])), (0.0, 0.0), cable), "per axis"),
             ((t, (vis, tel._replace(channels=(short_h, tel.channels[1]))), (0.0, 0.0), cable), "h")]
    for args, field in cases:
        with pytest.raises(ValueError, match=field):
            fuse(*args, P) if len(args) == 3 else fuse(args[0], args[1], args[2], P, args[3])


@pytest.mark.parametrize(("command", "fragment"), [
    (np.zeros((0, 2)), r"speed command: shape \(0, 2\)"), (np.array([[NAN, 0.0]]), "speed command: entry"),
    (np.array([[0.0, math.inf]]), "speed command: entry"), (np.zeros((3, 2, 2)), "speed command: shape"),
    ("fast", "speed command: must be an array"), (np.zeros((3, 5)), "5 columns")])
def test_a_drive_run_checks_its_command(command, fragment):
    with pytest.raises(ValueError, match=fragment):
        run_drive(P, command)
    with pytest.raises(ValueError, match="load_torque_nm"):
        run_drive(P, np.zeros((2, 2)), load_torque_nm=NAN)
