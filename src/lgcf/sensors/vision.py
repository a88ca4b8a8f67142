"""Monocular vision measurement of the rover's position (Sec. 4.1).

The rover position is sampled every ``vision_period_s`` (0.05 s, 20 Hz) with white Gaussian noise of standard
deviation ``vision_noise_m`` (0.01 m) per axis; each sample reaches the position loop ``vision_delay_samples``
periods later (one: 50 ms) and is held until the next one arrives. Before the first delayed sample arrives
the loop sees sample 0, taken at t = 0 with the rover at rest at its initial position.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import SensorParams
from ..sampling import samples_in


@dataclass(frozen=True)
class VisionStream:
    """Noisy vision samples of one run: sample times (s), measured X and Y (m)."""

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    period_s: float
    delay_samples: int


def measure(path, sensors: SensorParams, seed: int) -> VisionStream:
    """Vision samples of a desired path (any object with ``duration_s`` and ``at(t)``), seeded."""
    rng = np.random.default_rng([seed, 0x5649])
    n = samples_in(path.duration_s, sensors.vision_period_s)
    t = np.arange(n) * sensors.vision_period_s
    x, y, _, _ = path.at(t)
    noise = rng.normal(0.0, sensors.vision_noise_m, size=(2, n))
    return VisionStream(t, x + noise[0], y + noise[1], sensors.vision_period_s, sensors.vision_delay_samples)
