"""Parameters: frozen dataclasses by concern (``plant``, ``control``, ``sensing``; composed in ``schema``; Table 1,
Table 2, Eq. 34), TOML I/O and derived figures (Eq. 4-10)."""

from .base import ParameterError
from .control import (
    AxisLoopParams,
    LQIParams,
    MPCParams,
    PIParams,
    PositionLoopParams,
    PreviewParams,
    SupervisorParams,
)
from .derived import (
    adhesion_coefficient,
    available_torque_nm,
    axis_speed_mps,
    back_emf_v,
    derived_quantities,
    drive_accel_limit_mps2,
    max_accel_mps2,
    motor_speed_radps,
    motor_speed_rpm,
    traction_torque_nm,
)
from .io import load_params, save_params
from .plant import AxisParams, MotorParams, RoverParams, crane_axis, crane_motor, trolley_axis, trolley_motor
from .schema import AXES, FacilityParams, with_plant_values, with_values
from .sensing import SensorParams

__all__ = [
    "AXES", "AxisLoopParams", "AxisParams", "FacilityParams", "LQIParams", "MPCParams", "MotorParams",
    "PIParams", "ParameterError", "PositionLoopParams", "PreviewParams", "RoverParams", "SensorParams",
    "SupervisorParams", "adhesion_coefficient", "available_torque_nm", "axis_speed_mps", "back_emf_v",
    "crane_axis", "crane_motor", "derived_quantities", "drive_accel_limit_mps2", "load_params",
    "max_accel_mps2", "motor_speed_radps", "motor_speed_rpm", "save_params", "traction_torque_nm",
    "trolley_axis", "trolley_motor", "with_plant_values", "with_values",
]
