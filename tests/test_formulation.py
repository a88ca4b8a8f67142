"""Condensed QP of Eq. 19-24 checked against a step-by-step simulation of the prediction."""

import json

import numpy as np
import pytest
import scipy.linalg

from lgcf.cli import main
from lgcf.mpqp import MPQP, QPSolver
from lgcf.params import FacilityParams, ParameterError, with_values
from lgcf.position.formulation import PAPER_LITERAL, axis_formulation

VARIANTS = [
    {},
    {"tail": "block", "tail_state_limits": "soft"},
    {"tail": "lqr", "tail_state_limits": "hard", "state_limits": "hard", "tail_input_limits": "hard"},
    {"tail": "lqr", "tail_state_limits": "soft", "tail_input_limits": "soft"},
    PAPER_LITERAL,
]
LITERAL = VARIANTS[-1]


def params_with(axis, options):
    return with_values(FacilityParams(), {f"position_loop.{axis}.mpc.{k}": v for k, v in options.items()})


def riccati_weight(mpc):
    """The weight of Eq. 20: the stage weight Qy C'C + Q, or Q alone as printed."""
    if mpc.terminal_weight == "q":
        return np.diag(mpc.q_state)
    return np.diag([mpc.q_output + mpc.q_state[0], mpc.q_state[1]])


def riccati_by_iteration(params, axis):
    """(K, P) of Eq. 20 by fixed-point iteration of the Riccati map (independent of lgcf's dlqr)."""
    mpc, Ts = params.loop(axis).mpc, params.position_loop.Ts
    W = riccati_weight(mpc)
    A = np.array([[1.0, Ts], [0.0, 1.0]])
    B = np.array([[Ts * Ts], [Ts]])
    P = W.copy()
    for _ in range(200000 if mpc.terminal_weight == "q" else 20000):
        K = np.linalg.solve(mpc.r_input + B.T @ P @ B, B.T @ P @ A)
        P = W + A.T @ P @ (A - B @ K)
    return K, P


def simulate_prediction(params, axis, theta, moves, KP):
    """(cost J, predicted states x_1..x_Np, all moves) by stepping the model of Eq. 17-18 (independent)."""
    mpc = params.loop(axis).mpc
    Ts = params.position_loop.Ts
    K, P = KP
    X, v, ref = theta
    Qbar = np.diag([mpc.q_output + mpc.q_state[0], mpc.q_state[1]])  # the stage weight, for either option
    J, states, us = 0.0, [], []
    for i in range(mpc.prediction_horizon):
        dx = np.array([X - ref, v])
        if i < mpc.control_horizon:
            u = moves[i]
        elif mpc.tail == "lqr":
            u = float(-(K @ dx)[0])
        else:
            u = moves[mpc.control_horizon - 1]
        J += dx @ Qbar @ dx + mpc.r_input * u * u
        us.append(u)
        v = v + u * Ts
        X = X + v * Ts
        states.append((X, v))
    dx = np.array([X - ref, v])
    return J + dx @ P @ dx, np.array(states), np.array(us)


@pytest.mark.parametrize("options", VARIANTS)
@pytest.mark.parametrize("axis", ["crane", "trolley"])
def test_qp_cost_and_constraints_match_simulation(axis, options):
    params = params_with(axis, options)
    form = axis_formulation(params, axis)
    p, Nc = form.problem, form.n_moves
    mpc, ax = params.loop(axis).mpc, params.axis(axis)
    KP = riccati_by_iteration(params, axis)
    rng = np.random.default_rng(7)
    agree = {True: 0, False: 0}
    for _ in range(300):
        theta = rng.uniform(p.theta_min, p.theta_max) * rng.choice([1.0, 0.001, 1e-5], size=3)
        theta[0] = rng.choice([theta[0], np.sign(theta[0]) * (ax.travel_m - rng.uniform(0, 0.05))])
        U1, U2 = rng.uniform(-ax.accel_limit_mps2, ax.accel_limit_mps2, (2, Nc)) * rng.choice([1.0, 1.2])
        z1, z2 = np.r_[U1, [1.0] * form.soft], np.r_[U2, [1.0] * form.soft]
        J1, states, us = simulate_prediction(params, axis, theta, U1, KP)
        J2 = simulate_prediction(params, axis, theta, U2, KP)[0]
        qp = lambda z, th=theta: 0.5 * z @ p.H @ z + th @ p.F @ z
        assert qp(z1) - qp(z2) == pytest.approx(J1 - J2, rel=1e-7, abs=1e-6 * (1 + abs(J1)))
        # with the slack at zero, the rows hold exactly when every limit the options impose holds
        limits = [np.abs(U1) <= ax.accel_limit_mps2]
        kinds = [mpc.state_limits] * Nc + [mpc.tail_state_limits] * (len(states) - Nc)
        for (X, v), kind in zip(states, kinds, strict=True):
            if kind != "none":
                limits.append(np.array([abs(X) <= ax.travel_m, abs(v) <= ax.speed_limit_mps]))
        if mpc.tail == "lqr" and mpc.tail_input_limits != "none":
            limits.append(np.abs(us[Nc:]) <= ax.accel_limit_mps2)
        by_sim = all(np.all(x) for x in limits)
        by_rows = bool(np.all(p.A @ z1 <= p.b + p.S @ theta + 1e-12))
        assert by_rows == by_sim, (theta, U1)
        agree[by_sim] += 1
    assert agree[True] > 10 and agree[False] > 10


def test_lqr_gain_in_error_coordinates():
    form = axis_formulation(FacilityParams(), "crane")
    assert form.K.ravel() == pytest.approx([330.8, 24.9], rel=2e-3)  # DESIGN.md, measured independently
    K_iter, P_iter = riccati_by_iteration(FacilityParams(), "crane")
    assert np.allclose(form.K, K_iter, rtol=1e-6) and np.allclose(form.P, P_iter, rtol=1e-6)


def test_every_limit_hard_is_infeasible_for_centimetre_errors_with_the_stage_weighted_tail_only():
    stage = {k: v for k, v in LITERAL.items() if k != "terminal_weight"}
    for axis in ("crane", "trolley"):
        qp = QPSolver(axis_formulation(params_with(axis, stage), axis).problem)
        assert qp.solve(np.array([0.0, 0.0, 0.0])) is not None
        assert qp.solve(np.array([0.0, 0.0, 0.05])) is None  # 5 cm tracking error at rest: tail K = [331, 25]
        literal = QPSolver(axis_formulation(params_with(axis, LITERAL), axis).problem)
        default = QPSolver(axis_formulation(FacilityParams(), axis).problem)
        for error in (0.05, 0.5, 5.0):
            assert literal.solve(np.array([0.0, 0.0, error])) is not None  # tail K = [0.011, 0.15]
            assert default.solve(np.array([0.0, 0.0, error])) is not None


@pytest.mark.parametrize("weight", ["stage", "q"])
def test_export_qp_riccati_matches_scipy(tmp_path, weight):
    """K and P written by export-qp against scipy's Riccati solver for the weight of Eq. 20."""
    cfg = tmp_path / "p.toml"
    cfg.write_text(f'[position_loop.crane.mpc]\nterminal_weight = "{weight}"\n')
    out = tmp_path / "F.json"
    assert main(["empc", "export-qp", "--axis", "crane", "--config", str(cfg), "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["options"]["terminal_weight"] == weight
    mpc, Ts = FacilityParams().loop("crane").mpc, FacilityParams().position_loop.Ts
    A = np.array([[1.0, Ts], [0.0, 1.0]])
    B = np.array([[Ts * Ts], [Ts]])
    W = np.diag(mpc.q_state) if weight == "q" else np.diag([mpc.q_output + mpc.q_state[0], mpc.q_state[1]])
    P = scipy.linalg.solve_discrete_are(A, B, W, np.array([[mpc.r_input]]))
    K = np.linalg.solve(mpc.r_input + B.T @ P @ B, B.T @ P @ A)
    assert np.allclose(data["riccati"]["K"], K.ravel(), rtol=1e-6)
    assert np.allclose(data["riccati"]["P"], P, rtol=1e-6)
    assert K.ravel() == pytest.approx([0.01118, 0.1499] if weight == "q" else [330.8, 24.9], rel=2e-3)
    # the exported QP is the one built from these matrices (the terminal cost enters H)
    form = axis_formulation(params_with("crane", {"terminal_weight": weight}), "crane")
    assert np.array_equal(MPQP.from_dict(data).H, form.problem.H)


def test_default_is_feasible_on_the_whole_box():
    for axis in ("crane", "trolley"):
        p = axis_formulation(FacilityParams(), axis).problem
        qp = QPSolver(p)
        rng = np.random.default_rng(3)
        corners = np.array(np.meshgrid(*zip(p.theta_min, p.theta_max, strict=True))).reshape(3, -1).T
        for theta in np.r_[corners, rng.uniform(p.theta_min, p.theta_max, (2000, 3))]:
            assert qp.solve(theta) is not None


def test_soft_limits_are_exact_where_the_hard_problem_is_feasible():
    for axis in ("crane", "trolley"):
        hard = axis_formulation(params_with(axis, {"state_limits": "hard"}), axis).problem
        soft = axis_formulation(FacilityParams(), axis).problem
        qh, qs = QPSolver(hard), QPSolver(soft)
        rng = np.random.default_rng(4)
        n = 0
        for theta in rng.uniform(hard.theta_min, hard.theta_max, (3000, 3)):
            h = qh.solve(theta)
            if h is not None:
                n += 1
                assert abs(h[0][0] - qs.solve(theta)[0][0]) < 1e-9
        assert n > 2000


def test_options_are_validated():
    with pytest.raises(ParameterError, match=r"^position_loop.crane.mpc.tail = 'x': must be one of lqr, block$"):
        with_values(FacilityParams(), {"position_loop.crane.mpc.tail": "x"})
    with pytest.raises(ParameterError, match=r"^position_loop.trolley.mpc.terminal_weight = 'Q': must be one of "
                                             r"stage, q$"):
        with_values(FacilityParams(), {"position_loop.trolley.mpc.terminal_weight": "Q"})
    with pytest.raises(ParameterError, match="soft_penalty"):
        with_values(FacilityParams(), {"position_loop.crane.mpc.soft_penalty": 0.0})


def test_key_changes_with_the_formulation():
    a = axis_formulation(FacilityParams(), "crane").key
    assert a == axis_formulation(FacilityParams(), "crane").key
    assert a != axis_formulation(params_with("crane", {"r_input": 0.09}), "crane").key
    assert a != axis_formulation(FacilityParams(), "trolley").key


def test_export_qp_cli(tmp_path):
    out = tmp_path / "F.json"
    assert main(["empc", "export-qp", "--axis", "trolley", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert {"H", "F", "A", "b", "S", "theta_min", "theta_max"} <= set(data)
    p = MPQP.from_dict(data)
    ref = axis_formulation(FacilityParams(), "trolley").problem
    assert np.array_equal(p.A, ref.A) and np.array_equal(p.F, ref.F)
    assert data["options"]["tail"] == "lqr"
