"""The humanoid model, its plant and nominal posture."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_dcm.robot import (
    PlantConfig,
    RobotConfig,
    add_robot_plant,
    fall_reason,
    nominal_posture,
)
from drake_dcm.robot.config import REPO_ROOT
from drake_dcm.validation import ConfigError


@pytest.fixture(scope="module")
def built():
    builder = DiagramBuilder()
    robot_plant = add_robot_plant(builder, RobotConfig(), PlantConfig())
    diagram = builder.Build()
    return diagram, robot_plant


def test_committed_files_match_generator(generator):
    assert [v.name for v in generator.VARIANTS] == ["humanoid", "small_humanoid"]
    for variant in generator.VARIANTS:
        sdf = (REPO_ROOT / "models" / f"{variant.name}.sdf").read_text()
        assert sdf == generator.sdf_text(variant)
    assert (REPO_ROOT / "models" / "README.md").read_text() == generator.readme_text()


def test_size_and_dofs(built, generator):
    _, rp = built
    robot = rp.robot
    assert abs(robot.mass - 77.5) <= 0.5
    assert (robot.nq, robot.nv, robot.nu) == (39, 38, 32)
    assert rp.plant.GetFloatingBaseBodies() == {robot.pelvis.index()}
    # Standing height: the top of the head above the soles with straight legs.
    context = rp.plant.CreateDefaultContext()
    head = rp.plant.GetBodyByName("head")
    sole = rp.plant.EvalBodyPoseInWorld(context, robot.foot_body("left")).translation()
    p_top = rp.plant.EvalBodyPoseInWorld(context, head).translation()
    height = p_top[2] - (sole[2] - 0.08) + 0.19 + 0.11
    assert 1.70 <= height <= 1.85
    assert height == pytest.approx(generator.standing_height())


def test_limits_match_generator(built, generator):
    _, rp = built
    robot = rp.robot
    by_joint = {link.joint: link for link in generator.links() if link.parent}
    assert sorted(by_joint) == sorted(robot.joint_names)
    for k, name in enumerate(robot.joint_names):
        link = by_joint[name]
        assert robot.effort_limits[k] == pytest.approx(link.effort)
        qi = robot.actuated_q[k]
        assert robot.q_lower[qi] == pytest.approx(link.lower)
        assert robot.q_upper[qi] == pytest.approx(link.upper)
        assert robot.q_lower[qi] < robot.q_upper[qi]
    assert np.all(robot.effort_limits > 0)


def test_torque_driven_only(built):
    _, rp = built
    plant = rp.plant
    for k in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(plant.GetJointActuatorIndices()[k])
        assert not actuator.has_controller()
    # Every joint is actuated: no passive or welded joints besides the floating base.
    assert plant.num_actuated_dofs() == plant.num_velocities() - 6


def test_sole_corners(built):
    _, rp = built
    for side in ("left", "right"):
        corners = rp.robot.corners[side]
        assert corners.shape == (4, 3)
        np.testing.assert_allclose(corners[:, 2], 0.0, atol=1e-12)
        np.testing.assert_allclose(sorted(np.abs(corners[:, 0])), [0.125] * 4)
        np.testing.assert_allclose(sorted(np.abs(corners[:, 1])), [0.07] * 4)


def test_nominal_posture(built):
    _, rp = built
    robot = rp.robot
    plant = rp.plant
    q = nominal_posture(robot)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    np.testing.assert_allclose(plant.CalcCenterOfMassPositionInWorld(context), [0, 0, 0.925],
                               atol=1e-6)
    for side, y in (("left", 0.125), ("right", -0.125)):
        X = robot.sole_frame(side).CalcPoseInWorld(context)
        np.testing.assert_allclose(X.translation(), [0, y, 0], atol=1e-6)
        np.testing.assert_allclose(X.rotation().matrix(), np.eye(3), atol=1e-5)
    for knee in robot.config.knee_joints:
        assert q[robot.joint_q_index(knee)] > 0.3  # bent knees
    joints = q[robot.joint_q]
    assert np.all(joints >= robot.q_lower[robot.joint_q])
    assert np.all(joints <= robot.q_upper[robot.joint_q])


def test_fall_detection(built):
    diagram, rp = built
    robot = rp.robot
    plant = rp.plant
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, nominal_posture(robot))
    contacts = plant.get_contact_results_output_port().Eval(plant_context)
    assert fall_reason(robot, 0.89, contacts) == ""
    assert "pelvis" in fall_reason(robot, 0.55, contacts)
    # Lying on its back: the torso and head touch the ground.
    X = RigidTransform(RollPitchYaw(0, -np.pi / 2, 0), [0, 0, 0.095])
    plant.SetFreeBodyPose(plant_context, robot.pelvis, X)
    simulator = Simulator(diagram, context)
    simulator.AdvanceTo(0.01)
    contacts = plant.get_contact_results_output_port().Eval(plant_context)
    assert "touched the ground" in fall_reason(robot, 0.89, contacts)


def test_config_errors():
    with pytest.raises(ConfigError, match="model_path"):
        RobotConfig(model_path="models/missing.sdf").validate()
    with pytest.raises(ConfigError, match="nominal_com_height"):
        RobotConfig(nominal_com_height=5.0).validate()
    with pytest.raises(ConfigError, match=r"plant\.multibody\.time_step"):
        PlantConfig(MultibodyPlantConfig(time_step=0.0)).validate()
    with pytest.raises(ConfigError, match="discrete_contact_approximation"):
        PlantConfig(MultibodyPlantConfig(discrete_contact_approximation="tamsi")).validate()
