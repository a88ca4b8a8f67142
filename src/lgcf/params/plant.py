"""Parameters of the plant: motors (Table 1), axes and drive trains (Sec. 2.1), the rover and its cable
(Sec. 4.1), the crane bridge on its two rails (docs/skew.md).

All values are SI (m, s, kg, rad, V, A, N m); the only non-SI field, ``rated_speed_rpm``, is the paper's
nameplate value and is converted by :attr:`MotorParams.rated_speed_radps`. docs/limits.md gives each range's
reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..fields import choice, num, sub, vec
from .base import Params


@dataclass(frozen=True)
class MotorParams(Params):
    """One surface-mounted PMSM (Table 1). Defaults: crane motor x."""

    dc_bus_v: float = num(380.0, 10, 2000, unit="V")
    rated_current_a: float = num(63.0, 0.1, 2000, unit="A")
    inductance_h: float = num(0.0083, 1e-6, 1, unit="H")
    resistance_ohm: float = num(0.376, 1e-4, 100, unit="ohm")
    flux_wb: float = num(0.9720, 1e-3, 100, unit="Wb")
    inertia_kgm2: float = num(0.2026, 1e-6, 100, unit="kg m^2")
    pole_pairs: int = num(1, 1, 64, integer=True)
    damping_nms: float = num(0.00464, 0, 100, unit="N m s/rad")
    rated_speed_rpm: float = num(2500.0, 10, 1e5, unit="rpm")
    rated_torque_nm: float = num(123.0, 0.01, 1e5, unit="N m")

    @property
    def rated_speed_radps(self) -> float:
        """Rated mechanical speed in rad/s."""
        return self.rated_speed_rpm * 2 * math.pi / 60

    @property
    def current_limit_a(self) -> float:
        """Stator current magnitude limit sqrt(2) I_N of Eq. 7, A."""
        return math.sqrt(2) * self.rated_current_a

    @property
    def voltage_limit_v(self) -> float:
        """Stator voltage magnitude limit Udc/sqrt(3) of Eq. 7, V."""
        return self.dc_bus_v / math.sqrt(3)

    @property
    def torque_constant_nm_per_a(self) -> float:
        """k_t = 1.5 P_n psi_f, N m per A of i_q."""
        return 1.5 * self.pole_pairs * self.flux_wb


def crane_motor() -> MotorParams:
    """Table 1, motors x (1-4)."""
    return MotorParams()


def trolley_motor() -> MotorParams:
    """Table 1, motors y (1, 2)."""
    return MotorParams(
        rated_current_a=20.0, inductance_h=0.0024, resistance_ohm=0.369, flux_wb=0.8815,
        inertia_kgm2=0.0182, damping_nms=0.003, rated_torque_nm=37.4,
    )


@dataclass(frozen=True)
class AxisParams(Params):
    """One moving axis (crane = X, trolley = Y) with its drive train and controller limits (Sec. 2.1, Eq. 17-18).

    ``speed_limit_mps``, ``accel_limit_mps2`` and ``travel_m`` are the position-loop constraints of Eq. 17-18;
    they default to the paper's stated values, not to the derived ones (see :mod:`lgcf.params.derived`).
    ``travel_margin_m``: the commanded position keeps this distance from the ends of travel, so that the
    physical axis, which follows its command with the speed loop's small lag, stays inside +/- travel_m.
    """

    mass_kg: float = num(12000.0, 1, 1e10, unit="kg")
    n_motors: int = num(4, 1, 16, integer=True)
    wheel_radius_m: float = num(0.2, 0.01, 5, unit="m")
    gear_ratio: float = num(10.0, 0.1, 1000)
    rolling_friction: float = num(0.05, 0, 1)
    design_speed_mps: float = num(5.0, 0.01, 100, unit="m/s")
    travel_m: float = num(40.0, 0.1, 1000, unit="m")
    travel_margin_m: float = num(0.01, 0, 1, unit="m")
    speed_limit_mps: float = num(5.0, 0.01, 100, unit="m/s")
    accel_limit_mps2: float = num(1.558, 0.01, 100, unit="m/s^2")
    motor: MotorParams = sub(crane_motor)


def crane_axis() -> AxisParams:
    return AxisParams()


def trolley_axis() -> AxisParams:
    return AxisParams(
        mass_kg=2000.0, n_motors=2, design_speed_mps=3.5, travel_m=10.0, speed_limit_mps=3.5,
        accel_limit_mps2=2.608, motor=trolley_motor(),
    )


@dataclass(frozen=True)
class RoverParams(Params):
    """The crewed lunar rover and the cable (Sec. 4.1, Eq. 35-40)."""

    max_speed_mps: float = num(4.0, 0.01, 100, unit="m/s")
    max_accel_mps2: float = num(1.0, 0.01, 100, unit="m/s^2")
    accel_snr_db: float = num(20.0, -100, 1000, unit="dB")
    cable_height_m: float = num(10.0, 0.1, 1000, unit="m")
    mass_kg: float = num(700.0, 1, 1e5, unit="kg")
    cable_mass_kgpm: float = num(0.4, 0, 100, unit="kg/m")
    cable_damping_ratio: float = num(0.02, 0, 1, lo_open=True)
    compensated_fraction: float = num(5 / 6, 0, 1, lo_open=True)
    drawbar_pull_factor: float = num(0.8, 0, 100, lo_open=True)
    wheel_load_fraction: float = num(1 / 6, 0, 1, lo_open=True)


SYNC_SCHEMES = ("independent", "master-slave", "cross-coupled")
RAILS = ("left", "right")


@dataclass(frozen=True)
class BridgeParams(Params):
    """The crane bridge as a planar rigid body on two rails (beyond the paper; :mod:`lgcf.plant.bridge`,
    docs/skew.md).

    ``model``: ``rigid`` (the paper: one body, its motors' shafts coupled, equal loads) or ``planar`` (two
    end trucks at x_left, x_right on rails ``2 trolley.travel_m + span_clearance_m`` apart, each with half
    the crane's motors, every motor on its own wheel; the trolley one body on two wheels of its own). The
    crane axis's ``mass_kg`` is everything its motors move (the paper's gross load): the bridge's own mass
    is that minus the trolley's, its yaw inertia about the vertical ``yaw_inertia_kgm2``. ``cable_force_n``
    is the cable's pull on the trolley: not set, the compensated part of the rover's weight
    (:attr:`lgcf.params.FacilityParams.cable_force_n`, 5/6 m g = 5722 N of the 700 kg rover). Guide flanges touch
    the rail when an end truck's yaw, over its ``wheelbase_m``, closes ``flange_clearance_m``: a stiff,
    dissipative lateral contact (``flange_stiffness_n_per_m``, ``flange_damping_ns_per_m``).

    True plant only (the controllers assume nominal wheels and dry rails): the wheels' diameter offsets
    from 2 wheel_radius_m (crane: left truck's two motors, then the right's; defaults at a +/-0.5 mm
    tolerance on 400 mm, the worst sign pattern), each rail's adhesion and rolling-friction scale, and a
    patch on one rail (``patch_rail``) from ``patch_from_m`` to ``patch_to_m`` in X whose adhesion and
    rolling friction are scaled (a wet or dusty patch).

    ``sync`` chooses the crane's synchronisation: per-truck speed loops on one reference
    (``independent``, the paper's assumption), ``master-slave`` (the right truck's motors take the left
    truck's current reference: torque following) or ``cross-coupled`` (the skew measured by the two
    scales is fed back to both trucks' speed references through a PI of gain ``skew_gain_per_s`` and
    integral gain ``skew_integral_ratio`` skew_gain_per_s^2, and to their current references through a PD
    of gains ``skew_current_gain_a_per_m``, ``skew_current_damping_as_per_m``).
    """

    model: str = choice("rigid", ("rigid", "planar"))
    sync: str = choice("cross-coupled", SYNC_SCHEMES)
    span_clearance_m: float = num(2.0, 0, 100, unit="m")
    yaw_inertia_kgm2: float = num(4.0e5, 1, 1e12, unit="kg m^2")
    wheelbase_m: float = num(4.0, 0.1, 100, unit="m")
    flange_clearance_m: float = num(0.01, 1e-4, 0.5, unit="m")
    flange_stiffness_n_per_m: float = num(1e8, 1e3, 1e10, unit="N/m")
    flange_damping_ns_per_m: float = num(1e6, 0, 1e9, unit="N s/m")
    cable_force_n: float | None = num(None, 0, 1e7, unit="N", optional=True)
    crane_wheel_diameter_offsets_m: tuple = vec((5e-4, 5e-4, -5e-4, -5e-4), -0.02, 0.02, unit="m")
    trolley_wheel_diameter_offsets_m: tuple = vec((5e-4, -5e-4), -0.02, 0.02, unit="m")
    rail_adhesion_scales: tuple = vec((1.0, 1.0), 1e-3, 10)
    rail_friction_scales: tuple = vec((1.0, 1.0), 0, 10)
    patch_rail: str = choice("none", ("none", *RAILS))
    patch_from_m: float = num(-5.0, -1000, 1000, unit="m")
    patch_to_m: float = num(5.0, -1000, 1000, unit="m", lo_field="patch_from_m")
    patch_adhesion_scale: float = num(0.3, 1e-3, 10)
    patch_friction_scale: float = num(1.5, 0, 10)
    skew_gain_per_s: float = num(20.0, 0, 1000, unit="1/s")
    skew_integral_ratio: float = num(0.25, 0, 10)
    skew_current_gain_a_per_m: float = num(15000.0, 0, 1e7, unit="A/m")
    skew_current_damping_as_per_m: float = num(1500.0, 0, 1e6, unit="A s/m")

    @property
    def planar(self) -> bool:
        return self.model == "planar"
