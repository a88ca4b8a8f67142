"""Cable-angle sensor, telemetry and the fusion estimator: the cable's bow against its closed form, seeding,
the delay-aware filter against a batch Gaussian conditioning on the samples arrived, the isolation of a
disagreeing sensor, and the inputs' errors."""

import math

import numpy as np
import pytest

from lgcf.cli import main
from lgcf.estimation.channels import angle_channels, telemetry_channels, vision_channels
from lgcf.estimation.fusion import fusion_kernel, model_arrays
from lgcf.events import EventKind
from lgcf.params import FacilityParams, with_values
from lgcf.paths import DesiredPath, load_path
from lgcf.safety.faults import FAULT_KINDS, parse_fault
from lgcf.sensors.cable_angle import measure_angle
from lgcf.sensors.telemetry import measure_telemetry
from lgcf.sim.api import prepare_run, references, simulate
from lgcf.studies.fault_study import SENSOR_STUDY

FULL = ("vision", "cable-angle", "telemetry")


def constant_accel_path(a_mps2: float, duration_s: float) -> DesiredPath:
    t = np.arange(0.0, duration_s + 1e-9, 0.001)
    zero = np.zeros_like(t)
    return DesiredPath("const", t, a_mps2 * t**2 / 2, zero, a_mps2 * t, zero, np.full_like(t, a_mps2), zero)


def test_cable_bow_matches_its_closed_form():
    """Noise-free sensor under a constant acceleration: the departure settles at mu a L / (2 T), T = 5/6 m g,
    and rings at the first mode's damped frequency (pi / L) sqrt(T / mu) sqrt(1 - zeta^2)."""
    p = with_values(FacilityParams(), {"cable_angle.noise_rad": 0.0, "cable_angle.bias_rad": 0.0,
                                       "cable_angle.bias_walk_rad_rts": 0.0, "cable_angle.quantisation_rad": 0.0})
    a, mu, L, m, zeta = 1.3, 0.4, 10.0, 700.0, 0.02
    tension = 5 / 6 * m * 9.81
    s = measure_angle(constant_accel_path(a, 12.0), p, 0)
    dep = s.departure_rad[:, 0]
    static = mu * a * L / (2 * tension)
    assert abs(dep[-1] - static) < 0.02 * static
    assert np.all(s.departure_rad[:, 1] == 0)
    crossings = s.t_s[1:][np.diff(np.sign(dep - static)) != 0]
    period = np.mean(np.diff(crossings[:20])) * 2
    omega_d = math.pi / L * math.sqrt(tension / mu) * math.sqrt(1 - zeta**2)
    assert period == pytest.approx(2 * math.pi / omega_d, rel=0.01)


def test_sensors_are_seeded_and_independent():
    p = FacilityParams()
    path = load_path("3", seed=1, params=p)
    a, b = measure_angle(path, p, 1), measure_angle(path, p, 1)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a.departure_rad, measure_angle(path, p, 2).departure_rad)
    tl = measure_telemetry(path, p, 1)
    assert np.array_equal(tl.accel_mps2, measure_telemetry(path, p, 1).accel_mps2)
    latency = (tl.arrival_s - tl.t_s)[np.isfinite(tl.arrival_s)]
    assert latency.min() >= p.telemetry.latency_min_s and latency.max() <= p.telemetry.latency_max_s
    assert 0.005 < np.mean(~np.isfinite(tl.arrival_s)) < 0.04  # loss_prob 0.02 over ~3800 packets


def ca_transition(dt: float, q: float, qb) -> tuple[np.ndarray, np.ndarray]:
    """(F, Q) of [p, v, a, b_angle, b_accel, b_speed] over dt: constant acceleration with white jerk of PSD q,
    biases as random walks (written out from the module docstring, not from the kernel)."""
    F = np.eye(6)
    F[0, 1], F[0, 2], F[1, 2] = dt, dt * dt / 2, dt
    Q = np.zeros((6, 6))
    Q[:3, :3] = q * np.array([[dt**5 / 20, dt**4 / 8, dt**3 / 6], [dt**4 / 8, dt**3 / 3, dt**2 / 2],
                              [dt**3 / 6, dt**2 / 2, dt]])
    Q[3:, 3:] = np.diag(np.asarray(qb) * dt)
    return F, Q


def batch_posterior(tk, mt, ch, z, H, R, s0, P0, q, qb):
    """Mean and covariance of [p, v, a] at tk given the samples (times mt, channels ch, values z), by
    conditioning the joint Gaussian of the states at every sample time and of the samples."""
    times = np.unique(np.concatenate([[0.0], mt, [tk]]))
    n = len(times)
    # each state x_i = A_i [x_0, w_0, ..., w_{n-2}]: its linear map, built forward
    dim = 6 * n
    maps = [np.zeros((6, dim))]
    maps[0][:, :6] = np.eye(6)
    cov = np.zeros((dim, dim))
    cov[:6, :6] = P0
    for i in range(1, n):
        F, Q = ca_transition(times[i] - times[i - 1], q, qb)
        A = F @ maps[-1]
        A[:, 6 * i:6 * i + 6] += np.eye(6)
        cov[6 * i:6 * i + 6, 6 * i:6 * i + 6] = Q
        maps.append(A)
    mean0 = np.zeros(dim)
    mean0[:6] = s0
    Hz = np.array([H[c][:6] @ maps[int(np.searchsorted(times, t))] for t, c in zip(mt, ch, strict=True)])
    Czz = Hz @ cov @ Hz.T + np.diag(R[ch])
    Ax = maps[-1][:3]
    Cxz = Ax @ cov @ Hz.T
    gain = np.linalg.solve(Czz, Cxz.T).T
    mean = Ax @ mean0 + gain @ (z - Hz @ mean0)
    return mean, Ax @ cov @ Ax.T - gain @ Cxz.T


def test_delay_aware_filter_equals_batch_conditioning_on_the_arrived_samples():
    """Vision one frame late, the angle 2 ms late, telemetry with jittered latency and losses, one packet
    beyond max_age: at each control instant the filter equals the batch posterior given exactly the samples
    that have arrived by then (and were not too old), out-of-sequence arrivals included."""
    p = with_values(FacilityParams(), {"rover.cable_mass_kgpm": 0.0})
    rng = np.random.default_rng(7)
    parts = []
    tv = np.arange(0, 0.3, 0.05)
    parts.append((tv, tv + 0.05, 0))
    ta = np.arange(0, 0.3, 0.002)
    parts.append((ta, ta + 0.002, 1))
    tt = np.arange(0, 0.3, 0.01)
    lat = rng.uniform(0.01, 0.03, len(tt))
    lat[5], lat[9] = np.inf, 0.08  # a lost packet, one too old
    parts += [(tt, tt + lat, 2), (tt, tt + lat, 3)]  # channels: vision, angle, telemetry accel and speed
    mt = np.concatenate([x[0] for x in parts])
    marr = np.concatenate([x[1] for x in parts])
    mch = np.concatenate([np.full(len(x[0]), x[2]) for x in parts]).astype(np.int64)
    order = np.argsort(mt, kind="stable")
    mt, marr, mch = mt[order], marr[order], mch[order]
    mz = rng.normal(0.0, 0.02, len(mt))
    channels = [c for model in (vision_channels, angle_channels, telemetry_channels) for c in model(p, 0.0)]
    H, R = np.array([c.h for c in channels]), np.array([c.variance for c in channels])
    P0, q, qb = model_arrays(p)
    P0 = P0 + np.diag([1e-6, 1e-6, 0, 0, 0, 0, 0, 0])  # a proper prior for the batch solution
    s0 = np.zeros(8)
    t_ctrl = np.arange(0, 0.3, 0.005)
    out, var, _, _, excluded, _, counts, _ = fusion_kernel(
        t_ctrl, mt, marr, mch, mz, np.full(len(mt), np.nan), H, R, np.array([0, 1, 2, 2]), np.array([False, True, False, False]),
        np.array([True, True, False]), np.ones(3, dtype=np.bool_), s0, P0, q, qb,
        np.array([1e3, 0.02]), 0.06, 1e6, np.full(4, 10**6, dtype=np.int64), 25, True,
        np.zeros(4), 512)
    assert np.all(np.isinf(excluded))
    assert counts[2, 2] == 2 and counts[2, 3] == 2  # the too-old and the lost packet, both channels
    for k in (3, 17, 30, 44, 59):
        tk = t_ctrl[k]
        use = (marr <= tk + 1e-9) & (marr - mt <= 0.06 + 1e-9) & (mt <= tk + 1e-9)
        mean, cov = batch_posterior(tk, mt[use], mch[use], mz[use], H, R, s0[:6], P0[:6, :6], q, qb)
        np.testing.assert_allclose(out[k], mean, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(var[k], np.diag(cov), rtol=1e-5, atol=1e-12)


@pytest.fixture(scope="module")
def path3():
    return load_path("3", seed=0, params=FacilityParams())


def exclusions(path, faults, sensors=FULL):
    run = prepare_run(path, FacilityParams(), "empc-preview", 0, sensors, faults)
    assert all(e.kind is EventKind.SENSOR_EXCLUDED for e in run.events)
    return run.rover_m, references(run)[0], [e.reason for e in run.events], [e.t_s for e in run.events]


def test_no_sensor_excluded_without_faults_and_centimetre_estimate(path3):
    rover, ref, reasons, _ = exclusions(path3, ())
    assert reasons == []
    assert np.abs(ref[:, :, 0] - rover).max() < 0.01


@pytest.mark.parametrize("fault, expect", [
    ("angle_stuck:start_s=10,duration_s=5", "cable-angle (crane): stuck reading"),
    ("angle_bias:start_s=10,angle_rad=0.01,axis=trolley", "cable-angle (trolley): rejected"),
    ("telemetry_bias:start_s=10,accel_mps2=0.3,axis=crane", "telemetry (crane): solution separation"),
])
def test_the_disagreeing_sensor_is_excluded(path3, fault, expect):
    rover, ref, reasons, times = exclusions(path3, (parse_fault(fault),))
    assert expect in reasons
    assert all(10.0 <= t < 11.5 for t in times)
    assert not any("vision" in r for r in reasons)
    assert np.abs(ref[:, :, 0] - rover).max() < 0.1  # degraded to the remaining sensors, no loss of the rover


def test_fused_closed_loop_tracks_to_centimetres():
    r = simulate(3, "empc-preview", "kinematic", seed=1, sensors=("telemetry", "vision", "cable-angle"))
    assert r.meta["sensors"] == list(FULL)
    assert r.metrics["max_error_m"] < 0.02
    assert r.metrics["constraint_violations"] == 0


@pytest.mark.parametrize("argv, config", [
    (["--sensors", "vision,radar"], None),
    (["--sensors", "vision,vision"], None),
    (["--sensors", "vision,telemetry", "--controller", "empc"], None),
    (["--fault", "angle_stuck:start_s=1,duration_s=1"], None),
    ([], "[telemetry]\nlatency_min_s = 0.02\nlatency_max_s = 0.01\n"),
    ([], "[cable_angle]\nnoise_rad = -1\n"),
    ([], "[fusion]\nstuck_samples = 1\n"),
])
def test_bad_sensor_input_is_one_line_and_status_2(tmp_path, capsys, argv, config):
    args = ["simulate", "--path", "3", "--controller", "empc-preview", "--out", str(tmp_path / "o"), *argv]
    if config:
        (tmp_path / "p.toml").write_text(config)
        args += ["--config", str(tmp_path / "p.toml")]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lgcf: error:")
    assert not (tmp_path / "o").exists()


def test_every_sensor_fault_kind_is_studied():
    assert {f.kind for f in SENSOR_STUDY} == {name for name, kind in FAULT_KINDS.items() if kind.target.sensor}
