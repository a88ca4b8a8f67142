"""Compiled drive kernel: plain-Python twin, seeding, chunked resumption, sensors, layout."""

import json
import math
import os
import subprocess
import sys

import numba
import numpy as np
import pytest

from lgcf import layout as ly
from lgcf.errors import LgcfError
from lgcf.params.schema import FacilityParams, with_values
from lgcf.plant import bridge as br
from lgcf.sensors.axis import count_angle_rad, noise_width, quantise_angle
from lgcf.sim import drive_arrays as da
from lgcf.sim import drive_kernel as dk
from lgcf.sim.drive_run import run_drive

TWIN_SCRIPT = """
import json, sys
import numpy as np
from lgcf.params.schema import FacilityParams
from lgcf.sim.drive_run import run_drive
pwm = sys.argv[1]
cmd = np.column_stack([np.linspace(0, 2.0, 120), np.linspace(0, -1.0, 120)])
r = run_drive(FacilityParams(), cmd, pwm=pwm, seed=11, load_torque_nm=(5.0, 2.0))
json.dump([log.tolist() for log in (r.motor_state_log, r.motor_diag_log, r.axis_state_log, r.axis_diag_log)],
          sys.stdout)
"""


@pytest.mark.parametrize("pwm", ["average", "switching"])
def test_compiled_kernel_equals_plain_python_twin(pwm):
    """Both axes, six motors, 120 ticks: the compiled kernel against a run with NUMBA_DISABLE_JIT=1."""
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", TWIN_SCRIPT, pwm], capture_output=True, text=True, env=env,
                         check=True, timeout=120).stdout
    twin = json.loads(out)
    cmd = np.column_stack([np.linspace(0, 2.0, 120), np.linspace(0, -1.0, 120)])
    r = run_drive(FacilityParams(), cmd, pwm=pwm, seed=11, load_torque_nm=(5.0, 2.0))
    assert np.abs(r.motor_state_log[..., ly.MS_IQ]).max() > 5.0  # the run did something
    motor_state, motor_diag, axis_state, axis_diag = (np.array(log) for log in twin)
    np.testing.assert_allclose(r.motor_state_log, motor_state, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(r.motor_diag_log, motor_diag, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(r.axis_state_log, axis_state, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(r.axis_diag_log, axis_diag, rtol=1e-9, atol=1e-9)


def test_same_seed_same_numbers_and_chunking_does_not_matter():
    p = FacilityParams()
    cmd = np.full((3000, 2), 1.0)
    a = run_drive(p, cmd, seed=3, chunk_ticks=3000)
    b = run_drive(p, cmd, seed=3, chunk_ticks=700)
    c = run_drive(p, cmd, seed=4)
    for name in ("motor_state_log", "motor_diag_log", "axis_state_log", "axis_diag_log"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not np.array_equal(a.motor_state_log, c.motor_state_log)


def test_resuming_from_the_state_arrays_equals_one_run():
    """A closed loop calls the kernel in chunks (e.g. 50 ticks per 5 ms step); the state carries over."""
    p = FacilityParams()
    cmd = np.column_stack([np.linspace(0, 1, 400), np.linspace(0, 0.5, 400)])
    whole = da.build_drive(p)
    empty = np.zeros((0, 6, ly.MS_N)), np.zeros((0, 6, ly.MD_N)), np.zeros((0, 2, ly.AS_N)), np.zeros((0, 2, ly.AD_N))
    dk.drive_chunk(*whole.kernel_args(), cmd, np.random.default_rng(5), empty, 1)
    parts = da.build_drive(p)
    rng = np.random.default_rng(5)
    for k in range(0, 400, 50):
        dk.drive_chunk(*parts.kernel_args(), cmd[k:k + 50], rng, empty, 1)
    for x, y in zip(whole.kernel_args(), parts.kernel_args(), strict=True):
        assert np.array_equal(x, y)
    ticks = da.build_drive(p)  # one tick per call of the tick runner, with the same noise rows
    rng = np.random.default_rng(5)
    for k in range(400):
        dk.run_ticks(*ticks.kernel_args(), cmd[k:k + 1], rng.standard_normal((1, noise_width(6, 2))))
    for x, y in zip(whole.kernel_args(), ticks.kernel_args(), strict=True):
        assert np.array_equal(x, y)
    blocks = da.build_drive(p)  # noise drawn for blocks of ticks (log_every > 1)
    dk.drive_chunk(*blocks.kernel_args(), cmd, np.random.default_rng(5), empty, 100)
    for x, y in zip(whole.kernel_args(), blocks.kernel_args(), strict=True):
        assert np.array_equal(x, y)


def test_encoder_quantisation_and_noise_levels():
    count = count_angle_rad(17)
    assert count == pytest.approx(2 * math.pi / 131072)
    theta = np.random.default_rng(1).uniform(0, 10, 1000)
    q = np.array([quantise_angle(t, count) for t in theta])
    assert np.all((theta - q >= 0) & (theta - q < count))
    np.testing.assert_allclose(q / count, np.round(q / count), atol=1e-6)
    p = FacilityParams()
    n = 20000
    r = run_drive(p, np.zeros((n, 1)), axes=("trolley",), seed=9, log_every=1)
    pos_error = r.axis_state(ly.AS_POS_MEAS) - r.axis_state(ly.AS_POS)
    assert np.std(pos_error) == pytest.approx(p.sensors.scale_noise_m, rel=0.1)
    held = np.diff(r.axis_state(ly.AS_POS_MEAS)) != 0
    assert held.sum() == pytest.approx(n / 10, abs=2)  # the scale updates every 1 ms


def test_sensor_delay_line_delays_by_the_configured_samples():
    """The encoder speed the controller reads lags the true speed by drive_delay_samples ticks."""
    for delay in (0, 1, 3):
        p = with_values(FacilityParams(), {"sensors.drive_delay_samples": delay,
                                           "sensors.encoder_speed_noise_radps": 0.0})
        d = da.build_drive(p, axes=("trolley",))
        speeds = []
        for _ in range(20):
            dk.run_ticks(*d.kernel_args(), np.array([[2.0]]), np.zeros((1, noise_width(2, 1))))
            speeds.append(d.axis_state[0, ly.AS_OMEGA])
        read = (int(d.global_state[ly.GS_HEAD]) - 1 - delay) % (delay + 1)
        assert d.delay_line[0, read, ly.DL_OMEGA] == speeds[-2 - delay]


def test_layout_constants_are_distinct_and_dense():
    # axis_diag's named columns end at AD_WIN, where the bus windows' blocks of WIN_* columns begin
    layouts = {"MS_": ly.MS_N, "AS_": ly.AS_N, "DL_": ly.DL_N, "GS_": ly.GS_N, "MD_": ly.MD_N, "AD_": ly.AD_WIN + 1,
               "MI_": ly.MI_N, "AI_": ly.AI_N, "SC_": ly.SC_N, "MC_": ly.MC_N, "MP_": ly.MP_N, "AP_": ly.AP_N,
               "CF_": ly.CF_N, "D_": len(ly.DRIVE_ARRAYS_TYPE.types)}
    bridge_layouts = {"WH_": br.WH_N, "SD_": br.SD_N, "BR_": br.BR_N, "BS_": br.BS_N}
    for module, table in ((ly, layouts), (br, bridge_layouts)):
        for prefix, n in table.items():
            values = sorted(v for k, v in vars(module).items() if k.startswith(prefix) and k != f"{prefix}N")
            assert values == list(range(n)), prefix
    for model in ("rigid", "planar"):
        d = da.build_drive(with_values(FacilityParams(), {"bridge.model": model}))
        widths = [a.shape[-1] for a in d.kernel_args()]
        assert widths == [ly.MS_N, ly.AS_N, ly.DL_N, ly.GS_N, ly.MD_N, ly.AD_N, ly.MI_N, ly.AI_N, ly.SC_N, ly.MP_N,
                          ly.AP_N, ly.MP_N, ly.AP_N, ly.CF_N, ly.MC_N, br.WH_N, br.SD_N, br.BR_N, br.BS_N]
        assert all(a.dtype == np.float64 and a.flags.c_contiguous for a in d.kernel_args())
        assert numba.typeof(d.kernel_args()) == ly.DRIVE_ARRAYS_TYPE


def test_bad_pwm_mode_is_a_one_line_error():
    with pytest.raises(LgcfError, match="pwm = 'pulse': must be one of average, switching"):
        da.build_drive(FacilityParams(), pwm="pulse")


def test_drive_parameters_are_validated_with_their_range():
    with pytest.raises(LgcfError, match=r"drive.field_weakening = 2: out of range, must be an integer in \[0, 1\]"):
        with_values(FacilityParams(), {"drive.field_weakening": 2})
    with pytest.raises(LgcfError, match=r"drive.current_bandwidth_radps = -1.0: out of range"):
        with_values(FacilityParams(), {"drive.current_bandwidth_radps": -1.0})


def test_initial_position_speed_and_load_are_set_per_axis():
    d = da.build_drive(FacilityParams(), speed0_mps=(1.0, -0.5), position0_m=(-20.0, 3.0), load_torque_nm=(10.0, 2.0))
    np.testing.assert_array_equal(d.axis_state[:, ly.AS_POS], [-20.0, 3.0])
    np.testing.assert_array_equal(d.axis_state[:, ly.AS_SPEED], [1.0, -0.5])
    np.testing.assert_array_equal(d.axis_state[:, ly.AS_OMEGA], [50.0, -25.0])
    np.testing.assert_array_equal(d.axis_input[:, ly.AI_LOAD_TORQUE], [40.0, 4.0])
    assert list(d.motors_of("trolley")) == [4, 5]
