"""Build the humanoid's MultibodyPlant and collect the indices the controller needs."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.geometry import Box, HalfSpace, SceneGraph, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import JointActuatorIndex, ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder

from drake_dcm.geometry import SIDES
from drake_dcm.robot.config import RobotConfig
from drake_dcm.terrain import TerrainBox, validate_terrain
from drake_dcm.validation import ConfigError, check_choice, check_range


def default_multibody_config() -> MultibodyPlantConfig:
    """Drake's plant settings as drake_dcm runs them: discrete at 1 ms, SAP, point contact."""
    return MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap",
                                contact_model="point")


@dc.dataclass
class PlantConfig:
    """The plant: Drake's own `MultibodyPlantConfig` (`multibody`, discrete), the ground's
    friction, and the terrain: rigid boxes on the world body next to the ground half-space
    (stairs, platforms; see `drake_dcm.terrain`)."""

    multibody: MultibodyPlantConfig = dc.field(default_factory=default_multibody_config)
    ground_friction: float = 1.0
    terrain: list[TerrainBox] = dc.field(default_factory=list)

    @property
    def time_step(self) -> float:
        """The plant's discrete step (s)."""
        return self.multibody.time_step

    def validate(self, name: str = "plant") -> None:
        mb, field = self.multibody, f"{name}.multibody"
        check_range(f"{field}.time_step", mb.time_step, 0.0, 0.01, lo_open=True, unit="s")
        check_choice(f"{field}.discrete_contact_approximation",
                     mb.discrete_contact_approximation, ("sap", "lagged", "similar"))
        check_choice(f"{field}.contact_model", mb.contact_model, ("point",))
        check_range(f"{field}.penetration_allowance", mb.penetration_allowance, 0.0, 0.1,
                    lo_open=True, unit="m")
        check_range(f"{field}.stiction_tolerance", mb.stiction_tolerance, 0.0, 1.0,
                    lo_open=True, unit="m/s")
        check_range(f"{field}.sap_near_rigid_threshold", mb.sap_near_rigid_threshold, 0.0, 1.0)
        check_choice(f"{field}.contact_surface_representation",
                     mb.contact_surface_representation, ("polygon", "triangle"))
        check_range(f"{name}.ground_friction", self.ground_friction, 0.0, 3.0, lo_open=True)
        validate_terrain(self.terrain, f"{name}.terrain")


@dc.dataclass
class RobotModel:
    """Names, indices and constants of a finalized humanoid plant.

    Velocity layout: `v[0:3]` is the pelvis angular velocity and `v[3:6]` its
    translational velocity, both in the world frame (Drake's quaternion
    floating joint); `actuated_v` maps actuator k to its velocity index.
    Sole corner points are in the sole frame (m).
    """

    plant: MultibodyPlant
    config: RobotConfig
    model_instance: ModelInstanceIndex
    mass: float
    nq: int
    nv: int
    nu: int
    actuator_names: list[str]
    joint_names: list[str]  # joint driven by actuator k
    actuated_q: np.ndarray  # (nu,) position index of actuator k's joint
    actuated_v: np.ndarray  # (nu,) velocity index of actuator k's joint
    effort_limits: np.ndarray  # (nu,) N m
    foot_joints: dict[str, np.ndarray]  # side -> (nu,) bool: actuator k's joint moves that foot
    base_q: slice  # the pelvis's floating-base positions in q: its quaternion, then p_WP
    base_v: slice  # its velocities in v: [w_WP; v_WP] (world frame)
    joint_q: slice  # the joints' positions in q, in velocity order
    joint_v: slice  # the joints' velocities in v
    q_lower: np.ndarray  # (nq,) position limits (floating base: -inf/inf)
    q_upper: np.ndarray
    corners: dict[str, np.ndarray]  # side -> (4, 3) contact points in the sole frame
    foot_body_names: dict[str, str]
    sole_frame_names: dict[str, str]

    @property
    def leg_joints(self) -> np.ndarray:
        """(nu,) bool: actuator k's joint lies between the pelvis and a foot."""
        return np.logical_or.reduce([self.foot_joints[side] for side in SIDES])

    def sole_frame(self, side: str):
        return self.plant.GetFrameByName(self.sole_frame_names[side], self.model_instance)

    def foot_body(self, side: str):
        return self.plant.GetBodyByName(self.foot_body_names[side], self.model_instance)

    def body(self, name: str):
        return self.plant.GetBodyByName(name, self.model_instance)

    @property
    def pelvis(self):
        return self.body(self.config.pelvis_body)

    @property
    def torso(self):
        return self.body(self.config.torso_body)

    def joint_q_index(self, joint_name: str) -> int:
        return self.plant.GetJointByName(joint_name, self.model_instance).position_start()

    def foot_geometry_ids(self) -> set:
        ids = set()
        for side in SIDES:
            ids.update(self.plant.GetCollisionGeometriesForBody(self.foot_body(side)))
        return ids


@dc.dataclass
class RobotPlant:
    """What `add_robot_plant` adds to a builder."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    robot: RobotModel


def add_robot_plant(builder: DiagramBuilder, robot_config: RobotConfig,
                    plant_config: PlantConfig) -> RobotPlant:
    """Add the plant (discrete, SAP/point by default), the humanoid, a ground half-space and
    the terrain boxes, all collision geometry of the world body.

    The base is free (no weld); the plant is finalized.
    """
    robot_config.validate()
    plant_config.validate()
    plant, scene_graph = AddMultibodyPlant(plant_config.multibody, builder)
    instance = Parser(plant).AddModels(str(robot_config.resolved_model_path()))[0]
    mu = plant_config.ground_friction
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(), "ground",
                                    CoulombFriction(mu, mu))
    for i, box in enumerate(plant_config.terrain):
        X_WB = RigidTransform(RotationMatrix.MakeZRotation(box.yaw), np.asarray(box.center))
        plant.RegisterCollisionGeometry(plant.world_body(), X_WB, Box(*box.size), f"terrain_{i}",
                                        CoulombFriction(box.friction, box.friction))
    plant.Finalize()
    return RobotPlant(plant, scene_graph,
                      make_robot_model(plant, scene_graph, instance, robot_config))


def make_robot_model(plant: MultibodyPlant, scene_graph: SceneGraph, instance: ModelInstanceIndex,
                     config: RobotConfig) -> RobotModel:
    """Collect the indices and constants of a finalized plant."""
    if not plant.is_finalized():
        raise ConfigError("make_robot_model: the plant must be finalized")
    if plant.GetFloatingBaseBodies() != {plant.GetBodyByName(config.pelvis_body, instance).index()}:
        raise ConfigError(f"robot.pelvis_body = {config.pelvis_body!r}: must be the only floating "
                          "base body")
    pelvis = plant.GetBodyByName(config.pelvis_body, instance)
    if (pelvis.floating_positions_start() != 0 or pelvis.floating_velocities_start_in_v() != 0
            or not pelvis.has_quaternion_dofs()):
        raise ConfigError(f"robot.pelvis_body = {config.pelvis_body!r}: its quaternion floating "
                          "base must lead q and v")
    nq_base = 7  # quaternion, position
    actuators = [plant.get_joint_actuator(JointActuatorIndex(k))
                 for k in range(plant.num_actuators())]
    joints = [a.joint() for a in actuators]
    context = plant.CreateDefaultContext()
    sides = {side: config.foot_body(side) for side in SIDES}
    frames = {side: config.sole_frame(side) for side in SIDES}
    return RobotModel(
        plant=plant,
        config=config,
        model_instance=instance,
        mass=plant.CalcTotalMass(context),
        nq=plant.num_positions(),
        nv=plant.num_velocities(),
        nu=plant.num_actuators(),
        actuator_names=[a.name() for a in actuators],
        joint_names=[j.name() for j in joints],
        actuated_q=np.array([j.position_start() for j in joints]),
        actuated_v=np.array([j.velocity_start() for j in joints]),
        effort_limits=np.array([a.effort_limit() for a in actuators]),
        foot_joints={side: np.array([_moves_a_foot(plant, j.index(), instance, name)
                                     for j in joints])
                     for side, name in sides.items()},
        base_q=slice(0, nq_base),
        base_v=slice(0, 6),
        joint_q=slice(nq_base, plant.num_positions()),
        joint_v=slice(6, plant.num_velocities()),
        q_lower=plant.GetPositionLowerLimits(),
        q_upper=plant.GetPositionUpperLimits(),
        corners={side: _sole_corners(plant, scene_graph, instance, sides[side], frames[side],
                                      context)
                 for side in SIDES},
        foot_body_names=sides,
        sole_frame_names=frames,
    )


def _moves_a_foot(plant: MultibodyPlant, joint_index, instance: ModelInstanceIndex,
                  foot: str) -> bool:
    return (plant.GetBodyByName(foot, instance).index()
            in plant.GetBodiesKinematicallyAffectedBy([joint_index]))


def _sole_corners(plant: MultibodyPlant, scene_graph: SceneGraph, instance: ModelInstanceIndex,
                  body_name: str, frame_name: str, context) -> np.ndarray:
    """Lowest points of the foot's contact spheres, in the sole frame, ordered as in the model."""
    body = plant.GetBodyByName(body_name, instance)
    X_BS = plant.GetFrameByName(frame_name, instance).CalcPose(context, body.body_frame())
    inspector = scene_graph.model_inspector()
    points = []
    for geometry_id in plant.GetCollisionGeometriesForBody(body):
        shape = inspector.GetShape(geometry_id)
        if isinstance(shape, Sphere):
            p_S = X_BS.inverse() @ inspector.GetPoseInFrame(geometry_id).translation()
            points.append(p_S - np.array([0.0, 0.0, shape.radius()]))
    if len(points) < 3:
        raise ConfigError(f"robot foot body {body_name!r}: needs at least 3 contact spheres, "
                          f"found {len(points)}")
    return np.array(points)
