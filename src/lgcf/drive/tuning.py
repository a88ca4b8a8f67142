"""Design rule for the inner-loop gains from stated bandwidths (defaults in :class:`lgcf.params.DriveParams`).

Current loop (per d and q axis, after decoupling the plant is 1 / (R + L s)):
    kp_i = alpha_c L,  ki_i = alpha_c R.
The PI zero cancels the electrical pole R/L and the closed loop is first order, i(s)/i*(s) =
alpha_c / (s + alpha_c) (internal-model-control rule). alpha_c = 2 pi 300 Hz = 1885 rad/s by default: a
decade below the 10 kHz sampling, 74 deg phase margin against the 1.5 Ts of measurement delay and ZOH.

Speed loop (per motor; the axis mass is reflected to the motor shafts and shared equally):
    J_eq = J + m r_w^2 / (r_g^2 q)                      (kg m^2 per motor)
    kp_w = alpha_s J_eq / k_t,  ki_w = kp_w alpha_s rho,  k_t = 1.5 P_n psi_f.
With an ideal current loop the open loop is alpha_s / s (1 + rho alpha_s / s): crossover near alpha_s,
PI corner rho alpha_s (rho = 0.25: phase margin 76 deg less the current loop's atan(alpha_s/alpha_c)).
alpha_s = 2 pi 10 Hz = 62.8 rad/s by default: 30 times below alpha_c and 15 times above the position PI's
4 rad/s crossover, while the 0.2 rad/s encoder speed noise gives kp_w * 0.2 A of current-reference noise.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ..params import AxisParams
from ..params.schema import DriveParams


@dataclass(frozen=True)
class DriveGains:
    """Gains of one motor's current and speed PI (SI units in the names)."""

    kp_current_v_per_a: float
    ki_current_v_per_as: float
    kp_speed_a_per_radps: float
    ki_speed_a_per_rad: float
    current_bandwidth_radps: float
    speed_bandwidth_radps: float
    inertia_per_motor_kgm2: float

    def to_dict(self) -> dict:
        return asdict(self)


def inertia_per_motor_kgm2(axis: AxisParams) -> float:
    """Rotor inertia plus the axis mass reflected through wheel and gearbox, shared by q motors (kg m^2)."""
    reflected = axis.mass_kg * axis.wheel_radius_m**2 / (axis.gear_ratio**2 * axis.n_motors)
    return axis.motor.inertia_kgm2 + reflected


def drive_gains(axis: AxisParams, drive: DriveParams) -> DriveGains:
    """Current and speed PI gains of one motor of ``axis`` by the rule in the module docstring."""
    m = axis.motor
    alpha_c = drive.current_bandwidth_radps
    alpha_s = drive.speed_bandwidth_radps
    j_eq = inertia_per_motor_kgm2(axis)
    kp_w = alpha_s * j_eq / m.torque_constant_nm_per_a
    return DriveGains(
        kp_current_v_per_a=alpha_c * m.inductance_h,
        ki_current_v_per_as=alpha_c * m.resistance_ohm,
        kp_speed_a_per_radps=kp_w,
        ki_speed_a_per_rad=kp_w * alpha_s * drive.speed_integral_ratio,
        current_bandwidth_radps=alpha_c,
        speed_bandwidth_radps=alpha_s,
        inertia_per_motor_kgm2=j_eq,
    )
