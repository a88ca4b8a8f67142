"""Design rule for the inner-loop gains from stated bandwidths (defaults in :class:`lgcf.params.DriveParams`).

Current loop (per d and q axis, after decoupling the plant is 1 / (R + L s)), designed in discrete time
(internal-model rule). Over one period Ts the plant is i(k+1) = a i(k) + b u(k), a = e^{-R Ts/L},
b = (1 - a)/R (exact for the average inverter, :mod:`lgcf.plant.motor`), and the controller's one-period
current prediction (:func:`lgcf.drive.tick.control_motor`) removes the sensor delay. The PI
u(k) = kp e(k) + ki Ts sum_{j<k} e(j) has its zero at 1 - ki Ts / kp; putting it on the plant pole a and the
closed-loop pole at e^{-alpha_c Ts} gives

    kp_i = R (1 - e^{-alpha_c Ts}) / (1 - a),   ki_i = kp_i (1 - a) / Ts,

so i(k) / i* = 1 - e^{-alpha_c k Ts}: the designed first-order loop of bandwidth alpha_c exactly, at the
samples. For Ts -> 0 these tend to the continuous kp = alpha_c L, ki = alpha_c R. alpha_c = 2 pi 300 Hz =
1885 rad/s by default: a decade below the 10 kHz sampling (kp_i = 13.9 V/A for the crane motor, so a 5 A
error still leaves voltage headroom, and 0.2 A of current noise gives about 3 V of voltage noise).

Speed loop (one per axis, its i_q* shared by the axis's motors; the axis mass is reflected to the motor
shafts and shared equally):
    J_eq = J + m r_w^2 / (r_g^2 q)                      (kg m^2 per motor)
    kp_w = alpha_s J_eq / k_t,  ki_w = kp_w alpha_s rho,  k_t = 1.5 P_n psi_f.
With an ideal current loop the open loop is alpha_s / s (1 + rho alpha_s / s): crossover near alpha_s,
PI corner rho alpha_s (rho = 0.25: phase margin 76 deg less the current loop's atan(alpha_s/alpha_c)).
alpha_s = 2 pi 10 Hz = 62.8 rad/s by default: 30 times below alpha_c and 15 times above the position PI's
4 rad/s crossover, while the 0.2 rad/s encoder speed noise gives kp_w * 0.2 A of current-reference noise.
"""

from __future__ import annotations

import math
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


def drive_gains(axis: AxisParams, drive: DriveParams, period_s: float) -> DriveGains:
    """Current and speed PI gains of one motor of ``axis`` at control period ``period_s`` (module docstring)."""
    m = axis.motor
    alpha_c = drive.current_bandwidth_radps
    alpha_s = drive.speed_bandwidth_radps
    a = math.exp(-m.resistance_ohm * period_s / m.inductance_h)
    kp_i = m.resistance_ohm * (1 - math.exp(-alpha_c * period_s)) / (1 - a)
    j_eq = inertia_per_motor_kgm2(axis)
    kp_w = alpha_s * j_eq / m.torque_constant_nm_per_a
    return DriveGains(
        kp_current_v_per_a=kp_i,
        ki_current_v_per_as=kp_i * (1 - a) / period_s,
        kp_speed_a_per_radps=kp_w,
        ki_speed_a_per_rad=kp_w * alpha_s * drive.speed_integral_ratio,
        current_bandwidth_radps=alpha_c,
        speed_bandwidth_radps=alpha_s,
        inertia_per_motor_kgm2=j_eq,
    )
