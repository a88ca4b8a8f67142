"""Magnetic scale on the axis position (Sec. 4.1): sampled every 1 ms, Gaussian noise sigma 10 um."""

from __future__ import annotations

from ..jit import kernel


@kernel(error_model="numpy", inline="always")
def scale_sample(position_m, sigma_m, z):
    """Measured axis position (m); z is a standard normal."""
    return position_m + sigma_m * z
