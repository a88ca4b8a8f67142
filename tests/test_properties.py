"""Property-based tests (hypothesis): the parameter and path loaders round-trip any valid input and refuse
out-of-range values naming the field; the position controllers give finite speed commands inside the
speed and acceleration limits for arbitrary valid states."""

import functools
import math
import tempfile
import warnings
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from lgcf.params import FacilityParams, ParameterError, load_params, save_params
from lgcf.params.schema import PLANT_KEYS, Params, nested
from lgcf.paths import DesiredPath, PathWarning, load_path_csv, save_path_csv
from lgcf.position.registry import CONTROLLERS, make_controller

SETTINGS = settings(max_examples=100, deadline=None, derandomize=True,  # the same examples on every run
                    suppress_health_check=[HealthCheck.too_slow])
SPAN = 1e6  # half-width of the values drawn for a field without an upper (or lower) bound


def leaves(obj: Params, prefix: str = "") -> list[tuple[str, dict]]:
    """(dotted path, field metadata) of every parameter of ``obj``."""
    out = []
    for f in fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, Params):
            out.extend(leaves(value, f"{prefix}{f.name}."))
        elif f.metadata:  # the undeclared ``plant`` overrides are drawn from PLANT_LEAVES
            out.append((f"{prefix}{f.name}", f.metadata))
    return out


LEAVES = leaves(FacilityParams())
PLANT_LEAVES = [(p, m) for p, m in LEAVES if p in PLANT_KEYS]


def scalar_in_range(m: dict):
    """Values allowed by one numeric field's metadata."""
    lo, hi = m["lo"], m["hi"]
    lo_f = lo if math.isfinite(lo) else (hi if math.isfinite(hi) else 0.0) - SPAN
    hi_f = hi if math.isfinite(hi) else lo_f + SPAN
    if m.get("integer"):
        return st.integers(math.ceil(lo_f) + bool(m.get("lo_open")), math.floor(hi_f) - bool(m.get("hi_open")))
    return st.floats(lo_f, hi_f, exclude_min=m.get("lo_open", False), exclude_max=m.get("hi_open", False),
                     allow_nan=False, allow_infinity=False, allow_subnormal=False)


def value_in_range(m: dict):
    if "choices" in m:
        return st.sampled_from(m["choices"])
    if m.get("flag"):
        return st.booleans()
    if m.get("vector"):
        return st.lists(scalar_in_range(m), min_size=m["length"], max_size=m["length"])
    return scalar_in_range(m)


@st.composite
def valid_params(draw):
    """A FacilityParams with up to 12 fields and up to 3 plant overrides drawn anywhere in their allowed ranges."""
    chosen = draw(st.lists(st.sampled_from(LEAVES), unique_by=lambda leaf: leaf[0], max_size=12))
    values = {path: draw(value_in_range(m)) for path, m in chosen}
    plant = draw(st.lists(st.sampled_from(PLANT_LEAVES), unique_by=lambda leaf: leaf[0], max_size=3))
    values.update({f"plant.{path}": draw(value_in_range(m)) for path, m in plant})
    try:
        return FacilityParams.from_dict(nested(values))
    except ParameterError:  # a cross-field rule (e.g. control horizon <= prediction horizon)
        assume(False)


@SETTINGS
@given(valid_params())
def test_params_toml_round_trip(params):
    with tempfile.TemporaryDirectory() as tmp:
        file = Path(tmp) / "p.toml"
        save_params(params, file)
        assert load_params(file) == params


BOUNDED = [(p, m) for p, m in LEAVES if "lo" in m and not m.get("vector") and
           (math.isfinite(m["lo"]) or math.isfinite(m["hi"]))]


@st.composite
def out_of_range(draw):
    """(dotted path, a value outside that field's allowed range)."""
    path, m = draw(st.sampled_from(BOUNDED))
    sides = [s for s in ("lo", "hi") if math.isfinite(m[s])]
    side = draw(st.sampled_from(sides))
    bound = m[side]
    open_end = m.get(f"{side}_open", False)
    beyond = draw(st.floats(0.0 if open_end else 1e-6, 1e6, allow_nan=False))
    if m.get("integer"):
        value = math.floor(bound - beyond) - 1 if side == "lo" else math.ceil(bound + beyond) + 1
    else:
        value = bound - beyond if side == "lo" else bound + beyond
    return path, value


@SETTINGS
@given(out_of_range())
def test_params_toml_refuses_out_of_range_naming_the_field(case):
    path, value = case
    with tempfile.TemporaryDirectory() as tmp:
        file = Path(tmp) / "p.toml"
        file.write_text(tomli_w.dumps(nested({path: value})))
        with pytest.raises(ParameterError) as exc:
            load_params(file)
    msg = str(exc.value)
    assert f"{path} = " in msg and "out of range, must be" in msg and "\n" not in msg


@SETTINGS
@given(st.sampled_from([(p, m) for p, m in LEAVES if "lo" in m]),
       st.one_of(st.text(max_size=5), st.booleans(), st.just(float("nan")), st.just(float("inf"))))
def test_params_toml_refuses_wrong_types_naming_the_field(leaf, value):
    path, _ = leaf
    with tempfile.TemporaryDirectory() as tmp:
        file = Path(tmp) / "p.toml"
        file.write_text(tomli_w.dumps(nested({path: value})))
        with pytest.raises(ParameterError, match=f"{path}"):
            load_params(file)


FIELD = FacilityParams()
XY = st.tuples(st.floats(-FIELD.crane.travel_m, FIELD.crane.travel_m, allow_nan=False),
               st.floats(-FIELD.trolley.travel_m, FIELD.trolley.travel_m, allow_nan=False))


def desired(t, xy) -> DesiredPath:
    xy = np.asarray(xy, dtype=float)
    zeros = np.zeros(len(t))
    return DesiredPath("h", np.asarray(t, dtype=float), xy[:, 0], xy[:, 1], zeros, zeros, zeros, zeros)


def save_and_load(path: DesiredPath, dt_s: float) -> DesiredPath:
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore", PathWarning)  # arbitrary paths may be too fast to follow
        file = Path(tmp) / "p.csv"
        save_path_csv(path, file)
        return load_path_csv(file, dt_s=dt_s)


@SETTINGS
@given(st.integers(3, 60), st.sampled_from([1e-3, 5e-3, 0.01, 0.05]), st.data())
def test_path_csv_round_trip_on_the_grid(n, dt, data):
    """A path sampled on the loader's grid comes back unchanged."""
    xy = data.draw(st.lists(XY, min_size=n, max_size=n))
    path = desired(np.arange(n) * dt, xy)
    back = save_and_load(path, dt)
    np.testing.assert_array_equal(back.t_s, path.t_s)
    np.testing.assert_array_equal(back.x_m, path.x_m)
    np.testing.assert_array_equal(back.y_m, path.y_m)
    for a in (back.vx_mps, back.vy_mps, back.ax_mps2, back.ay_mps2):
        assert np.all(np.isfinite(a))


@SETTINGS
@given(st.lists(st.floats(1e-3, 2.0, allow_nan=False), min_size=2, max_size=40), st.data())
def test_path_csv_arbitrary_times(steps, data):
    """Any increasing times: the resampled path starts at the first row, lasts as long (to one dt) and stays
    inside the hull of the rows (linear interpolation)."""
    t = np.concatenate([[0.0], np.cumsum(steps)])
    xy = np.array(data.draw(st.lists(XY, min_size=len(t), max_size=len(t))))
    back = save_and_load(desired(t, xy), 1e-3)
    assert back.t_s[0] == 0.0 and t[-1] - 1e-3 < back.duration_s <= t[-1] + 1e-12
    assert back.x_m[0] == xy[0, 0] and back.y_m[0] == xy[0, 1]
    assert xy[:, 0].min() <= back.x_m.min() and back.x_m.max() <= xy[:, 0].max()
    assert xy[:, 1].min() <= back.y_m.min() and back.y_m.max() <= xy[:, 1].max()


CONTROLLER_NAMES = tuple(CONTROLLERS)


@functools.cache
def controller(name: str, axis: str):
    return make_controller(name, FacilityParams(), axis)


@st.composite
def states(draw, axis: str):
    """1-4 consecutive valid (position, previous command, reference) triples for ``axis``."""
    ax = FIELD.axis(axis)
    x = st.floats(-ax.travel_m, ax.travel_m, allow_nan=False)
    v = st.floats(-ax.speed_limit_mps, ax.speed_limit_mps, allow_nan=False)
    return draw(st.lists(st.tuples(x, v, x), min_size=1, max_size=4))


@pytest.mark.parametrize("axis", ["crane", "trolley"])
@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_controller_commands_finite_and_within_limits(name, axis):
    ctrl = controller(name, axis)
    ax = FIELD.axis(axis)
    dv = ax.accel_limit_mps2 * FIELD.position_loop.Ts

    @SETTINGS
    @given(states(axis))
    def check(sequence):
        ctrl.reset()
        for position, v_prev, reference in sequence:
            v = ctrl.step(position, v_prev, reference)
            assert math.isfinite(v), (position, v_prev, reference)
            assert abs(v) <= ax.speed_limit_mps + 1e-9, (position, v_prev, reference, v)
            assert abs(v - v_prev) <= dv + 1e-9, (position, v_prev, reference, v)

    check()
