"""Quantities derived from the parameters with the paper's equations (Eq. 4-10).

Adhesion (Eq. 8) is the train formula of the paper's reference [26], valid below 50 km/h; its speed is in
**km/h** (the unit of that validity bound). With it, the crane's maximum acceleration from first principles is

    a_max = (q T_out r_g / r_w - mu m g) / m,   T_out = min(T_e, T_j)        (Eq. 9-10)

= (4 * 123 * 10 / 0.2 - 0.05 * 12000 * 9.81) / 12000 = 1.5595 m/s^2, the paper's 1.558 to 0.1 %.
The trolley's 2.608 m/s^2 cannot be obtained this way: its rated torque (37.4 N m, which equals
1.5 P_n psi_f sqrt(2) I_N, the torque at the Eq. 7 current limit) gives 1.3795 m/s^2, and even the
adhesion-limited torque T_j gives 2.450 (v in km/h) or 2.784 (v in m/s). Reaching 2.608 needs 62.0 N m per
motor, 1.66 times the rated torque. See docs/derivations.md; the controller limit keeps the paper's 2.608.
"""

from __future__ import annotations

import math

from .control import DriveParams
from .plant import AxisParams
from .schema import FacilityParams

KMH_PER_MPS = 3.6


def motor_speed_rpm(speed_mps: float, axis: AxisParams) -> float:
    """Motor speed n (rpm) at axis speed v (m/s), Eq. 4."""
    return 60 * axis.gear_ratio * speed_mps / (2 * math.pi * axis.wheel_radius_m)


def motor_speed_radps(speed_mps: float, axis: AxisParams) -> float:
    """Motor shaft speed omega_m (rad/s) at axis speed v (m/s), Eq. 5-6."""
    return axis.gear_ratio * speed_mps / axis.wheel_radius_m


def axis_speed_mps(omega_m_radps: float, axis: AxisParams) -> float:
    """Axis speed v (m/s) from motor speed omega_m (rad/s), Eq. 5-6."""
    return axis.wheel_radius_m * omega_m_radps / axis.gear_ratio


def adhesion_coefficient(speed_mps: float) -> float:
    """Wheel/rail adhesion mu_j = 0.24 + 12 / (100 + 8 v), v in km/h (Eq. 8, valid below 50 km/h)."""
    return 0.24 + 12.0 / (100.0 + 8.0 * abs(speed_mps) * KMH_PER_MPS)


def traction_torque_nm(axis: AxisParams, gravity_mps2: float = 9.81) -> float:
    """Maximum traction torque per motor before adhesion is lost, Eq. 9, at the design speed (N m)."""
    mu_j = adhesion_coefficient(axis.design_speed_mps)
    return mu_j * axis.mass_kg * gravity_mps2 * axis.wheel_radius_m / (axis.gear_ratio * axis.n_motors)


def available_torque_nm(axis: AxisParams, gravity_mps2: float = 9.81) -> float:
    """T_out = min(rated torque, traction torque), Eq. 10 (N m per motor)."""
    return min(axis.motor.rated_torque_nm, traction_torque_nm(axis, gravity_mps2))


def torque_current_limit_a(axis: AxisParams, gravity_mps2: float = 9.81) -> float:
    """The i_q (A) at which a motor gives T_out = min(T_e, T_j) of Eq. 10: T_out / k_t (84.36 A, 123 N m for
    the crane motor, below the Eq. 7 current limit's 89.10 A, 129.9 N m)."""
    return available_torque_nm(axis, gravity_mps2) / axis.motor.torque_constant_nm_per_a


def max_accel_mps2(axis: AxisParams, gravity_mps2: float = 9.81, torque_nm: float | None = None) -> float:
    """Maximum axis acceleration from T_out (Eq. 10) through the gearbox minus rolling friction (m/s^2)."""
    torque = available_torque_nm(axis, gravity_mps2) if torque_nm is None else torque_nm
    drive_force = axis.n_motors * torque * axis.gear_ratio / axis.wheel_radius_m
    return (drive_force - axis.rolling_friction * axis.mass_kg * gravity_mps2) / axis.mass_kg


def iq_limit_a(axis: AxisParams, drive: DriveParams, gravity_mps2: float = 9.81) -> float:
    """The speed PI's i_q* cap at i_d = 0 (A): the Eq. 7 current limit times ``drive.current_limit_margin``,
    and with ``drive.torque_limit = "eq10"`` also T_out / k_t of Eq. 10 (the crane's 84.4 A binds; the
    trolley's current limit is the smaller)."""
    current = drive.current_limit_margin * axis.motor.current_limit_a
    return min(current, torque_current_limit_a(axis, gravity_mps2)) if drive.torque_limit == "eq10" else current


def drive_accel_limit_mps2(axis: AxisParams, drive: DriveParams, gravity_mps2: float = 9.81) -> float:
    """Largest acceleration the drives can give the axis (m/s^2): every motor at the i_q cap
    (:func:`iq_limit_a`), minus rolling friction, over the axis mass plus the rotor inertias reflected through
    the gearbox (q J (r_g / r_w)^2). Unlike Eq. 10 it counts the rotors: crane 1.33, trolley 1.28 m/s^2 by
    default (crane 1.40 with ``torque_limit = "current"``), below the paper's 1.558 and 2.608 m/s^2."""
    m = axis.motor
    k = axis.gear_ratio / axis.wheel_radius_m
    force = axis.n_motors * m.torque_constant_nm_per_a * iq_limit_a(axis, drive, gravity_mps2) * k
    inertia = axis.mass_kg + axis.n_motors * m.inertia_kgm2 * k * k
    return (force - axis.rolling_friction * axis.mass_kg * gravity_mps2) / inertia


def back_emf_v(speed_mps: float, axis: AxisParams) -> float:
    """Phase back-EMF amplitude P_n psi_f omega_m (V) at axis speed v (m/s)."""
    return axis.motor.pole_pairs * axis.motor.flux_wb * motor_speed_radps(speed_mps, axis)


def derived_quantities(params: FacilityParams) -> dict:
    """All derived figures per axis, keyed for ``lgcf info --json`` (SI unless the key says rpm)."""
    g = params.gravity_mps2
    out = {}
    for name in ("crane", "trolley"):
        ax = params.axis(name)
        m = ax.motor
        out[name] = {
            "motor_speed_at_design_rpm": motor_speed_rpm(ax.design_speed_mps, ax),
            "motor_speed_at_design_radps": motor_speed_radps(ax.design_speed_mps, ax),
            "adhesion_coefficient": adhesion_coefficient(ax.design_speed_mps),
            "traction_torque_nm": traction_torque_nm(ax, g),
            "available_torque_nm": available_torque_nm(ax, g),
            "a_max_mps2": max_accel_mps2(ax, g),
            "a_limit_mps2": ax.accel_limit_mps2,
            "a_drive_max_mps2": drive_accel_limit_mps2(ax, params.drive, g),
            "current_limit_a": m.current_limit_a,
            "voltage_limit_v": m.voltage_limit_v,
            "back_emf_at_design_v": back_emf_v(ax.design_speed_mps, ax),
            "torque_at_current_limit_nm": m.torque_constant_nm_per_a * m.current_limit_a,
        }
    return out
