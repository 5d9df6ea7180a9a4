"""Fall detection: the pelvis too low above the feet, or a body other than a foot on the ground.

The ground is everything on the world body: the ground half-space and the
terrain boxes, so a knee on a stair tread is a fall like a knee on the floor.
The pelvis height is measured from the lower sole, not from z = 0, so that it
means the same on stairs and platforms as on flat ground: the lower sole is
the stance foot, or the swing foot reaching down a step; in both cases the
pelvis above it stays near the walking height. The criterion does not need
the terrain.
"""

from __future__ import annotations

from collections.abc import Sequence

from pydrake.multibody.plant import ContactResults

from drake_dcm.geometry import SIDES
from drake_dcm.robot.plant import RobotModel


def ground_contact_bodies(robot: RobotModel, contact_results: ContactResults) -> set[str]:
    """Names of the robot bodies in point contact with the world body (ground and terrain)."""
    plant = robot.plant
    world = plant.world_body().index()
    names = set()
    for i in range(contact_results.num_point_pair_contacts()):
        info = contact_results.point_pair_contact_info(i)
        a, b = info.bodyA_index(), info.bodyB_index()
        if world in (a, b):
            names.add(plant.get_body(b if a == world else a).name())
    return names


def pelvis_height_above_feet(pelvis_z: float, sole_z: Sequence[float]) -> float:
    """Pelvis height (m) above the lower of the soles (world z of each, m)."""
    return pelvis_z - min(sole_z)


def fall_reason(robot: RobotModel, pelvis_height: float, contact_results: ContactResults) -> str:
    """Why the robot counts as fallen ('' if it has not).

    `pelvis_height` (m) is measured from the lower sole (`pelvis_height_above_feet`).
    """
    if pelvis_height < robot.config.fall_pelvis_height:
        return (f"pelvis {pelvis_height:.3f} m above the lower sole, below "
                f"{robot.config.fall_pelvis_height:g} m")
    feet = {robot.foot_body_names[side] for side in SIDES}
    others = sorted(ground_contact_bodies(robot, contact_results) - feet)
    return f"{', '.join(others)} touched the ground" if others else ""
