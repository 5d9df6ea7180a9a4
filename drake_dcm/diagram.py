"""The closed-loop diagram: footstep/DCM reference -> tracker -> WBC -> humanoid plant.

`build_diagram(scenario)` wires the systems in a `DiagramBuilder` and returns
the diagram with handles to its parts (`DiagramHandles`).

The reference source is pluggable: a `PlanSourceFactory` adds systems that
output an abstract `FootstepPlan` and an abstract `DcmReference` (the fixed
nominal plan, or the DCM-MPC's adjusted steps), and an optional
`PushSourceFactory` adds a system (given the robot and the nominal plan, for a
push timed by step phase) whose output is connected to the plant's
applied-spatial-force input.
"""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Callable

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import Diagram, DiagramBuilder, OutputPort
from pydrake.systems.primitives import ConstantValueSource, LogVectorOutput, VectorLogSink

from drake_dcm.footsteps import FootstepPlan
from drake_dcm.geometry import mean_yaw, plant_gravity
from drake_dcm.mpc.feasibility import SoleRectangle
from drake_dcm.reference import nominal_reference, plan_reference
from drake_dcm.robot import RobotModel, add_robot_plant
from drake_dcm.robot.posture import nominal_posture
from drake_dcm.scenario import SimulationScenario
from drake_dcm.systems.contact_sequencer import ContactSequencer
from drake_dcm.systems.dcm_mpc import DcmMpc
from drake_dcm.systems.dcm_tracker import DcmTracker
from drake_dcm.systems.estimator import StateEstimator
from drake_dcm.systems.fall_detector import FallDetector
from drake_dcm.systems.fixed_plan import FixedPlanSource
from drake_dcm.systems.omega_planner import OmegaPlanner
from drake_dcm.systems.push import PushSource
from drake_dcm.systems.wbc import WholeBodyController
from drake_dcm.validation import ConfigError

FALL_CHECK_PERIOD = 0.01  # s between fall checks (pelvis height and ground contacts)


@dc.dataclass
class PlanSourcePorts:
    """Output ports of the reference source: abstract `FootstepPlan` and `DcmReference`.

    `logged` names further vector ports to log, each with its logging period (s).
    """

    footstep_plan: OutputPort
    dcm_reference: OutputPort
    logged: dict[str, tuple[OutputPort, float]] = dc.field(default_factory=dict)


PlanSourceFactory = Callable[
    [DiagramBuilder, SimulationScenario, FootstepPlan, float, StateEstimator], PlanSourcePorts]
PushSourceFactory = Callable[[DiagramBuilder, RobotModel, FootstepPlan], OutputPort]


def fixed_plan_source(builder: DiagramBuilder, scenario: SimulationScenario, plan: FootstepPlan,
                      duration: float, estimator: StateEstimator) -> PlanSourcePorts:
    """The fixed-footstep source: the nominal plan and its reference, constant.

    A source that needs the robot's state (the MPC: "dcm" and "dcm_rate")
    connects to the `estimator`'s outputs.
    """
    source = builder.AddNamedSystem(
        "fixed_plan", FixedPlanSource(plan, nominal_reference(
            plan, scenario.reference, duration, plant_gravity(estimator.robot.plant))))
    return PlanSourcePorts(source.GetOutputPort("footstep_plan"),
                           source.GetOutputPort("dcm_reference"))


def mpc_plan_source(builder: DiagramBuilder, scenario: SimulationScenario, plan: FootstepPlan,
                    duration: float, estimator: StateEstimator) -> PlanSourcePorts:
    """The DCM-MPC source: the planner's plan -> OmegaPlanner and DcmMpc.

    Both update every `mpc.update_period` (0.05 s); the MPC reads the
    estimated DCM and its rate (from the WBC's planned contact force) and
    outputs the adjusted steps and the DCM reference for the tracker.
    """
    if not plan.steps:
        raise ConfigError("mpc.enabled = true: needs a plan with steps (set mpc.enabled: false "
                          "to stand)")
    period = scenario.mpc.update_period
    gravity = plant_gravity(estimator.robot.plant)
    nominal = plan_reference(plan, scenario.reference, gravity)
    planner = builder.AddNamedSystem("footstep_planner", ConstantValueSource(Value[object](plan)))
    omega = builder.AddNamedSystem("omega_planner", OmegaPlanner(
        plan, scenario.reference.com_height, period=period, omega_dt=scenario.reference.omega_dt,
        cop_config=scenario.reference.cop, gravity=gravity))
    timing = scenario.mpc.timing.enabled
    sole = (SoleRectangle.from_corners(estimator.robot.corners)
            if scenario.mpc.feasibility.cop_constraints else None)
    mpc = builder.AddNamedSystem("dcm_mpc", DcmMpc(scenario.mpc, nominal, scenario.reference.cop,
                                                   sole, omega_of=omega.plan if timing else None))
    # with timing adaptation omega follows the retimed plan (the MPC's outputs are its state)
    omega_plan = mpc.GetOutputPort("adjusted_plan") if timing else planner.get_output_port()
    builder.Connect(omega_plan, omega.GetInputPort("footstep_plan"))
    builder.Connect(planner.get_output_port(), mpc.GetInputPort("footstep_plan"))
    builder.Connect(omega.GetOutputPort("omega"), mpc.GetInputPort("omega"))
    builder.Connect(estimator.GetOutputPort("dcm"), mpc.GetInputPort("dcm"))
    builder.Connect(estimator.GetOutputPort("dcm_rate"), mpc.GetInputPort("dcm_dot"))
    return PlanSourcePorts(mpc.GetOutputPort("adjusted_plan"), mpc.GetOutputPort("dcm_reference"),
                           {"steps_adjusted": (mpc.GetOutputPort("steps"), period),
                            "mpc_stats": (mpc.GetOutputPort("mpc_stats"), period)})


@dc.dataclass
class DiagramHandles:
    """The parts of a built diagram that a run needs."""

    scenario: SimulationScenario
    plan: FootstepPlan
    duration: float
    robot: RobotModel
    plant: object
    q0: np.ndarray
    wbc: WholeBodyController
    sequencer: ContactSequencer
    fall_detector: FallDetector
    loggers: dict[str, VectorLogSink]
    mpc: DcmMpc | None


def build_diagram(scenario: SimulationScenario,
                  plan_source: PlanSourceFactory | None = None,
                  push_source: PushSourceFactory | None = None) -> tuple[Diagram, DiagramHandles]:
    """Wire the closed loop; the plant is driven only by the WBC's torques (and pushes).

    The plan source defaults to the MPC when `mpc.enabled`, else the fixed
    plan. A scenario's `push` adds a `PushSource` on its body; `push_source`
    is a hook for tests that supply their own forces (not both).
    """
    scenario.validate()
    if plan_source is None:
        plan_source = mpc_plan_source if scenario.mpc.enabled else fixed_plan_source
    if push_source is not None and scenario.push is not None:
        raise ConfigError("build_diagram: the scenario has a push; do not pass push_source too")
    plan = scenario.plan.build()
    duration = scenario.run_duration(plan)
    period = scenario.control.period
    builder = DiagramBuilder()
    robot_plant = add_robot_plant(builder, scenario.robot_config(), scenario.plant)
    robot, plant = robot_plant.robot, robot_plant.plant
    q0 = initial_posture(robot, plan)
    estimator = builder.AddNamedSystem("estimator", StateEstimator(robot, period))
    source = plan_source(builder, scenario, plan, duration, estimator)
    tracker = builder.AddNamedSystem("dcm_tracker", DcmTracker(scenario.control.tracker,
                                                               robot.mass, period))
    sequencer = builder.AddNamedSystem("contact_sequencer", ContactSequencer(
        robot, scenario.control.contact, period))
    wbc = builder.AddNamedSystem("wbc", WholeBodyController(robot, scenario.control.wbc, q0,
                                                            period))
    state = plant.get_state_output_port()
    builder.Connect(state, estimator.GetInputPort("state"))
    builder.Connect(source.dcm_reference, estimator.GetInputPort("dcm_reference"))
    builder.Connect(plant.get_contact_results_output_port(),
                    estimator.GetInputPort("contact_results"))
    builder.Connect(estimator.GetOutputPort("com"), tracker.GetInputPort("com"))
    builder.Connect(estimator.GetOutputPort("dcm"), tracker.GetInputPort("dcm"))
    builder.Connect(source.dcm_reference, tracker.GetInputPort("dcm_reference"))
    builder.Connect(source.footstep_plan, sequencer.GetInputPort("footstep_plan"))
    builder.Connect(state, sequencer.GetInputPort("state"))
    builder.Connect(state, wbc.GetInputPort("state"))
    builder.Connect(tracker.GetOutputPort("ldot_d"), wbc.GetInputPort("ldot_d"))
    builder.Connect(sequencer.GetOutputPort("contact_command"),
                    wbc.GetInputPort("contact_command"))
    builder.Connect(wbc.GetOutputPort("actuation"), plant.get_actuation_input_port())
    builder.Connect(wbc.GetOutputPort("contact_force"), estimator.GetInputPort("contact_force"))
    # one kinematics evaluation per state, shared (the WBC's output depends only on the state)
    builder.Connect(wbc.GetOutputPort("kinematics"), estimator.GetInputPort("kinematics"))
    builder.Connect(wbc.GetOutputPort("kinematics"), sequencer.GetInputPort("kinematics"))
    if isinstance(source.footstep_plan.get_system(), DcmMpc):  # the swing foot, for its reach
        builder.Connect(wbc.GetOutputPort("kinematics"),
                        source.footstep_plan.get_system().GetInputPort("kinematics"))
    fall_detector = builder.AddNamedSystem("fall_detector", FallDetector(
        robot, FALL_CHECK_PERIOD, scenario.run.stop_on_fall))
    builder.Connect(state, fall_detector.GetInputPort("state"))
    builder.Connect(plant.get_contact_results_output_port(),
                    fall_detector.GetInputPort("contact_results"))
    builder.Connect(wbc.GetOutputPort("kinematics"), fall_detector.GetInputPort("kinematics"))
    log = scenario.run.log_period
    loggers = {name: LogVectorOutput(port, builder, period)
               for name, (port, period) in source.logged.items()}
    if scenario.push is not None:
        cfg = scenario.push
        push = builder.AddNamedSystem("push", PushSource(
            robot.body(cfg.body).index(), np.array(cfg.force), cfg.start(plan), cfg.duration,
            np.array(cfg.point)))
        builder.Connect(push.GetOutputPort("spatial_forces"),
                        plant.get_applied_spatial_force_input_port())
        loggers["push_force"] = LogVectorOutput(push.GetOutputPort("push_force"), builder, log)
    elif push_source is not None:
        builder.Connect(push_source(builder, robot, plan),
                        plant.get_applied_spatial_force_input_port())
    loggers |= {
        "com": LogVectorOutput(estimator.GetOutputPort("com"), builder, log),
        "dcm": LogVectorOutput(estimator.GetOutputPort("dcm"), builder, log),
        "dcm_rate": LogVectorOutput(estimator.GetOutputPort("dcm_rate"), builder, log),
        "dcm_ref": LogVectorOutput(tracker.GetOutputPort("dcm_ref"), builder, log),
        "vrp_cmd": LogVectorOutput(tracker.GetOutputPort("vrp_cmd"), builder, log),
        "ldot_d": LogVectorOutput(tracker.GetOutputPort("ldot_d"), builder, log),
        "cop": LogVectorOutput(wbc.GetOutputPort("cop"), builder, log),
        "tau": LogVectorOutput(wbc.GetOutputPort("actuation"), builder, log),
        "solver_stats": LogVectorOutput(wbc.GetOutputPort("solver_stats"), builder, log),
        "contact": LogVectorOutput(sequencer.GetOutputPort("contact_flags"), builder, log),
        # the plant's state at the video rate (collect_log keeps q) for `drake-dcm render`
        "q_video": LogVectorOutput(state, builder, scenario.run.video_period),
    }
    diagram = builder.Build()
    diagram.set_name(scenario.name)
    mpc = source.footstep_plan.get_system()
    return diagram, DiagramHandles(scenario, plan, duration, robot, plant, q0, wbc, sequencer,
                                   fall_detector, loggers,
                                   mpc if isinstance(mpc, DcmMpc) else None)


def initial_posture(robot: RobotModel, plan: FootstepPlan) -> np.ndarray:
    """The nominal posture moved onto the plan's initial feet (their midpoint and mean yaw);
    `check_fits_robot` makes sure they stand the robot's nominal step width apart."""
    left, right = plan.initial_left, plan.initial_right
    q = nominal_posture(robot).copy()
    yaw = mean_yaw((left.yaw, right.yaw))
    X_move = RigidTransform(RotationMatrix.MakeZRotation(yaw),
                            0.5 * (left.position + right.position))
    context = robot.plant.CreateDefaultContext()
    robot.plant.SetPositions(context, q)
    X_pelvis = X_move @ robot.plant.EvalBodyPoseInWorld(context, robot.pelvis)
    robot.plant.SetFreeBodyPose(context, robot.pelvis, X_pelvis)
    return robot.plant.GetPositions(context)
