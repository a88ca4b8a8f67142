"""Synchronisation of the crane's end trucks and the speed loop's disturbance observer (beyond the paper;
docs/skew.md).

Schemes (``bridge.sync``; the compiled kernel's CF_SYNC):

* ``independent`` (SYNC_INDEPENDENT): each end truck's speed PI follows the common reference (the paper's
  assumption: nothing ties the two sides together but the bridge itself);
* ``master-slave`` (SYNC_MASTER_SLAVE): the left truck's speed PI runs, the right truck's motors take its
  current reference (torque following);
* ``cross-coupled`` (SYNC_CROSS_COUPLED): the skew e = x_left - x_right measured by the two scales goes
  through a PI, dv = kp e + ki int e (:func:`skew_correction_mps`), and each side's speed reference is moved
  by -dv / 2 (left) and +dv / 2 (right): the mean is untouched, the skew is driven to zero by both sides.

Within one end truck (and the trolley) the motors share one speed PI and its current reference (torque
sharing).

Disturbance observer (:func:`observer_step`): with the nominal drive train J_n d omega / dt = T - T_d, the
load torque T_d is estimated through a first-order filter Q = w_q / (s + w_q) as

    d_hat = Q (T + J_n w_q omega) - J_n w_q omega,
    state z: z' = w_q (T + J_n w_q omega - z),  d_hat = z - J_n w_q omega

(T the commanded shaft torque, omega the measured shaft speed); the speed loop adds (d_hat - T_ff,r) / k_t to
its current reference, T_ff,r the nominal friction torque the feed-forward already supplies, so only the
deviation from the nominal load is compensated.
"""

from __future__ import annotations

from ..jit import kernel

SYNC_INDEPENDENT, SYNC_MASTER_SLAVE, SYNC_CROSS_COUPLED = range(3)


@kernel(error_model="numpy", inline="always")
def skew_correction_mps(skew_m, integral_ms, kp_per_s, ki_per_s2, h_s):
    """Cross-coupling PI: (speed correction dv (m/s), new integral of the skew (m s)) after ``h_s``."""
    integral = integral_ms + skew_m * h_s
    return kp_per_s * skew_m + ki_per_s2 * integral, integral


@kernel(error_model="numpy", inline="always")
def observer_step(z_nm, torque_nm, omega_radps, inertia_kgm2, bandwidth_radps, gain):
    """One step of the disturbance observer: (new state z (N m), estimated load torque d_hat (N m)).
    ``gain`` = 1 - e^{-w_q T} of the step T, ``bandwidth_radps`` = w_q."""
    lead = inertia_kgm2 * bandwidth_radps * omega_radps
    z = z_nm + gain * (torque_nm + lead - z_nm)
    return z, z - lead
