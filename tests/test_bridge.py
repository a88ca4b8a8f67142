"""The planar crane bridge (lgcf.plant.bridge, docs/skew.md) against references written out here: the static
wheel-load split, the kinematic skew of a wheel-diameter mismatch, the cross-coupling's steady skew in
closed form, an energy balance, the flange contact's onset, per-wheel adhesion, the schemes' wiring, the
disturbance observer under a load-torque step, and the compiled engine equal to the Python driver."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from lgcf import layout as ly
from lgcf.drive.tick import observed_load_current
from lgcf.events import EventKind, read_events
from lgcf.params.derived import adhesion_coefficient
from lgcf.params.schema import FacilityParams, with_values
from lgcf.plant import bridge as br
from lgcf.sensors.axis import noise_width
from lgcf.sim import drive_arrays as da
from lgcf.sim import drive_kernel as dk

QUIET = {"sensors.encoder_speed_noise_radps": 0.0, "sensors.current_noise_a": 0.0,
         "sensors.encoder_angle_noise_rad": 0.0, "sensors.scale_noise_m": 0.0}


def planar(sync="cross-coupled", **values):
    return with_values(FacilityParams(), {"bridge.model": "planar", "bridge.sync": sync, **QUIET, **values})


def run(d, n, v_cmd, log_every=None):
    """``n`` ticks of ``d`` at the per-axis speed commands ``v_cmd`` (one per kernel axis); axis-state log."""
    log_every = log_every or n
    rows = n // log_every
    logs = tuple(np.zeros((rows, a.shape[0], a.shape[1])) for a in (d.motor_state, d.motor_diag, d.axis_state,
                                                                     d.axis_diag))
    cmd = np.tile(np.asarray(v_cmd, float), (n, 1))
    dk.drive_chunk(*d.kernel_args(), cmd, np.random.default_rng(1), logs, log_every)
    return logs[2]


def test_static_wheel_loads_follow_the_lever_rule():
    """At rest with the trolley at y, each crane wheel carries (m_b g / 2 + lever share (m_t g + F_c)) / 2 and
    its adhesion limit is mu_j(0) times its own load; the loads sum to the whole weight plus the cable."""
    p = planar()
    y = 6.0
    d = da.build_drive(p, position0_m=(0.0, y))
    run(d, 10, (0.0, 0.0, 0.0))
    g, m_t, f_c = p.gravity_mps2, p.trolley.mass_kg, p.cable_force_n
    m_b = p.crane.mass_kg - m_t
    span = 2 * p.trolley.travel_m + p.bridge.span_clearance_m
    share_right = (y + span / 2) / span
    expected_rail = [m_b * g / 2 + (1 - share_right) * (m_t * g + f_c), m_b * g / 2 + share_right * (m_t * g + f_c)]
    crane = d.wheels[:4]
    for w in range(4):
        assert crane[w, br.WH_NORMAL] == pytest.approx(expected_rail[int(crane[w, br.WH_RAIL])] / 2, rel=1e-9)
        v = d.sides[int(crane[w, br.WH_SIDE]), br.SD_SPEED]
        assert crane[w, br.WH_F_ADH] == pytest.approx(adhesion_coefficient(v) * crane[w, br.WH_NORMAL], rel=1e-9)
    assert crane[:, br.WH_NORMAL].sum() == pytest.approx(p.crane.mass_kg * g + f_c, rel=1e-12)
    assert d.wheels[4:, br.WH_NORMAL] == pytest.approx([(m_t * g + f_c) / 2] * 2, rel=1e-12)


def test_independent_loops_skew_at_the_diameter_ratio():
    """Each end truck's speed loop holds its motors at k_nom v, so a truck on wheels of radius r runs at v r /
    r_nom: the skew grows at v (r_left - r_right) / r_nom."""
    p = planar("independent")
    v = 2.0
    d = da.build_drive(p, axes=("crane",), speed0_mps=v)
    run(d, 5000, (v, v))
    e0 = d.sides[0, br.SD_POS] - d.sides[1, br.SD_POS]
    run(d, 20000, (v, v))
    rate = (d.sides[0, br.SD_POS] - d.sides[1, br.SD_POS] - e0) / 2.0
    offsets = p.bridge.crane_wheel_diameter_offsets_m
    r = p.crane.wheel_radius_m
    expected = v * ((r + offsets[0] / 2) - (r + offsets[2] / 2)) / r
    assert rate == pytest.approx(expected, rel=0.01)


def test_cross_coupling_steady_skew_in_closed_form():
    """Speed-reference coupling alone (no integral, no current-level term): the trucks run equally fast when
    (v - dv/2) / k_l = (v + dv/2) / k_r, dv = 2 v (k_r - k_l) / (k_r + k_l), so the skew settles at dv / kp;
    with the integral it goes to zero."""
    v = 2.0
    base = {"bridge.skew_integral_ratio": 0.0, "bridge.skew_current_gain_a_per_m": 0.0,
            "bridge.skew_current_damping_as_per_m": 0.0}
    d = da.build_drive(planar(**base), axes=("crane",), speed0_mps=v)
    run(d, 30000, (v, v))
    k_l, k_r = d.wheels[0, br.WH_K], d.wheels[2, br.WH_K]
    dv = 2 * v * (k_r - k_l) / (k_r + k_l)
    skew = d.sides[0, br.SD_POS] - d.sides[1, br.SD_POS]
    assert skew == pytest.approx(dv / FacilityParams().bridge.skew_gain_per_s, rel=0.02)
    d = da.build_drive(planar(), axes=("crane",), speed0_mps=v)
    run(d, 30000, (v, v))
    assert abs(d.sides[0, br.SD_POS] - d.sides[1, br.SD_POS]) < 0.05 * abs(skew)


def test_energy_balance_of_the_wheels_and_the_bridge():
    """Shaft work in = kinetic energy (bridge in both coordinates with its mass matrix, trolley, rotors) +
    rolling resistance + damping + flange work, over an off-centre acceleration from rest."""
    p = planar("independent")
    d = da.build_drive(p, position0_m=(0.0, 7.0))
    args = d.kernel_args()
    h = p.sensors.drive_period_s
    wh, sd = d.wheels, d.sides
    work_in = losses = 0.0
    zeros = np.zeros((1, noise_width(d.n_motors, 3)))

    def kinetic():
        eta = br.trolley_fraction(sd[2, br.SD_POS], br.rail_span_m(p))
        m00, m01, m11 = br.bridge_mass_matrix(eta, d.bridge)
        v0, v1 = sd[0, br.SD_SPEED], sd[1, br.SD_SPEED]
        bridge = 0.5 * (m00 * v0 * v0 + 2 * m01 * v0 * v1 + m11 * v1 * v1)
        return bridge + 0.5 * p.trolley.mass_kg * sd[2, br.SD_SPEED] ** 2 + 0.5 * np.sum(wh[:, br.WH_J]
                                                                                       * wh[:, br.WH_OMEGA] ** 2)

    e0 = kinetic()
    for k in range(8000):
        omega0, v0 = wh[:, br.WH_OMEGA].copy(), sd[wh[:, br.WH_SIDE].astype(int), br.SD_SPEED].copy()
        dk.run_ticks(*args, np.array([[min(2.0, 1e-3 * k)] * 2 + [0.5]]), zeros)
        omega1, v1 = wh[:, br.WH_OMEGA], sd[wh[:, br.WH_SIDE].astype(int), br.SD_SPEED]
        work_in += np.sum(wh[:, br.WH_TORQUE] * 0.5 * (omega0 + omega1)) * h
        losses += np.sum(wh[:, br.WH_F_ROLL] * 0.5 * (v0 + v1) + wh[:, br.WH_B] * omega0 * 0.5 * (omega0 + omega1)) * h
    gained = kinetic() - e0
    assert gained > 5e3
    assert work_in == pytest.approx(gained + losses - d.bridge_state[br.BS_FLANGE_WORK_J], rel=2e-3)


def test_flange_contact_starts_at_the_clearance_and_holds_the_skew():
    """Torque following with a large diameter mismatch drives the skew into the guide flanges: no contact
    below e_c = 2 c L / b, contact beyond, the skew held a few mm past e_c, the flanges' work dissipative."""
    p = planar("master-slave", **{"bridge.crane_wheel_diameter_offsets_m": (4e-3, 4e-3, -4e-3, -4e-3)})
    assert (p.bridge.flange_clearance_m, br.rail_span_m(p), p.bridge.wheelbase_m) == pytest.approx((0.01, 22.0, 4.0))
    e_c = 2 * 0.01 * 22.0 / 4.0  # 2 c L / b
    d = da.build_drive(p, axes=("crane",), speed0_mps=3.0)
    log = run(d, 60000, (3.0, 3.0), log_every=100)
    skew = log[:, 0, ly.AS_POS] - log[:, 1, ly.AS_POS]
    assert d.bridge_state[br.BS_CONTACTS] >= 1
    assert np.max(np.abs(skew)) > e_c
    assert np.max(np.abs(skew)) < e_c + 0.01
    assert d.bridge_state[br.BS_FLANGE_WORK_J] < 0.0


def test_low_adhesion_patch_makes_only_its_rail_slip():
    """A patch of very low adhesion on the left rail (independent loops, so that no coupling moves torque to
    the right truck): the left wheels slip on it, the right ones do not, and no wheel's traction exceeds
    its own Eq. 8 limit."""
    p = planar("independent", **{"bridge.patch_rail": "left", "bridge.patch_from_m": -100.0, "bridge.patch_to_m": 100.0,
                  "bridge.patch_adhesion_scale": 0.05})
    d = da.build_drive(p, axes=("crane",))
    args = d.kernel_args()
    zeros = np.zeros((1, noise_width(4, 2)))
    worst = 0.0
    for k in range(4000):
        dk.run_ticks(*args, np.array([[min(3.0, 1e-4 * k)] * 2]), zeros)
        worst = max(worst, np.max(np.abs(d.wheels[:, br.WH_FORCE]) - d.wheels[:, br.WH_F_ADH]))
    slip = d.wheels[:, br.WH_SLIP_TIME_S]
    assert slip[0] > 0 and slip[1] > 0 and slip[2] == 0 and slip[3] == 0
    assert worst <= 1e-6


def test_master_slave_right_truck_takes_the_left_current_reference():
    d = da.build_drive(planar("master-slave"), axes=("crane",), speed0_mps=1.0)
    run(d, 300, (1.01, 1.01))
    assert d.axis_diag[1, ly.AD_IQ_REF] == d.axis_diag[0, ly.AD_IQ_REF]
    d = da.build_drive(planar("independent"), axes=("crane",), speed0_mps=1.0)
    run(d, 300, (1.01, 1.01))
    assert d.axis_diag[1, ly.AD_IQ_REF] != d.axis_diag[0, ly.AD_IQ_REF]


def test_disturbance_observer_cuts_the_load_step_speed_error_threefold():
    """A 30 N m load step on every crane shaft (24 % of rated) at 2 m/s, noise on: the peak speed error with
    the observer is at most a third of the PI's alone."""
    peaks = []
    for observer in (0, 1):
        p = with_values(FacilityParams(), {"drive.disturbance_observer": observer})
        d = da.build_drive(p, axes=("crane",), speed0_mps=2.0)
        rng = np.random.default_rng(3)
        logs = tuple(np.zeros((5000, a.shape[0], a.shape[1])) for a in (d.motor_state, d.motor_diag, d.axis_state,
                                                                        d.axis_diag))
        dk.drive_chunk(*d.kernel_args(), np.full((3000, 1), 2.0), rng, logs, 1)
        d.axis_input[0, ly.AI_LOAD_TORQUE] += 4 * 30.0
        dk.drive_chunk(*d.kernel_args(), np.full((5000, 1), 2.0), rng, logs, 1)
        peaks.append(np.max(np.abs(2.0 - logs[2][:, 0, ly.AS_SPEED])))
    assert peaks[0] > 3.0 * peaks[1]


def test_observer_estimates_a_constant_load_torque():
    """Steady state under a constant extra load: the observer's estimate (less the nominal friction the
    feed-forward supplies) equals the load torque the test applies."""
    load = 4 * 20.0
    p = with_values(FacilityParams(), {"drive.disturbance_observer": 1, **QUIET})
    d = da.build_drive(p, axes=("crane",), speed0_mps=1.0)
    d.axis_input[0, ly.AI_LOAD_TORQUE] = load
    run(d, 20000, (1.0,))
    current = observed_load_current(0, d.axis_nominal[0, ly.AP_K] * 1.0, 4, d.axis_state, d.motor_nominal,
                                       d.axis_nominal, d.config)
    assert 4 * current * d.motor_nominal[0, ly.MP_KT] == pytest.approx(load, rel=0.02)


def test_drive_summary_of_the_planar_bridge_reads_its_own_kernel_axes():
    """A drive-only run with the planar bridge: each axis's summary is the mean over its own kernel axes (the
    crane's two end trucks; the trolley's one, the third row) of the plant's side speeds and wheel shaft
    speeds, and the speeds have reached the commands."""
    from lgcf.sim.drive_run import ramp_profile, run_drive

    p = planar()
    t = np.arange(30000) * p.sensors.drive_period_s
    commands = {"crane": 2.0, "trolley": 1.0}
    cmd = np.column_stack([ramp_profile(t, v, 1.0) for v in commands.values()])
    r = run_drive(p, cmd, axes=tuple(commands), log_every=100)
    for axis, v_cmd in commands.items():
        s = r.summary(axis, window_s=0.5 * (r.t_s[-1] - r.t_s[-2]))  # the last log row: the final state
        sides = r.arrays.groups_of(axis)
        rows = list(r.arrays.motors_of(axis))
        assert s["final_speed_mps"] == pytest.approx(np.mean(r.arrays.sides[sides, br.SD_SPEED]), rel=1e-12)
        assert s["final_speed_radps"] == pytest.approx(np.mean(r.arrays.wheels[rows, br.WH_OMEGA]), rel=1e-12)
        assert s["final_speed_mps"] == pytest.approx(v_cmd, rel=0.01) and s["speed_command_mps"] == v_cmd


def test_planar_closed_loop_compiled_equals_python_driver():
    from lgcf.paths import load_path
    from lgcf.sim.api import prepare_run
    from lgcf.sim.closed_loop import run_closed_loop

    p = with_values(FacilityParams(), {"bridge.model": "planar"})
    run = prepare_run(load_path("3", seed=2, params=p), p, "pi", 2)
    outs = [run_closed_loop(p, run.unit, run.packets, 800, run.x0_m, 2, compiled=compiled) for compiled in (True, False)]
    for key in ("pos", "speed", "cmd", "current", "skew_m", "skew_measured_m"):
        assert np.array_equal(outs[0][key], outs[1][key]), key
    assert outs[0]["bridge"] == outs[1]["bridge"]
    # the skew the two scales measure is the true skew within their noise (each sigma, both independent)
    sigma = np.hypot(p.sensors.scale_noise_m, p.sensors.scale_noise_m)
    error = outs[0]["skew_measured_m"] - outs[0]["skew_m"]
    assert np.max(np.abs(error)) < 6 * sigma and 0.5 * sigma < np.std(error) < 2 * sigma


def test_skew_supervisor_warns_then_stops():
    """Independent loops on path 1 (the crane travels 25 m on wheels 0.5 mm apart): the measured skew passes
    the warning, then the stop limit; the run records both and stops."""
    from lgcf.sim.api import simulate

    p = with_values(FacilityParams(), {"bridge.model": "planar", "bridge.sync": "independent"})
    r = simulate(1, "pi", "drive", p, seed=0)
    events = read_events(r.metrics["events"])
    assert [e.kind for e in events[:3]] == [EventKind.SKEW_WARNING, EventKind.TRIP, EventKind.STANDSTILL]
    trip = events[1]
    assert trip.reason == "bridge skew beyond its limit"
    k = int(round(trip.t_s / p.position_loop.Ts))
    assert abs(r.signals["skew_measured_m"][k]) > p.supervisor.skew_stop_m
    assert np.all(np.abs(r.signals["skew_measured_m"][:k]) <= p.supervisor.skew_stop_m)
    assert math.isfinite(r.metrics["bridge"]["max_skew_m"])


def test_bridge_faults():
    """A lost scale stops the crane (the skew then rests on odometry) with the skew still small; a wheel 3 mm
    larger (beyond the tolerance) changes its k as r_g / (r_w + 1.5 mm) and the cross-coupled bridge stays
    within 5 mm; an adhesion drop on the left rail makes its wheels (only) slip, the skew stays short of
    the stop limit and of the flanges; bridge faults need the planar bridge."""
    from lgcf.errors import LgcfError
    from lgcf.safety.faults import parse_fault
    from lgcf.sim.api import simulate

    p = with_values(FacilityParams(), {"bridge.model": "planar"})
    r = simulate(3, "pi", "drive", p, seed=1, faults=(parse_fault("scale_loss:start_s=4,rail=right"),))
    trip = next(e for e in read_events(r.metrics["events"]) if e.kind is EventKind.TRIP)
    assert trip.reason == "a bridge scale lost" and trip.t_s == pytest.approx(4.0)
    assert r.metrics["bridge"]["max_skew_m"] < 0.005
    r = simulate(3, "pi", "drive", p, seed=1,
                 faults=(parse_fault("wheel_diameter:start_s=2,axis=crane,motor=2,offset_m=0.003"),))
    assert r.metrics["bridge"]["max_skew_m"] < 0.005
    r = simulate(3, "pi", "drive", p, seed=1,
                 faults=(parse_fault("adhesion_drop:start_s=5,duration_s=2,rail=left,fraction=0.9"),))
    assert r.metrics["bridge"]["flange_contacts"] == 0
    assert r.metrics["bridge"]["max_skew_m"] < p.supervisor.skew_stop_m
    slip = [w["slip_time_s"] for w in r.metrics["bridge"]["wheels"]]
    assert slip[0] > 0 and slip[1] > 0 and slip[2] == slip[3] == 0
    d = da.build_drive(p)
    from lgcf.sim.closed_loop import DriveFaultClock

    k0 = d.wheels[2, br.WH_K]
    DriveFaultClock(d, p, [parse_fault("wheel_diameter:start_s=2,axis=crane,motor=2,offset_m=0.003")]).advance(2.0)
    assert d.wheels[2, br.WH_K] == pytest.approx(p.crane.gear_ratio / (p.crane.gear_ratio / k0 + 0.0015), rel=1e-12)
    with pytest.raises(LgcfError, match="needs bridge.model = 'planar'"):
        simulate(3, "pi", "drive", FacilityParams(), seed=1, faults=(parse_fault("scale_loss:start_s=4,rail=left"),))


@pytest.mark.slow
def test_simulate_cli_sync_reports_the_skew(capsys, tmp_path):
    import json

    from lgcf.cli import main

    assert main(["simulate", "--path", "3", "--fidelity", "drive", "--sync", "master-slave", "--json",
                 "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["sync"] == "master-slave" and out["max_skew_m"] == out["bridge"]["max_skew_m"] > 0
    assert isinstance(out["flange_contacts"], int) and len(out["wheel_slip"]) == 6
    assert Path(out["files"]["skew_figure"]).stat().st_size > 0
    assert main(["simulate", "--path", "3", "--fidelity", "drive", "--json", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["max_skew_m"] is None and "bridge" not in out and "skew_figure" not in out["files"]
    assert main(["simulate", "--path", "3", "--sync", "independent", "--out", str(tmp_path)]) != 0
    assert "needs fidelity = 'drive'" in capsys.readouterr().err
