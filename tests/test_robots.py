"""Robots from configuration: the second model, loading it by name, errors of bad configs."""

from __future__ import annotations

import dataclasses as dc
import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydrake.systems.framework import DiagramBuilder

from drake_dcm.robot import PlantConfig, RobotConfig, add_robot_plant, nominal_posture
from drake_dcm.robot.config import REPO_ROOT, load_robot_config
from drake_dcm.runner import run_scenario
from drake_dcm.scenario import SimulationScenario, load_simulation_scenario
from drake_dcm.validation import ConfigError
from drake_dcm.wbc.config import WbcConfig
from drake_dcm.wbc.controller import WholeBodyControl
from drake_dcm.wbc.tasks import WbcReference
from drake_dcm.yaml_input import load_yaml

SMALL = "models/small_humanoid.yaml"
DIAGRAMS = REPO_ROOT / "diagrams"


@pytest.fixture(scope="module")
def small():
    return add_robot_plant(DiagramBuilder(), load_robot_config(SMALL), PlantConfig())


@pytest.fixture(scope="module")
def big():
    return add_robot_plant(DiagramBuilder(), RobotConfig(), PlantConfig())


# -- the second model -----------------------------------------------------------------------


def test_small_model_size_and_dofs(small, big, generator):
    robot, plant = small.robot, small.plant
    assert robot.mass == pytest.approx(40.0)
    assert (robot.nq, robot.nv, robot.nu) == (28, 27, 21)
    assert plant.num_actuated_dofs() == plant.num_velocities() - 6
    assert plant.GetFloatingBaseBodies() == {robot.pelvis.index()}
    # no neck and no wrists: the head and the hands are welded
    for joint in ("neck", "left_wrist", "right_wrist"):
        assert plant.GetJointByName(joint).type_name() == "weld"
    assert not set(robot.joint_names) & {"neck_yaw", "l_wrist_yaw", "left_wrist_yaw"}
    # clearly another robot: half the mass, other names
    assert robot.mass < 0.6 * big.robot.mass
    assert not set(robot.joint_names) - {"waist_yaw"} & set(big.robot.joint_names)
    # standing height: the top of the head above the soles, straight legs, zero configuration
    context = plant.CreateDefaultContext()
    head = plant.EvalBodyPoseInWorld(context, plant.GetBodyByName("head")).translation()
    sole = robot.sole_frame("left").CalcPoseInWorld(context).translation()
    top = head[2] + 0.75 * (0.19 + 0.11) - sole[2]
    assert top == pytest.approx(generator.standing_height(generator.SMALL_HUMANOID))
    assert 1.3 <= top <= 1.5


def test_small_model_limits_match_generator(small, generator):
    robot = small.robot
    links = generator.links(generator.SMALL_HUMANOID)
    by_joint = {link.joint: link for link in links if link.revolute}
    assert sorted(by_joint) == sorted(robot.joint_names)
    for k, name in enumerate(robot.joint_names):
        link = by_joint[name]
        qi = robot.actuated_q[k]
        assert robot.effort_limits[k] == pytest.approx(link.effort)
        assert (robot.q_lower[qi], robot.q_upper[qi]) == pytest.approx((link.lower, link.upper))
    # effort limits scale with mass x length: the knee's 300 N m becomes 112.5 N m
    assert robot.effort_limits[robot.joint_names.index("left_knee")] == pytest.approx(112.5)
    assert robot.leg_joints.sum() == 12


def test_small_model_sole_corners_from_collision_geometry(small):
    for side in ("left", "right"):
        corners = small.robot.corners[side]
        assert corners.shape == (4, 3)
        np.testing.assert_allclose(corners[:, 2], 0.0, atol=1e-12)
        np.testing.assert_allclose(np.abs(corners[:, :2]), [[0.09375, 0.0525]] * 4, atol=1e-12)


def test_small_nominal_posture(small):
    robot, plant = small.robot, small.plant
    config = robot.config
    q = nominal_posture(robot)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    np.testing.assert_allclose(plant.CalcCenterOfMassPositionInWorld(context),
                               [0, 0, config.nominal_com_height], atol=1e-6)
    for side, y in (("left", 0.095), ("right", -0.095)):
        X = robot.sole_frame(side).CalcPoseInWorld(context)
        np.testing.assert_allclose(X.translation(), [0, y, 0], atol=1e-6)
        np.testing.assert_allclose(X.rotation().matrix(), np.eye(3), atol=1e-5)
    for knee in config.knee_joints:
        assert q[robot.joint_q_index(knee)] > 0.5
    joints = q[robot.joint_q]
    assert np.all(joints >= robot.q_lower[robot.joint_q])
    assert np.all(joints <= robot.q_upper[robot.joint_q])
    pelvis = plant.EvalBodyPoseInWorld(context, robot.pelvis).translation()[2]
    assert config.fall_pelvis_height < pelvis < config.nominal_com_height


@pytest.mark.parametrize("which", ["big", "small"])
def test_gyration_radius_matches_the_model(which, request):
    """The configured radius is within 25% of the RMS radius of gyration of the model (nominal
    posture, about the CoM)."""
    rp = request.getfixturevalue(which)
    robot, plant = rp.robot, rp.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, nominal_posture(robot))
    com = plant.CalcCenterOfMassPositionInWorld(context)
    inertia = plant.CalcSpatialInertia(context, plant.world_frame(),
                                       plant.GetBodyIndices(robot.model_instance))
    I_com = inertia.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
    rms = np.sqrt(np.trace(I_com) / (3 * robot.mass))
    assert 0.75 <= robot.config.gyration_radius / rms <= 1.25


def test_small_wbc_holds_its_weight(small):
    """One QP at the nominal posture in double support: the corner forces carry m g, and the
    torques are within the (smaller) limits."""
    robot = small.robot
    q = nominal_posture(robot)
    control = WholeBodyControl(robot, WbcConfig())
    ref = WbcReference(np.zeros(3), {"left": True, "right": True}, {}, np.eye(3), np.eye(3),
                       q[robot.joint_q])
    solution, _ = control.compute(np.concatenate([q, np.zeros(robot.nv)]), ref)
    assert solution.success
    np.testing.assert_allclose(solution.forces.sum(axis=0), [0, 0, robot.mass * 9.81], rtol=1e-3,
                               atol=0.5)
    assert np.all(np.abs(solution.tau) <= robot.effort_limits)
    assert len(solution.tau) == 21


# -- loading a robot by configuration -------------------------------------------------------


def test_robot_config_file_and_inline_section_are_the_same_robot():
    by_file = load_simulation_scenario(DIAGRAMS / "small_walk.yaml")
    assert by_file.robot == SMALL
    text = (REPO_ROOT / SMALL).read_text()
    inline = load_yaml(SimulationScenario, text=(
        (DIAGRAMS / "small_walk.yaml").read_text().replace(f"robot: {SMALL}\n", "")
        + "robot:\n" + "".join(f"  {line}\n" for line in text.splitlines())))
    assert inline.robot == by_file.robot_config() == load_robot_config(SMALL)
    # an inline mapping replaces the default one: no joint seed of the big robot is inherited
    assert set(inline.robot.nominal_joints) == set(load_robot_config(SMALL).nominal_joints)
    assert all(name.startswith(("left_", "right_")) for name in inline.robot.nominal_joints)


def test_scenario_without_robot_walks_the_big_humanoid():
    scenario = load_simulation_scenario(DIAGRAMS / "walk_fixed.yaml")
    assert scenario.robot_config() == RobotConfig() == load_robot_config("models/humanoid.yaml")
    assert RobotConfig().model_path == "models/humanoid.sdf"


# -- bad robot configurations -----------------------------------------------------------------


@given(st.sampled_from([
    ("nominal_com_height", st.one_of(st.floats(-10, 0.299), st.floats(2.001, 10))),
    ("nominal_step_width", st.one_of(st.floats(-1, 0.049), st.floats(0.601, 5))),
    ("gyration_radius", st.one_of(st.floats(-1, 0.049), st.floats(1.001, 5))),
    ("fall_pelvis_height", st.one_of(st.floats(-1, 0.0), st.floats(0.7, 5))),
]).flatmap(lambda fs: st.tuples(st.just(fs[0]), fs[1])))
def test_out_of_range_values_name_the_field(field_value):
    field, value = field_value
    config = dc.replace(load_robot_config(SMALL), **{field: value})
    with pytest.raises(ConfigError, match=rf"robot\.{field} = "):
        config.validate()


@given(st.floats(-0.5, 0.5), st.floats(0.01, 0.3))
def test_step_width_must_lie_in_the_reach(y_min, size):
    reach = dc.replace(RobotConfig().reachability, y_min=y_min, y_max=y_min + size)
    config = dc.replace(RobotConfig(), reachability=reach)
    if reach.y_min <= config.nominal_step_width <= reach.y_max:
        config.validate()
    else:
        with pytest.raises(ConfigError, match=r"robot\.nominal_step_width = .*reachability"):
            config.validate()


@pytest.mark.parametrize("field", ["pelvis_body", "torso_body", "left_foot_body",
                                   "right_foot_body"])
def test_unknown_body_names_the_field_and_lists_the_bodies(field):
    config = dc.replace(load_robot_config(SMALL), **{field: "torso"})
    with pytest.raises(ConfigError, match=rf"robot\.{field} = 'torso': no body .*"
                                          r"small_humanoid\.sdf \(bodies: base_link, chest"):
        config.validate()


def test_sole_frames_must_exist_and_be_on_their_feet():
    config = load_robot_config(SMALL)
    with pytest.raises(ConfigError, match=r"robot\.left_sole_frame = 'l_sole': no frame"):
        dc.replace(config, left_sole_frame="l_sole").validate()
    with pytest.raises(ConfigError, match=r"robot\.left_sole_frame = 'right_sole': is on body "
                                          r"'right_foot', must be on robot\.left_foot_body"):
        dc.replace(config, left_sole_frame="right_sole").validate()
    with pytest.raises(ConfigError, match=r"robot\.right_foot_body .* must differ"):
        dc.replace(config, right_foot_body="left_foot", right_sole_frame="left_sole").validate()


def test_joint_names_and_seeds_are_checked_against_the_model():
    config = load_robot_config(SMALL)
    with pytest.raises(ConfigError, match=r"robot\.nominal_joints\[l_knee\]: no 1-DoF joint"):
        dc.replace(config, nominal_joints={"l_knee": 0.6}).validate()
    with pytest.raises(ConfigError, match=r"robot\.knee_joints\[1\]: no 1-DoF joint named 'neck'"):
        dc.replace(config, knee_joints=["left_knee", "neck"]).validate()
    with pytest.raises(ConfigError, match=r"robot\.nominal_joints\[left_knee\] = -0\.2 rad: "
                                          r"must be within the joint's limits \[0, 2\.4\]"):
        dc.replace(config, nominal_joints={"left_knee": -0.2}).validate()


def test_missing_files():
    with pytest.raises(ConfigError, match=r"robot = 'models/missing\.yaml': file not found"):
        load_yaml(SimulationScenario, text="name: x\nrobot: models/missing.yaml\n")
    with pytest.raises(ConfigError, match=r"robot\.model_path = 'models/missing\.sdf'"):
        dc.replace(load_robot_config(SMALL), model_path="models/missing.sdf").validate()


def test_unreachable_nominal_posture_names_the_nominal_values(small):
    robot = dc.replace(small.robot, config=dc.replace(small.robot.config, nominal_com_height=0.9))
    with pytest.raises(ConfigError, match=r"no nominal posture with the CoM 0\.9 m .* change "
                                          r"robot\.nominal_com_height"):
        nominal_posture(robot)
    robot = dc.replace(small.robot, config=dc.replace(small.robot.config, fall_pelvis_height=0.68))
    with pytest.raises(ConfigError, match=r"robot\.fall_pelvis_height = 0\.68 m: must be below "
                                          r"the pelvis height of the nominal posture \(0\.66"):
        nominal_posture(robot)


# -- scenarios that do not fit their robot ------------------------------------------------------


def _small_scenario(**sections) -> str:
    """small_walk.yaml with some top-level sections replaced (YAML text of each)."""
    text = (DIAGRAMS / "small_walk.yaml").read_text()
    data = load_yaml(SimulationScenario, text=text)
    assert data.robot == SMALL
    lines = [line for line in text.splitlines() if not line.startswith("#")]
    out, skip = [], False
    for line in lines:
        key = line.split(":")[0] if line and not line.startswith(" ") else None
        if key is not None:
            skip = key in sections
        if not skip:
            out.append(line)
    return "\n".join(out + [f"{key}:\n{value}" for key, value in sections.items()]) + "\n"


@pytest.mark.parametrize("sections, message", [
    ({"reference": "  com_height: 0.925\n"},
     r"reference\.com_height = 0\.925 m: must equal robot \(models/small_humanoid\.yaml\)\."
     r"nominal_com_height \(0\.7 m\)"),
    ({"plan": "  walk: {num_steps: 6, step_length: 0.15, step_width: 0.25}\n"},
     r"plan\.walk\.step_width: the initial feet are 0\.250 m apart: must match robot "
     r"\(models/small_humanoid\.yaml\)\.nominal_step_width \(0\.19 m\)"),
    ({"plan": "  walk: {num_steps: 6, step_length: 0.35, step_width: 0.19}\n"},
     r"plan step 1 \(left\) lands at x = 0\.350 m, y = 0\.190 m, yaw = 0\.000 rad from the "
     r"foot it steps from: must be within robot \(models/small_humanoid\.yaml\)\.reachability"),
    ({"mpc": "  reachability: {x_min: -0.2, x_max: 0.4, y_min: 0.175, y_max: 0.35}\n"},
     r"mpc\.reachability\.x_min = -0\.2: must be >= robot \(models/small_humanoid\.yaml\)\."
     r"reachability\.x_min \(-0\.15\), the robot's reach"),
    ({"push": "  {force: [0, 100, 0], step: 3, body: torso}\n"},
     r"push\.body = 'torso': no body of that name in models/small_humanoid\.sdf \(bodies: "
     r"base_link, chest"),
])
def test_scenario_must_fit_its_robot(sections, message):
    with pytest.raises(ConfigError, match=message):
        load_yaml(SimulationScenario, text=_small_scenario(**sections))


def test_mpc_box_is_not_checked_without_the_mpc():
    text = _small_scenario(mpc="  enabled: false\n")
    scenario = load_yaml(SimulationScenario, text=text)
    assert not scenario.mpc.enabled and scenario.mpc.reachability.x_max == 0.4


# -- the small humanoid walking ---------------------------------------------------------------


def _run(name: str, out, mpc: bool = True) -> dict:
    scenario = load_simulation_scenario(DIAGRAMS / f"{name}.yaml")
    scenario.mpc.enabled = mpc
    scenario.run.figures = False
    summary = run_scenario(scenario, out, progress=False)
    assert json.loads((out / "summary.json").read_text()) == summary
    assert (summary["robot_model"], summary["robot_mass_kg"]) == ("models/small_humanoid.sdf", 40.0)
    assert (summary["nq"], summary["nv"]) == (28, 27)
    return summary


def test_small_walk_with_the_mpc(tmp_path):
    summary = _run("small_walk", tmp_path)
    assert not summary["fell"], summary["fall_reason"]
    assert summary["steps_taken"] == summary["steps_planned"] == 6
    assert max(summary["touchdown_errors_m"]) < 0.01
    assert summary["dcm_error_vs_tracker_m"]["rms"] < 0.03
    assert summary["wbc_failures"] == summary["mpc_failures"] == 0
    assert summary["mpc_updates"] == summary["mpc_expected_updates"]
    log = np.load(tmp_path / "log.npz")
    assert log["tau"].shape[1] == 21
    assert log["com"][-1, 0] == pytest.approx(0.75, abs=0.03)  # five 0.15 m steps ahead
    assert log["com"][-1, 2] == pytest.approx(0.70, abs=0.01)


def test_small_push_steps_outward_with_the_mpc(tmp_path):
    summary = _run("small_push", tmp_path)
    assert not summary["fell"], summary["fall_reason"]
    assert summary["steps_taken"] == 6 and summary["wbc_failures"] == 0
    assert summary["push"]["force_N"] == [0.0, 120.0, 0.0] and summary["push"]["body"] == "chest"
    assert summary["step_adjustments"][2]["outward"] > 0.05  # the pushed step lands outward
    assert max(summary["touchdown_errors_vs_nominal_m"][4:]) < 0.03


@pytest.mark.slow
def test_small_walk_on_fixed_footsteps(tmp_path):
    summary = _run("small_walk", tmp_path, mpc=False)
    assert not summary["fell"] and summary["steps_taken"] == 6
    assert max(summary["touchdown_errors_vs_nominal_m"]) < 0.01
    assert summary["dcm_error_vs_tracker_m"]["rms"] < 0.03 and summary["wbc_failures"] == 0


@pytest.mark.slow
def test_small_push_topples_fixed_footsteps(tmp_path):
    summary = _run("small_push", tmp_path, mpc=False)
    assert summary["fell"] and summary["steps_taken"] < 6
