"""Full-fidelity closed loop: compiled and Python drivers agree bit for bit, limits hold, seeds reproduce."""

import numpy as np
import pytest

from lgcf.params import FacilityParams, with_values
from lgcf.paths import DesiredPath
from lgcf.position.registry import make_controller
from lgcf.sim.api import reference, simulate
from lgcf.sim.closed_loop import run_closed_loop


def short_path(duration=4.0):
    """Rover accelerating at 1 m/s^2 in X and Y from (-38, -8) for 2 s, then cruising."""
    t = np.arange(0, duration, 1e-3)
    a = np.where(t < 2.0, 1.0, 0.0)
    v = np.minimum(t, 2.0)
    p = np.where(t < 2.0, 0.5 * t**2, 2.0 + 2.0 * (t - 2.0))
    return DesiredPath("short", t, p - 38.0, p - 8.0, v, v, a, a)


class PythonOnly:
    """Wraps a controller, hiding its compiled form so that the Python driver runs it."""

    def __init__(self, inner):
        self.inner = inner
        self.preview = inner.preview

    def reset(self):
        self.inner.reset()

    def step(self, *args):
        return self.inner.step(*args)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["pi", "lqi"])
def test_compiled_and_python_drivers_agree(name):
    p = FacilityParams()
    t, rover, _, ref, _ = reference(short_path(), p, 3)
    compiled = run_closed_loop(p, {a: make_controller(name, p, a) for a in ("crane", "trolley")}, ref, rover[0], 3)
    python = run_closed_loop(p, {a: PythonOnly(make_controller(name, p, a)) for a in ("crane", "trolley")},
                             ref, rover[0], 3)
    for key in ("pos", "speed", "cmd", "current"):
        assert np.array_equal(compiled[key], python[key])


def test_drive_fidelity_run_respects_limits_and_reproduces():
    a = simulate(short_path(), "lqi", "drive", seed=1)
    b = simulate(short_path(), "lqi", "drive", seed=1)
    c = simulate(short_path(), "lqi", "drive", seed=2)
    assert a.metrics == b.metrics and np.array_equal(a.signals["error_m"], b.signals["error_m"])
    assert not np.array_equal(a.signals["error_m"], c.signals["error_m"])
    m = a.metrics
    assert m["constraint_violations"] == 0 and m["eq7_violations"] == 0
    p = FacilityParams()
    assert m["peak_motor_current_a"] <= p.crane.motor.current_limit_a
    assert m["peak_motor_voltage_v"] <= p.crane.motor.voltage_limit_v * (1 + 1e-9)
    # the axes really move through the drives: speed follows the command within the speed loop's lag
    s = a.signals
    late = s["t_s"] > 3.0
    assert np.max(np.abs(s["crane_speed_mps"][late] - s["crane_speed_cmd_mps"][late])) < 0.1
    assert s["crane_position_m"][-1] - s["crane_position_m"][0] > 5.0


def test_drive_and_kinematic_fidelity_track_alike():
    """The inner loops add lag, not a different behaviour. Kinematic fidelity is an ideal speed loop; a speed
    loop of bandwidth alpha_s (first order) leaves the axis v / alpha_s behind it at speed v, the integral of its
    speed lag, and the position loop only shrinks that: each axis stays within its peak speed / alpha_s
    (~3 cm here) of the kinematic run, and the max error within the hypot of those lags."""
    kin = simulate(short_path(), "pi", "kinematic", seed=0)
    drv = simulate(short_path(), "pi", "drive", seed=0)
    alpha_s = FacilityParams().drive.speed_bandwidth_radps
    lags = []
    for axis in ("crane", "trolley"):
        lag = np.max(np.abs(drv.signals[f"{axis}_speed_mps"])) / alpha_s
        gap = np.max(np.abs(drv.signals[f"{axis}_position_m"] - kin.signals[f"{axis}_position_m"]))
        assert 0 < gap < lag, axis
        lags.append(lag)
    assert abs(drv.metrics["max_error_m"] - kin.metrics["max_error_m"]) < np.hypot(*lags)


def test_explicit_law_in_the_compiled_loop_equals_online_mpc():
    """Issue 5: explicit MPC (compiled, inside the loop) and online MPC (daqp, Python driver) give the same
    closed-loop trajectories at full fidelity."""
    a = simulate(short_path(), "empc", "drive", seed=4)
    b = simulate(short_path(), "mpc", "drive", seed=4)
    for key in ("crane_position_m", "trolley_position_m", "crane_speed_mps", "trolley_speed_cmd_mps"):
        assert np.max(np.abs(a.signals[key] - b.signals[key])) < 1e-9
    assert a.metrics["constraint_violations"] == 0


def test_compiled_explicit_step_equals_its_twin():
    from lgcf.position.registry import make_controller
    from lgcf.sim.closed_loop import _compiled_form, position_step

    p = FacilityParams()
    rng = np.random.default_rng(1)
    for name in ("empc", "empc-preview"):
        kind, cp, cs, law = _compiled_form(make_controller(name, p, "trolley"))
        cs_py = cs.copy()
        for x, v, r, vr, ar in zip(rng.uniform(-10, 10, 300), rng.uniform(-3.5, 3.5, 300), rng.uniform(-10, 10, 300),
                                   rng.uniform(-3, 3, 300), rng.uniform(-2, 2, 300), strict=True):
            ref = np.array([r, vr, ar])
            assert position_step(kind, cp, cs, law, x, v, ref) == position_step.py_func(kind, cp, cs_py, law, x, v, ref)
            assert np.array_equal(cs, cs_py)


def test_command_band_keeps_the_command_near_a_saturated_drive():
    """The paper's explicit MPC asks the trolley for 2.608 m/s^2, which its drives (1.32 m/s^2 at the Eq. 7
    current limit) cannot give: without the band the command runs several tenths of a m/s away from the
    axis speed, with it the command stays within the band (plus the filter's lag)."""
    gap = {}
    for band in (0.1, 0.0):
        p = with_values(FacilityParams(), {"position_loop.command_band_mps": band})
        s = simulate(3, "empc", "drive", p, 0).signals
        gap[band] = np.max(np.abs(s["trolley_speed_cmd_mps"] - s["trolley_speed_mps"]))
    assert gap[0.1] < 0.11
    assert gap[0.0] > 0.2
