"""Synchronisation of the crane's end trucks and the speed loop's disturbance observer (beyond the paper;
docs/skew.md).

Schemes (``bridge.sync``; the compiled kernel's CF_SYNC):

* ``independent`` (SYNC_INDEPENDENT): each end truck's speed PI follows the common reference (the paper's
  assumption: nothing ties the two sides together but the bridge itself);
* ``master-slave`` (SYNC_MASTER_SLAVE): the left truck's speed PI runs, the right truck's motors take its
  current reference (torque following);
* ``cross-coupled`` (SYNC_CROSS_COUPLED): the skew e = x_left - x_right measured by the two scales goes
  through a PI, dv = kp e + ki int e (:func:`skew_correction_mps`), and each side's speed reference is moved
  by -dv / 2 (left) and +dv / 2 (right): the mean is untouched, the skew is driven to zero by both sides;
  and at the current level (:func:`skew_current_a`) di = kp_t e + kd_t e' moves the trucks' current
  references by -di / 2, +di / 2, each within its own limit, so that the skew stays controlled while the
  trucks accelerate at their current limit (where a speed-reference correction cannot act: both speed PIs
  saturate, and one truck then carries more of the trolley than the other).

Within one end truck (and the trolley) the motors share one speed PI and its current reference (torque
sharing). In every scheme each end truck's feed-forward accelerates its own share of the load: half the
bridge and the trolley's lever share at the trolley's measured place, m_b / 2 + (1 - eta) m_t on the left
(:func:`end_truck_extra_mass_kg`), so that the trolley's place does not turn a common acceleration into a
yaw.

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
def end_truck_extra_mass_kg(trolley_y_m, span_m, trolley_mass_kg):
    """The left end truck's share of the trolley's mass beyond half, m_t (1/2 - eta) with eta = 1/2 + y / L
    clipped to [0, 1] (kg; the right truck's is its negative)."""
    eta = min(1.0, max(0.0, 0.5 + trolley_y_m / span_m))
    return trolley_mass_kg * (0.5 - eta)


@kernel(error_model="numpy", inline="always")
def skew_correction_mps(skew_m, integral_ms, kp_per_s, ki_per_s2, h_s):
    """Cross-coupling PI: (speed correction dv (m/s), new integral of the skew (m s)) after ``h_s``."""
    integral = integral_ms + skew_m * h_s
    return kp_per_s * skew_m + ki_per_s2 * integral, integral


@kernel(error_model="numpy", inline="always")
def skew_current_a(skew_m, skew_rate_mps, kp_a_per_m, kd_as_per_m):
    """Cross-coupling at the current level: di = kp e + kd e' (A)."""
    return kp_a_per_m * skew_m + kd_as_per_m * skew_rate_mps


@kernel(error_model="numpy", inline="always")
def observer_step(z_nm, torque_nm, omega_radps, inertia_kgm2, bandwidth_radps, gain):
    """One step of the disturbance observer: (new state z (N m), estimated load torque d_hat (N m)).
    ``gain`` = 1 - e^{-w_q T} of the step T, ``bandwidth_radps`` = w_q."""
    lead = inertia_kgm2 * bandwidth_radps * omega_radps
    z = z_nm + gain * (torque_nm + lead - z_nm)
    return z, z - lead
