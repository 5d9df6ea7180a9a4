"""The humanoid: configuration, plant construction, nominal posture and fall detection."""

from drake_dcm.robot.config import RobotConfig
from drake_dcm.robot.fall import fall_reason, ground_contact_bodies
from drake_dcm.robot.plant import PlantConfig, RobotModel, RobotPlant, add_robot_plant
from drake_dcm.robot.posture import nominal_posture

__all__ = [
    "PlantConfig",
    "RobotConfig",
    "RobotModel",
    "RobotPlant",
    "add_robot_plant",
    "fall_reason",
    "ground_contact_bodies",
    "nominal_posture",
]
