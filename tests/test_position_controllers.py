"""PI and LQI position controllers: gains against an independent Riccati solution, closed-loop behaviour."""

import numpy as np
import pytest

from lgcf.params import FacilityParams, LQIParams
from lgcf.position.lqi import LQIController, lqi_gain, lqi_model
from lgcf.position.pi import PIController
from lgcf.position.registry import make_controller

Ts = 0.005


def riccati_by_iteration(A, B, Q, R, iters=200000):
    """Independent reference: iterate the Riccati difference equation to its fixed point."""
    P = Q.copy()
    for _ in range(iters):
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P_next = Q + A.T @ P @ (A - B @ K)
        if np.max(np.abs(P_next - P)) <= 1e-10 * np.max(np.abs(P)):
            return K
        P = P_next
    raise AssertionError("Riccati iteration did not converge")


@pytest.mark.parametrize("q", [(40000.0, 1e-5, 1.0), (10000.0, 1e-5, 1.0)])
def test_lqi_gain_matches_riccati_iteration(q):
    A, B = lqi_model(Ts)
    K = lqi_gain(Ts, LQIParams(q=q))
    K_ref = riccati_by_iteration(A, B, np.diag(q), np.array([[0.1]]))
    assert np.allclose(K, K_ref, rtol=1e-6)
    assert np.all(np.abs(np.linalg.eigvals(A - B @ K)) < 1.0)


def test_lqi_model_is_eq33():
    A, B = lqi_model(Ts)
    # e(k+1) = e - Ts v(k-1) - Ts^2 u ; v(k) = v(k-1) + Ts u ; s(k+1) = s + e(k+1)
    e, v, s, u = 0.3, 1.2, -0.4, 0.9
    nxt = A @ np.array([e, v, s]) + B.ravel() * u
    e1 = e - Ts * v - Ts**2 * u
    assert np.allclose(nxt, [e1, v + Ts * u, s + e1])


def run_step(ctrl, axis, target, n=4000):
    x, v = 0.0, 0.0
    xs = []
    for _ in range(n):
        v = ctrl.step(x, v, target)
        x += v * Ts
        xs.append(x)
    return np.array(xs)


@pytest.mark.parametrize("name", ["pi", "lqi"])
def test_step_converges_without_steady_error(name):
    p = FacilityParams()
    for axis in ("crane", "trolley"):
        ctrl = make_controller(name, p, axis)
        xs = run_step(ctrl, p.axis(axis), 0.5, n=12000)
        assert abs(xs[-1] - 0.5) < 1e-4


def test_outputs_respect_speed_and_accel_limits():
    p = FacilityParams()
    for name in ("pi", "lqi"):
        for axis in ("crane", "trolley"):
            ax = p.axis(axis)
            ctrl = make_controller(name, p, axis)
            v_prev, x = 0.0, 0.0
            for k in range(3000):
                v = ctrl.step(x, v_prev, 30.0 if k < 2000 else -30.0)
                assert abs(v) <= ax.speed_limit_mps + 1e-12
                assert abs(v - v_prev) <= ax.accel_limit_mps2 * Ts * (1 + 1e-12)
                x += v * Ts
                v_prev = v


class WindingPI(PIController):
    """Reference without anti-windup: the integrator always integrates."""

    def command(self, position_m, speed_prev_mps, reference):
        integral = self.state[0] + (reference[0] - position_m) * self.Ts
        v = super().command(position_m, speed_prev_mps, reference)
        self.state[0] = integral
        return v


def test_pi_anti_windup_reduces_overshoot():
    """A 20 m step saturates the crane for seconds: the frozen integrator overshoots less than a winding one.

    (Some overshoot is physical: at 5 m/s the crane needs 8 m to stop at 1.558 m/s^2, more than the
    proportional term's 1.25 m of error at saturation.)"""
    p = FacilityParams()
    with_aw = run_step(PIController(p.crane, Ts, p.loop("crane").pi), p.crane, 20.0, n=8000)
    without = run_step(WindingPI(p.crane, Ts, p.loop("crane").pi), p.crane, 20.0, n=8000)
    assert with_aw.max() - 20.0 < 0.8 * (without.max() - 20.0)
    assert abs(with_aw[-1] - 20.0) < 1e-2


def test_reset_forgets_state():
    p = FacilityParams()
    ctrl = LQIController(p.crane, Ts, p.loop("crane").lqi)
    first = run_step(ctrl, p.crane, 1.0, n=300)
    ctrl.reset()
    assert np.array_equal(run_step(ctrl, p.crane, 1.0, n=300), first)


def test_unknown_controller_is_refused():
    from lgcf.errors import LgcfError

    with pytest.raises(LgcfError, match="controller = 'pid'"):
        make_controller("pid", FacilityParams(), "crane")


def clip(x, lo, hi):
    return min(max(x, lo), hi)


def test_pi_and_lqi_steps_follow_their_equations():
    """The compiled steps against the equations written out here: PI v = kp e + ki I with conditional
    integration; LQI u = -K [e, v(k-1), s + e] with K from scipy's Riccati solution of Eq. 33-34."""
    import scipy.linalg

    p = FacilityParams()
    rng = np.random.default_rng(0)
    ax, g = p.crane, p.loop("crane").pi
    a_ts = ax.accel_limit_mps2 * Ts
    pi, integral = make_controller("pi", p, "crane"), 0.0
    for x, v, r in rng.uniform(-3, 3, size=(500, 3)):
        e = r - x
        v_free = g.kp_per_s * e + g.ki_per_s2 * (integral + e * Ts)
        v_ref = clip(clip(v_free, v - a_ts, v + a_ts), -ax.speed_limit_mps, ax.speed_limit_mps)
        if not (v_ref != v_free and (v_free - v_ref) * e > 0):
            integral += e * Ts
        assert pi.step(x, v, r) == pytest.approx(v_ref, rel=1e-12, abs=1e-12)
        assert pi.state[0] == pytest.approx(integral, rel=1e-12, abs=1e-12)
    ax, w = p.trolley, p.loop("trolley").lqi
    A = np.array([[1.0, -Ts, 0.0], [0.0, 1.0, 0.0], [1.0, -Ts, 1.0]])
    B = np.array([[-Ts * Ts], [Ts], [-Ts * Ts]])
    P = scipy.linalg.solve_discrete_are(A, B, np.diag(w.q), np.array([[w.r]]))
    K = np.linalg.solve(w.r + B.T @ P @ B, B.T @ P @ A).ravel()
    lqi, total = make_controller("lqi", p, "trolley"), 0.0
    for x, v, r in rng.uniform(-0.3, 0.3, size=(500, 3)):
        e = r - x
        u_free = -(K[0] * e + K[1] * v + K[2] * (total + e))
        v_ref = clip(v + clip(u_free, -ax.accel_limit_mps2, ax.accel_limit_mps2) * Ts, -ax.speed_limit_mps,
                     ax.speed_limit_mps)
        v_free = v + u_free * Ts
        if not (v_ref != v_free and (v_free - v_ref) * e > 0):
            total += e
        assert lqi.step(x, v, r) == pytest.approx(v_ref, rel=1e-9, abs=1e-12)
        assert lqi.state[0] == pytest.approx(total, rel=1e-9, abs=1e-12)


def stop_position(x, v, a):
    """Where a full-deceleration stop ends when the axis at x moves at v for one step and then brakes at a."""
    pos, speed = x + v * Ts, v
    while speed != 0.0:
        speed = np.sign(speed) * max(abs(speed) - a * Ts, 0.0)
        pos += speed * Ts
    return pos


def test_limit_speed_keeps_every_bound():
    """From any state that can still stop inside the travel, the limited command keeps |v| <= v_max,
    |v - v(k-1)| <= a Ts and a stop inside the travel (stepped out here)."""
    from lgcf.position.model import limit_speed

    a, vmax, travel = 1.558, 5.0, 40.0
    rng = np.random.default_rng(0)
    checked = 0
    for v_cmd, v_prev, x in rng.uniform(-1, 1, size=(2000, 3)) * [6.0, vmax, travel]:
        if abs(stop_position(x - v_prev * Ts, v_prev, a)) > travel:
            continue  # already past its braking point
        v = limit_speed(v_cmd, v_prev, x, a, vmax, travel, Ts)
        assert abs(v) <= vmax and abs(v - v_prev) <= a * Ts * (1 + 1e-12)
        assert abs(stop_position(x, v, a)) <= travel + 1e-9
        checked += 1
    assert checked > 1000
