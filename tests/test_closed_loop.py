"""Full-fidelity closed loop: compiled and Python drivers agree bit for bit, limits hold, seeds reproduce."""

import numpy as np
import pytest

from lgcf.controller.unit import ControllerUnit
from lgcf.events import EventKind
from lgcf.params import FacilityParams, with_values
from lgcf.paths import DesiredPath
from lgcf.position.feasibility import FS_REGION
from lgcf.position.registry import controllers_with, make_controller
from lgcf.sim.api import prepare_run, simulate
from lgcf.sim.closed_loop import run_closed_loop


def short_path(duration=4.0):
    """Rover accelerating at 1 m/s^2 in X and Y from (-38, -8) for 2 s, then cruising."""
    t = np.arange(0, duration, 1e-3)
    a = np.where(t < 2.0, 1.0, 0.0)
    v = np.minimum(t, 2.0)
    p = np.where(t < 2.0, 0.5 * t**2, 2.0 + 2.0 * (t - 2.0))
    return DesiredPath("short", t, p - 38.0, p - 8.0, v, v, a, a)


COMPILED = controllers_with(compiled_step=True)


def both_drivers(name, params, faults=(), seed=3):
    """The same run through the compiled engine and through the Python driver."""
    run = prepare_run(short_path(), params, name, seed)
    return [run_closed_loop(params, run.unit, run.packets, len(run.t_s), run.rover_m[0], seed, faults=faults,
                            compiled=compiled) for compiled in (True, False)]


def assert_command_limits(run, params):
    """Each axis's speed command within Eq. 17-18: |v(k) - v(k-1)| <= a_max Ts and |v(k)| <= v_max, and its
    position inside the travel."""
    Ts = params.position_loop.Ts
    for a, name in enumerate(("crane", "trolley")):
        ax, v = params.axis(name), run["cmd"][:, a]
        assert np.max(np.abs(np.diff(v))) <= ax.accel_limit_mps2 * Ts * (1 + 1e-9), name
        assert np.max(np.abs(v)) <= ax.speed_limit_mps * (1 + 1e-12), name
        assert np.max(np.abs(run["pos"][:, a])) < ax.travel_m, name


@pytest.mark.parametrize("name", COMPILED)
def test_compiled_and_python_drivers_agree_bit_for_bit(name):
    """Every controller with a step kernel: the compiled engine (kernel as a first-class function) and the
    Python driver (the controller's ``command``) give identical trajectories, events and counts, and the
    commands hold the limits of Eq. 17-18 while the axes follow the rover."""
    params = FacilityParams()
    compiled, python = both_drivers(name, params)
    for key in ("pos", "speed", "cmd", "current"):
        assert np.array_equal(compiled[key], python[key]), key
    assert compiled["events"] == python["events"]
    assert compiled["outside_feasible_steps"] == python["outside_feasible_steps"]
    assert_command_limits(compiled, params)
    assert np.ptp(compiled["pos"][:, 0]) > 1.0  # the axes moved


def test_drivers_agree_through_the_safe_law_and_a_fault():
    """A preview range of 2 cm puts the explicit law outside its feasible set often, and a motor failure
    changes the drives mid-run: both drivers still agree and count the same steps; the failed motor carries
    no current from the step after the fault on, the crane's other three do, and the commands hold Eq. 17-18."""
    from lgcf.safety.faults import Fault

    p = with_values(FacilityParams(), {"position_loop.trolley.preview.error_range_m": 0.02,
                                       "position_loop.crane.preview.error_range_m": 0.02})
    faults = (Fault("motor_failure", start_s=1.0, axis="crane", motor=1),)
    compiled, python = both_drivers("empc-preview", p, faults)
    for key in ("pos", "speed", "cmd", "current"):
        assert np.array_equal(compiled[key], python[key]), key
    assert compiled["events"] == python["events"]
    assert compiled["outside_feasible_steps"] == python["outside_feasible_steps"] > 0
    k = round(1.0 / p.position_loop.Ts)
    current = compiled["current"]  # |i| of each motor at each step start (A): crane 0-3, trolley 4-5
    assert np.all(current[1:k, 1] > 0) and np.all(current[k + 1:, 1] == 0)  # at rest at step 0
    assert np.all(current[k + 1:, [0, 2, 3]] > 0)
    assert_command_limits(compiled, p)


class Recorder:
    """Runs a controller through its Python ``command`` and records every input it was given."""

    def __init__(self, inner):
        self.inner, self.inputs = inner, []

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def compiled_form(self):
        return None

    def reset(self):
        self.inner.reset()
        self.inputs = []

    def command(self, position_m, speed_prev_mps, reference):
        self.inputs.append((float(position_m), float(speed_prev_mps), *map(float, reference)))
        return self.inner.command(position_m, speed_prev_mps, reference)


@pytest.mark.parametrize("fidelity", ["kinematic", "drive"])
def test_both_engines_count_the_steps_the_law_does_not_cover(fidelity):
    """Recount, from the inputs each engine gave the controller, the steps whose theta lies outside the
    explicit law's regions (the law evaluated on its own, not through the controller): both engines report
    exactly that count and the first such step as the event time."""
    from lgcf.position.preview import preview_theta
    from lgcf.sim.kinematic import run_kinematic

    p = with_values(FacilityParams(), {"position_loop.trolley.preview.error_range_m": 0.02,
                                       "position_loop.crane.preview.error_range_m": 0.02})
    prepared = prepare_run(short_path(), p, "empc-preview", 5)
    ctrl = {a: Recorder(make_controller("empc-preview", p, a)) for a in ("crane", "trolley")}
    start = prepared.rover_m[0]
    unit = ControllerUnit(p, ctrl, start, start, "vision")
    run = run_kinematic if fidelity == "kinematic" else run_closed_loop
    logs = run(p, unit, prepared.packets, len(prepared.t_s), start, 5)
    total = 0
    for axis, c in ctrl.items():
        ax = p.axis(axis)
        outside = [k for k, (x, v, r, vr, ar) in enumerate(c.inputs)
                   if c.law.evaluate(preview_theta(x, v, np.array([r, vr, ar]), ax.speed_limit_mps,
                                                   ax.accel_limit_mps2))[1] < 0]
        assert outside, axis
        total += len(outside)
        event = next(e for e in logs["events"] if e.axis == axis and e.kind is EventKind.LAW_OUTSIDE)
        assert event.steps == len(outside)
        assert event.t_s == pytest.approx(outside[0] * p.position_loop.Ts)
    assert logs["outside_feasible_steps"] == total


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
    """Explicit MPC (compiled, inside the loop) and online MPC (daqp, Python driver) give the same
    closed-loop trajectories at full fidelity."""
    a = simulate(short_path(), "empc", "drive", seed=4)
    b = simulate(short_path(), "mpc", "drive", seed=4)
    for key in ("crane_position_m", "trolley_position_m", "crane_speed_mps", "trolley_speed_cmd_mps"):
        assert np.max(np.abs(a.signals[key] - b.signals[key])) < 1e-9
    assert a.metrics["constraint_violations"] == 0


@pytest.mark.parametrize("explicit, online, tol_mps2", [("empc", "mpc", 1e-8), ("empc-preview", "mpc-preview", 1e-5)])
def test_explicit_step_equals_the_online_qp_step(explicit, online, tol_mps2):
    """At random parameters the explicit controller's step (its compiled kernel) gives the online QP's
    speed command, and both take the safe law at the same points outside the feasible set, where the
    command is the braking formula written out here."""
    p = FacilityParams()
    ax = p.trolley
    Ts = p.position_loop.Ts
    a, b = make_controller(explicit, p, "trolley"), make_controller(online, p, "trolley")
    rng = np.random.default_rng(1)
    n_outside = 0
    for x, v, r, vr, ar in zip(rng.uniform(-10, 10, 300), rng.uniform(-3.5, 3.5, 300),
                               rng.uniform(-10, 10, 300), rng.uniform(-3, 3, 300), rng.uniform(-2, 2, 300),
                               strict=True):
        r = x + 0.05 * (r / 10) if explicit == "empc-preview" else r
        va, vb = a.step(x, v, r, vr, ar), b.step(x, v, r, vr, ar)
        # first moves agree to the QP solutions' accuracy (the preview QP's stiff soft-constraint penalty
        # leaves daqp's first move ~1e-6 m/s^2 off the exact one)
        assert abs(va - vb) < tol_mps2 * Ts
        if a.state[FS_REGION] < 0:
            n_outside += 1
            assert va == v - min(max(v / Ts, -ax.accel_limit_mps2), ax.accel_limit_mps2) * Ts
    assert a.outside_feasible()[0] == b.outside_feasible()[0] == n_outside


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


def test_the_kinematic_engine_holds_the_command_within_its_band_of_the_axis_speed():
    """The position step is the same at both fidelities: with a slow speed loop (a 0.3 s lag) the kinematic
    engine's command stays within ``command_band_mps`` of the axis's speed at every step, as the drive
    engine's does of the measured speed; with the band off the command runs away from the axis."""
    from lgcf.sim.api import simulate

    gaps = {}
    for band in (0.05, 0.0):
        p = with_values(FacilityParams(), {"position_loop.speed_loop_tau_s": 0.3,
                                           "position_loop.command_band_mps": band})
        s = simulate(path="accel-step", controller="lqi", fidelity="kinematic", seed=1, params=p).signals
        gaps[band] = max(np.max(np.abs(s[f"{a}_speed_cmd_mps"] - s[f"{a}_speed_mps"])) for a in ("crane", "trolley"))
    assert gaps[0.05] <= 0.05 * (1 + 1e-12)
    assert gaps[0.0] > 5 * 0.05
