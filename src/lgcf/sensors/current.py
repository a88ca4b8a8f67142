"""Phase-current sensors (Sec. 2.1): Gaussian noise of sigma 0.2 A, sampled at the drive period.

The paper adds the noise to i_d and i_q; here it is added to (i_alpha, i_beta), isotropic and therefore
the same 0.2 A on i_d and i_q at every rotor angle, while the controller still runs its own Park transform
with the measured encoder angle. The one-sample delay is applied by the kernel's delay line.
"""

from __future__ import annotations

from ..jit import kernel


@kernel(error_model="numpy", inline="always")
def current_sample(i_alpha_a, i_beta_a, sigma_a, z_alpha, z_beta):
    """Measured (i_alpha, i_beta) in A; z_* are standard normals."""
    return i_alpha_a + sigma_a * z_alpha, i_beta_a + sigma_a * z_beta
