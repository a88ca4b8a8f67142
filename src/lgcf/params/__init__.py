"""Parameters: frozen dataclasses (Table 1, Table 2, Eq. 34), TOML I/O and derived figures (Eq. 4-10)."""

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
from .schema import (
    AXES,
    AxisLoopParams,
    AxisParams,
    FacilityParams,
    LQIParams,
    MotorParams,
    MPCParams,
    ParameterError,
    PIParams,
    PositionLoopParams,
    PreviewParams,
    RoverParams,
    SensorParams,
    SupervisorParams,
    crane_axis,
    crane_motor,
    trolley_axis,
    trolley_motor,
    with_plant_values,
    with_values,
)

__all__ = [
    "AXES", "AxisLoopParams", "AxisParams", "FacilityParams", "LQIParams", "MPCParams", "MotorParams",
    "PIParams", "ParameterError", "PositionLoopParams", "PreviewParams", "RoverParams", "SensorParams",
    "SupervisorParams", "adhesion_coefficient", "available_torque_nm", "axis_speed_mps", "back_emf_v",
    "crane_axis", "crane_motor", "derived_quantities", "drive_accel_limit_mps2", "load_params",
    "max_accel_mps2", "motor_speed_radps", "motor_speed_rpm", "save_params", "traction_torque_nm",
    "trolley_axis", "trolley_motor", "with_plant_values", "with_values",
]
