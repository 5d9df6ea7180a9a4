"""Fall detection: the pelvis below a height, or a body other than a foot on the ground."""

from __future__ import annotations

from pydrake.multibody.plant import ContactResults

from drake_dcm.robot.plant import SIDES, RobotModel


def ground_contact_bodies(robot: RobotModel, contact_results: ContactResults) -> set[str]:
    """Names of the robot bodies in point contact with the world (ground) body."""
    plant = robot.plant
    world = plant.world_body().index()
    names = set()
    for i in range(contact_results.num_point_pair_contacts()):
        info = contact_results.point_pair_contact_info(i)
        a, b = info.bodyA_index(), info.bodyB_index()
        if world in (a, b):
            names.add(plant.get_body(b if a == world else a).name())
    return names


def fall_reason(robot: RobotModel, pelvis_height: float, contact_results: ContactResults) -> str:
    """Why the robot counts as fallen ('' if it has not): issue 4, section 6."""
    if pelvis_height < robot.config.fall_pelvis_height:
        return f"pelvis at {pelvis_height:.3f} m, below {robot.config.fall_pelvis_height:g} m"
    feet = {robot.foot_body_names[side] for side in SIDES}
    others = sorted(ground_contact_bodies(robot, contact_results) - feet)
    return f"{', '.join(others)} touched the ground" if others else ""
