"""Incremental model (Eq. 17-18) and the command limiter keeping each axis inside Eq. 17-18."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lgcf.params import FacilityParams
from lgcf.position.model import braking_speed_limit, command_travel_m, incremental_model, lag_step, limit_speed

Ts = 0.005


def test_model_matches_eq13_to_16():
    A, B, C = incremental_model(Ts)
    x = np.array([[1.5], [2.0]])
    u = 0.7
    v_new = 2.0 + u * Ts  # Eq. 13
    assert np.allclose(A @ x + B * u, [[1.5 + v_new * Ts], [v_new]])  # Eq. 15
    assert np.allclose(C @ x, 1.5)


def test_braking_limit_stops_within_distance():
    a = 1.558
    for d in (0.0, 0.01, 0.5, 3.0, 8.0):
        v = braking_speed_limit(d, a, Ts)
        x, travelled = v, 0.0
        while x > 0:
            travelled += x * Ts
            x = max(x - a * Ts, 0.0)
        assert travelled <= d + 1e-12
        # and it is not overly conservative: 1 % faster overshoots d when d > 0
        if d > 0:
            x, travelled = 1.01 * v, 0.0
            while x > 0:
                travelled += x * Ts
                x = max(x - a * Ts, 0.0)
            assert travelled > d - a * Ts * Ts


@settings(max_examples=200, deadline=None)
@given(
    axis_name=st.sampled_from(["crane", "trolley"]),
    frac=st.floats(-1.0, 1.0),
    target=st.floats(-1e3, 1e3),
    steps=st.integers(1, 3000),
)
def test_limiter_keeps_axis_inside_travel_and_limits(axis_name, frac, target, steps):
    axis = FacilityParams().axis(axis_name)
    x, v_prev = frac * axis.travel_m, 0.0
    for _ in range(steps):
        v = limit_speed(target, v_prev, x, axis.accel_limit_mps2, axis.speed_limit_mps, command_travel_m(axis), Ts)
        assert abs(v) <= axis.speed_limit_mps + 1e-12
        assert abs(v - v_prev) <= axis.accel_limit_mps2 * Ts * (1 + 1e-9)
        x, _ = lag_step(x, v_prev, v, Ts, 0.0)
        assert abs(x) <= axis.travel_m + 1e-9
        v_prev = v


def test_lag_step_first_order_response():
    tau = 0.05
    x, v = 0.0, 0.0
    for _ in range(200):  # 1 s at Ts, exact integration of v' = (1 - v)/tau
        x, v = lag_step(x, v, 1.0, Ts, tau)
    assert v == np.float64(1 - np.exp(-1 / tau)) or abs(v - (1 - np.exp(-20))) < 1e-12
    assert abs(x - (1.0 - tau * (1 - np.exp(-1 / tau)))) < 1e-12
    assert lag_step(2.0, 0.0, 1.0, Ts, 0.0) == (2.0 + Ts, 1.0)
