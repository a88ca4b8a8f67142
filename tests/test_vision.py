"""Vision model of Sec. 4.1: 20 Hz, Gaussian noise 0.01 m, one-sample delay, seeded."""

import numpy as np

from lgcf.controller.intake import run_intake
from lgcf.controller.packets import vision_packets
from lgcf.params import FacilityParams, SensorParams
from lgcf.sensors.vision import measure


class Ramp:
    """Rover moving at 1 m/s in X, at rest in Y (independent of lgcf.paths)."""

    duration_s = 200.0

    def at(self, t):
        t = np.asarray(t, dtype=float)
        return t * 1.0, np.zeros_like(t), np.ones_like(t), np.zeros_like(t)


def test_sampling_noise_and_seed():
    s = SensorParams()
    a = measure(Ramp(), s, seed=3)
    assert np.allclose(np.diff(a.t_s), 0.05)
    noise = a.x_m - a.t_s
    assert abs(np.std(noise) - 0.01) < 0.0005 and abs(np.mean(noise)) < 0.001
    assert abs(np.std(a.y_m) - 0.01) < 0.0005
    b = measure(Ramp(), s, seed=3)
    c = measure(Ramp(), s, seed=4)
    assert np.array_equal(a.x_m, b.x_m) and not np.array_equal(a.x_m, c.x_m)


def test_one_sample_delay_and_hold():
    s = SensorParams(vision_noise_m=0.0)
    v = measure(Ramp(), s, seed=0)
    t = np.arange(0, 1.031, 0.001)  # the intake decides the frames due by each step of a 1 ms loop
    at = [0, 49, 50, 99, 100, 149, 1000, 1030]  # t = 0, 0.049, 0.05, 0.099, 0.1, 0.149, 1.0, 1.03 s
    x = run_intake(FacilityParams(), (0.0, 0.0), vision_packets(v), t)[0][at, 0]  # what the loop holds
    # the sample taken at t_j = j * 0.05 is seen from t_(j+1) on, held until t_(j+2)
    assert np.allclose(x, [0.0, 0.0, 0.0, 0.0, 0.05, 0.05, 0.95, 0.95])
    v0 = measure(Ramp(), SensorParams(vision_noise_m=0.0, vision_delay_samples=0), 0)
    x2 = run_intake(FacilityParams(), (0.0, 0.0), vision_packets(v0), t)[0][at, 0]  # the latency its packets show
    assert np.allclose(x2, [0.0, 0.0, 0.05, 0.05, 0.1, 0.1, 1.0, 1.0])
