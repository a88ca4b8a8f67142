"""Drive faults (:mod:`.faults`) on the drive kernel's inputs (:mod:`lgcf.sim.drive_kernel`), during the run.

At every start and end of a drive fault the closed loop sets the inputs from all the drive faults active
then (:func:`lgcf.safety.faults.apply_drive_faults`): the graded inputs (bus voltage, encoder noise,
adhesion, wheel radius) from their values without faults, then each active fault's effect here (factors
multiply, offsets add); a lost part (encoder, motor, scale) stays lost to the end of the run, its flag
cleared by its fault and never restored (the drive's own trip, an axis with no encoder left, clears
``motor_enable`` too).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..params import FacilityParams
from ..params.schema import RAILS
from ..plant import bridge as br

# the inputs drive faults grade and the closed loop restores before composing them
GRADED = ("bus_voltage_v", "encoder_angle_noise_rad", "encoder_speed_noise_radps", "adhesion_scale", "wheel_k")


@dataclass(frozen=True)
class DriveInputs:
    """What drive faults edit: named views of the drive kernel's arrays (built by
    :func:`lgcf.sim.closed_loop.drive_inputs` before any fault acts; writing a view writes the kernel's array).

    Per motor the flags ``motor_enable`` (1 running, 0 gated off) and ``encoder_valid`` (1 working, 0 lost),
    the graded ``bus_voltage_v`` (the plant's dc-bus voltage, V); ``encoder_angle_noise_rad`` and
    ``encoder_speed_noise_radps`` (one entry each: every encoder's noise, rad and rad/s); per kernel axis the
    flag ``scale_valid`` (1 working, 0 lost); per wheel of the planar bridge ``adhesion_scale``, ``wheel_k``
    (k = r_g / r_w, rad/m) and ``wheel_rail`` (0 left, 1 right, -1 trolley; read only), and the bridge's
    ``wheels`` and ``sides`` (layouts in :mod:`lgcf.plant.bridge`); ``motors_of(axis)`` and
    ``groups_of(axis)`` (an axis's motor rows and kernel axes). ``nominal`` holds the :data:`GRADED` inputs'
    values at construction (no fault acting).
    """

    motor_enable: np.ndarray
    encoder_valid: np.ndarray
    bus_voltage_v: np.ndarray
    encoder_angle_noise_rad: np.ndarray
    encoder_speed_noise_radps: np.ndarray
    scale_valid: np.ndarray
    wheels: np.ndarray
    sides: np.ndarray
    motors_of: Callable
    groups_of: Callable
    nominal: dict = field(init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "nominal", {name: getattr(self, name).copy() for name in GRADED})

    @property
    def adhesion_scale(self) -> np.ndarray:
        return self.wheels[:, br.WH_ADH_SCALE]

    @property
    def wheel_k(self) -> np.ndarray:
        return self.wheels[:, br.WH_K]

    @property
    def wheel_rail(self) -> np.ndarray:
        return self.wheels[:, br.WH_RAIL]


def keep_rolling(drive: DriveInputs, k_before: np.ndarray) -> None:
    """A rolling wheel (not slipping) whose k changed from ``k_before`` keeps rolling with its side: its
    shaft speed k x the side's speed."""
    rolling = np.flatnonzero((drive.wheel_k != k_before) & (drive.wheels[:, br.WH_SLIP] == 0.0))
    sides = drive.wheels[rolling, br.WH_SIDE].astype(int)
    drive.wheels[rolling, br.WH_OMEGA] = drive.wheel_k[rolling] * drive.sides[sides, br.SD_SPEED]


def encoder_burst(drive: DriveInputs, params: FacilityParams, f) -> None:
    """Every encoder's angle and speed noise x factor."""
    drive.encoder_angle_noise_rad[:] *= f.factor
    drive.encoder_speed_noise_radps[:] *= f.factor


def encoder_loss(drive: DriveInputs, params: FacilityParams, f) -> None:
    """That motor's encoder lost."""
    drive.encoder_valid[drive.motors_of(f.axis)[f.motor]] = 0.0


def motor_failure(drive: DriveInputs, params: FacilityParams, f) -> None:
    """That motor gated off: zero torque."""
    drive.motor_enable[drive.motors_of(f.axis)[f.motor]] = 0.0


def bus_sag(drive: DriveInputs, params: FacilityParams, f) -> None:
    """Every drive's dc-bus voltage x (1 - fraction)."""
    drive.bus_voltage_v[:] *= 1.0 - f.fraction


def adhesion_drop(drive: DriveInputs, params: FacilityParams, f) -> None:
    """The adhesion of the crane's wheels on that rail x (1 - fraction)."""
    on_rail = np.flatnonzero(drive.wheel_rail == RAILS.index(f.rail))
    drive.wheels[on_rail, br.WH_ADH_SCALE] *= 1.0 - f.fraction


def wheel_diameter(drive: DriveInputs, params: FacilityParams, f) -> None:
    """That motor's wheel's radius + offset_m / 2 (its k = r_g / r_w)."""
    m = drive.motors_of(f.axis)[f.motor]
    gear = params.plant_params().axis(f.axis).gear_ratio
    drive.wheels[m, br.WH_K] = gear / (gear / drive.wheels[m, br.WH_K] + 0.5 * f.offset_m)


def scale_loss(drive: DriveInputs, params: FacilityParams, f) -> None:
    """That rail's end-truck scale lost: it keeps its last reading."""
    drive.scale_valid[drive.groups_of("crane")[RAILS.index(f.rail)]] = 0.0
