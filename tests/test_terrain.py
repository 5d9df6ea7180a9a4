"""Terrain boxes: configuration, heights, the plant's world geometry, falls on raised terrain."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydrake.common.value import Value
from pydrake.geometry import Box, HalfSpace
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import ContactResults
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_dcm.robot import PlantConfig, RobotConfig, add_robot_plant, fall_reason, nominal_posture
from drake_dcm.robot.fall import ground_contact_bodies, pelvis_height_above_feet
from drake_dcm.systems.fall_detector import FallDetector
from drake_dcm.terrain import TerrainBox, footprint_heights, terrain_height
from drake_dcm.validation import ConfigError
from drake_dcm.yaml_input import load_yaml

STEP = TerrainBox(center=[1.0, 0.0, 0.05], size=[1.0, 1.2, 0.1], friction=0.8)
TOP = TerrainBox(center=[1.0, 0.0, 0.15], size=[0.4, 1.2, 0.1])

nan_or_inf = st.sampled_from([math.nan, math.inf, -math.inf])
bad_values = {
    "center": st.one_of(nan_or_inf, st.floats(100.001, 1e9), st.floats(-1e9, -100.001)),
    "size": st.one_of(nan_or_inf, st.floats(-1e9, 0.0), st.floats(200.001, 1e9)),
    "yaw": st.one_of(nan_or_inf, st.floats(2 * math.pi + 1e-6, 1e6)),
    "friction": st.one_of(nan_or_inf, st.floats(-10.0, 0.0), st.floats(3.0001, 100.0)),
}
# centre and size across (x, y) and up (z): within 100 m of the origin, 10 m of the ground
ranges = {"center": (r"\[-100, 100\] m", r"\[-10, 10\] m"),
          "size": (r"\(0, 200\] m", r"\(0, 20\] m"),
          "yaw": r"\[-6.28319, 6.28319\] rad", "friction": r"\(0, 3\]"}


@given(st.sampled_from(sorted(bad_values)).flatmap(
    lambda f: st.tuples(st.just(f), bad_values[f], st.integers(0, 2))))
def test_bad_terrain_box_names_the_field_and_range(case):
    field, value, i = case
    box = TerrainBox()
    if field in ("center", "size"):
        getattr(box, field)[i] = value
        name = rf"plant\.terrain\[1\]\.{field}\[{i}\]"
    else:
        setattr(box, field, value)
        name = rf"plant\.terrain\[1\]\.{field}"
    allowed = ranges[field][i == 2] if field in ("center", "size") else ranges[field]
    with pytest.raises(ConfigError, match=rf"{name} = .*: must be in {allowed}"):
        PlantConfig(terrain=[TerrainBox(), box]).validate()


@given(st.sampled_from(["center", "size"]), st.integers(0, 6).filter(lambda n: n != 3))
def test_terrain_box_vectors_have_three_entries(field, n):
    box = TerrainBox(**{field: [0.5] * n})
    with pytest.raises(ConfigError, match=rf"plant\.terrain\[0\]\.{field} has {n} entries: "
                                          "must have 3"):
        PlantConfig(terrain=[box]).validate()


def test_terrain_from_yaml():
    plant = load_yaml(PlantConfig, text="terrain:\n"
                      "  - {center: [1.0, 0.0, 0.05], size: [1.0, 1.2, 0.1], friction: 0.8}\n"
                      "  - {center: [1.0, 0.0, 0.15], size: [0.4, 1.2, 0.1], yaw: 0.3}\n")
    assert plant.terrain[0] == STEP and plant.terrain[1].yaw == 0.3
    with pytest.raises(ConfigError, match=r"<text>: terrain\[0\]\.height: unknown key"):
        load_yaml(PlantConfig, text="terrain:\n  - {center: [0, 0, 0], height: 0.1}\n")
    with pytest.raises(ConfigError, match=r"<text>: plant\.terrain\[0\]\.size\[2\] = -0\.1 m"):
        load_yaml(PlantConfig, text="terrain:\n  - {size: [1.0, 1.0, -0.1]}\n")


def test_terrain_height_is_the_highest_top_under_a_point():
    boxes = [STEP, TOP]
    xy = np.array([[0.0, 0.0], [0.6, 0.5], [0.79, 0.0], [1.0, 0.0], [1.5, 0.0], [1.51, 0.0],
                   [1.0, 0.61]])
    np.testing.assert_allclose(terrain_height(boxes, xy), [0.0, 0.1, 0.1, 0.2, 0.1, 0.0, 0.0])
    assert terrain_height(boxes, np.array([1.0, 0.0])) == pytest.approx(0.2)
    assert terrain_height([], np.array([1.0, 0.0])) == 0.0
    # a box turned by 90 degrees: 1.2 m along world x, 1.0 m along y
    turned = TerrainBox(center=[1.0, 0.0, 0.05], size=[1.0, 1.2, 0.1], yaw=math.pi / 2)
    np.testing.assert_allclose(terrain_height([turned], np.array([[1.55, 0.0], [1.0, 0.55]])),
                               [0.1, 0.0])


def test_footprint_heights_see_an_edge_under_the_sole():
    half = (0.135, 0.08)
    assert footprint_heights([STEP], [0.8, 0.0], 0.0, half) == (0.1, 0.1)
    assert footprint_heights([STEP], [0.6, 0.0], 0.0, half) == (0.0, 0.1)  # straddles x = 0.5
    assert footprint_heights([STEP], [0.3, 0.0], 0.0, half) == (0.0, 0.0)
    # turned by 90 degrees, the same sole no longer reaches the edge
    assert footprint_heights([STEP], [0.6, 0.0], math.pi / 2, half) == (0.1, 0.1)


@pytest.fixture(scope="module")
def on_terrain():
    builder = DiagramBuilder()
    robot_plant = add_robot_plant(builder, RobotConfig(), PlantConfig(terrain=[STEP, TOP]))
    return builder.Build(), robot_plant


def test_terrain_is_collision_geometry_of_the_world(on_terrain):
    _, rp = on_terrain
    plant, inspector = rp.plant, rp.scene_graph.model_inspector()
    ids = plant.GetCollisionGeometriesForBody(plant.world_body())
    shapes = {inspector.GetName(i).split("::")[-1]: i for i in ids}
    assert sorted(shapes) == ["ground", "terrain_0", "terrain_1"]
    assert isinstance(inspector.GetShape(shapes["ground"]), HalfSpace)
    box = inspector.GetShape(shapes["terrain_0"])
    assert isinstance(box, Box) and (box.width(), box.depth(), box.height()) == (1.0, 1.2, 0.1)
    np.testing.assert_allclose(inspector.GetPoseInFrame(shapes["terrain_1"]).translation(),
                               TOP.center)
    friction = inspector.GetProximityProperties(shapes["terrain_0"]).GetProperty(
        "material", "coulomb_friction")
    assert friction.static_friction() == friction.dynamic_friction() == 0.8


def _posture_on(rp, z: float, rpy=(0.0, 0.0, 0.0), x: float = 1.0) -> np.ndarray:
    """The nominal posture with the pelvis moved to x, z up and turned by rpy (world)."""
    plant, robot = rp.plant, rp.robot
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, nominal_posture(robot))
    X = plant.EvalBodyPoseInWorld(context, robot.pelvis)
    p = X.translation() + np.array([x, 0.0, z])
    plant.SetFreeBodyPose(context, robot.pelvis,
                          RigidTransform(RollPitchYaw(*rpy).ToRotationMatrix() @ X.rotation(), p))
    return plant.GetPositions(context)


def _contacts_after(diagram, rp, q, t=0.005):
    context = diagram.CreateDefaultContext()
    plant_context = rp.plant.GetMyMutableContextFromRoot(context)
    rp.plant.SetPositions(plant_context, q)
    Simulator(diagram, context).AdvanceTo(t)
    return rp.plant.get_contact_results_output_port().Eval(plant_context)


def test_standing_on_the_top_tread_is_not_a_fall(on_terrain):
    diagram, rp = on_terrain
    contacts = _contacts_after(diagram, rp, _posture_on(rp, TOP.top))
    feet = set(rp.robot.foot_body_names.values())
    assert ground_contact_bodies(rp.robot, contacts) == feet
    assert fall_reason(rp.robot, 0.8, contacts) == ""


def test_a_body_on_a_terrain_box_is_a_fall(on_terrain):
    diagram, rp = on_terrain
    # lying on its back on the top tread (0.2 m up), well clear of the ground
    q = _posture_on(rp, TOP.top - 0.8, rpy=(0.0, -math.pi / 2, 0.0), x=1.3)
    contacts = _contacts_after(diagram, rp, q)
    touching = ground_contact_bodies(rp.robot, contacts)
    assert "torso" in touching and not touching & set(rp.robot.foot_body_names.values())
    heights = [contacts.point_pair_contact_info(i).contact_point()[2]
               for i in range(contacts.num_point_pair_contacts())]
    assert min(heights) > TOP.top - 0.01  # all on the box's top face
    assert "touched the ground" in fall_reason(rp.robot, 0.8, contacts)


def test_pelvis_height_is_measured_from_the_lower_sole():
    # one foot on a 0.12 m step, the other on the ground: the stance below counts
    assert pelvis_height_above_feet(0.9, [0.12, 0.0]) == pytest.approx(0.9)
    assert pelvis_height_above_feet(1.1, [0.2, 0.2]) == pytest.approx(0.9)
    assert pelvis_height_above_feet(0.3, [0.4, 0.5]) == pytest.approx(-0.1)


def _detector_record(rp, q):
    detector = FallDetector(rp.robot, 0.01, stop=False)
    simulator = Simulator(detector)
    context = simulator.get_mutable_context()
    detector.GetInputPort("state").FixValue(context, np.concatenate([q, np.zeros(rp.robot.nv)]))
    detector.GetInputPort("contact_results").FixValue(context, Value(ContactResults()))
    simulator.AdvanceTo(0.015)
    return detector.record(context)


def test_fall_detector_measures_the_pelvis_from_the_feet_on_raised_terrain(on_terrain):
    _, rp = on_terrain
    threshold = rp.robot.config.fall_pelvis_height
    # standing on a 0.45 m platform, or at ground level: not fallen
    assert _detector_record(rp, _posture_on(rp, 0.45)).time is None
    assert _detector_record(rp, _posture_on(rp, 0.0)).time is None
    # tipped onto its side 1 m up: the pelvis is far above z = 0.6 m but level with the soles
    q = _posture_on(rp, 1.0, rpy=(math.pi / 2, 0.0, 0.0))
    context = rp.plant.CreateDefaultContext()
    rp.plant.SetPositions(context, q)
    assert rp.plant.EvalBodyPoseInWorld(context, rp.robot.pelvis).translation()[2] > 1.0
    record = _detector_record(rp, q)
    assert record.time == pytest.approx(0.0)
    assert "above the lower sole" in record.reason
    assert float(record.reason.split()[1]) < threshold
