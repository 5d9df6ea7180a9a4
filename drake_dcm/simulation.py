"""The closed-loop diagram: footstep/DCM reference -> tracker -> WBC -> humanoid plant.

`build_diagram(scenario)` wires the systems in a `DiagramBuilder` and returns
the diagram with handles to its parts; `run_scenario(scenario, out_dir)`
simulates it and writes `log.npz`, `summary.json` and PNG figures
(issue 4, section 6).

The reference source is pluggable: a `PlanSourceFactory` adds systems that
output an abstract `FootstepPlan` and an abstract `DcmReference` (here the
fixed nominal plan; the MPC of issue 5 outputs the adjusted steps), and an
optional `PushSourceFactory` adds a system (given the robot and the nominal
plan, for a push timed by step phase) whose output is connected to the
plant's applied-spatial-force input.
"""

from __future__ import annotations

import dataclasses as dc
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, OutputPort
from pydrake.systems.primitives import ConstantValueSource, LogVectorOutput, VectorLogSink

from drake_dcm.cop_reference import build_cop_reference
from drake_dcm.footsteps import Footstep, FootstepPlan, rot2, side_sign, wrap_angle
from drake_dcm.json_output import json_text
from drake_dcm.mpc.feasibility import SoleRectangle
from drake_dcm.omega import GRAVITY, ComHeightPlan, OmegaTrajectory, plan_omega
from drake_dcm.reference import DcmReference, plan_reference
from drake_dcm.robot import PlantConfig, RobotConfig, RobotModel, add_robot_plant
from drake_dcm.robot.config import load_robot_config, model_contents
from drake_dcm.robot.posture import nominal_posture
from drake_dcm.scenario import Scenario
from drake_dcm.systems.contact_sequencer import ContactSequencer
from drake_dcm.systems.dcm_mpc import DcmMpc
from drake_dcm.systems.dcm_tracker import DcmTracker
from drake_dcm.systems.estimator import StateEstimator
from drake_dcm.systems.fall_detector import FallDetector
from drake_dcm.systems.fixed_plan import FixedPlanSource
from drake_dcm.systems.omega_planner import OmegaPlanner
from drake_dcm.systems.push import PushConfig, PushSource
from drake_dcm.systems.wbc import WholeBodyController
from drake_dcm.terrain import terrain_height
from drake_dcm.tracker import TrackerConfig
from drake_dcm.validation import ConfigError, check_range
from drake_dcm.wbc.config import WbcConfig
from drake_dcm.wbc.contact import ContactConfig
from drake_dcm.yaml_input import load_yaml

FALL_CHECK_PERIOD = 0.01  # s between fall checks (pelvis height and ground contacts)


@dc.dataclass
class ControlConfig:
    """Control rate (s) and the settings of the tracker, WBC and contact sequencer."""

    period: float = 1e-3
    tracker: TrackerConfig = dc.field(default_factory=TrackerConfig)
    wbc: WbcConfig = dc.field(default_factory=WbcConfig)
    contact: ContactConfig = dc.field(default_factory=ContactConfig)

    def validate(self, name: str = "control") -> None:
        check_range(f"{name}.period", self.period, 1e-4, 0.02, unit="s")
        self.tracker.validate(f"{name}.tracker")
        self.wbc.validate(f"{name}.wbc")
        self.contact.validate(f"{name}.contact")


@dc.dataclass
class RunConfig:
    """How long to simulate and log.

    `duration` 0 means the plan's duration plus `settle_time`. `video_period` (s) is the
    period of the logged generalised positions that `drake-dcm render` replays.
    """

    duration: float = 0.0
    settle_time: float = 1.0
    log_period: float = 0.01
    video_period: float = 1.0 / 30.0
    stop_on_fall: bool = True
    figures: bool = True

    def validate(self, name: str = "run") -> None:
        check_range(f"{name}.duration", self.duration, 0.0, 600.0, unit="s")
        check_range(f"{name}.settle_time", self.settle_time, 0.0, 60.0, unit="s")
        check_range(f"{name}.log_period", self.log_period, 1e-3, 1.0, unit="s")
        check_range(f"{name}.video_period", self.video_period, 1e-3, 1.0, unit="s")


@dc.dataclass
class SimulationScenario(Scenario):
    """A scenario (plan, reference, reachability) plus the robot, plant, control and run.

    `robot` is a `RobotConfig` section or the path of a `RobotConfig` YAML
    file (absolute or relative to the repository root, as
    `models/small_humanoid.yaml`). The scenario must fit the robot
    (`check_fits_robot`).
    """

    robot: RobotConfig | str = dc.field(default_factory=RobotConfig)
    plant: PlantConfig = dc.field(default_factory=PlantConfig)
    control: ControlConfig = dc.field(default_factory=ControlConfig)
    run: RunConfig = dc.field(default_factory=RunConfig)
    push: PushConfig | None = None

    def robot_config(self) -> RobotConfig:
        """The robot section, or the file it names (loaded and validated)."""
        return load_robot_config(self.robot) if isinstance(self.robot, str) else self.robot

    def validate(self) -> None:
        super().validate()
        if self.push is not None:
            self.push.validate("push")
        robot = self.robot_config()
        robot.validate("robot")
        self.plant.validate("plant")
        self.control.validate("control")
        self.run.validate("run")
        if self.control.period < self.plant.time_step - 1e-12:
            raise ConfigError(f"control.period = {self.control.period} s: must be >= "
                              f"plant.time_step ({self.plant.time_step} s)")
        plan = self.plan.build()
        check_grids(self, plan)
        check_fits_robot(self, robot)
        check_terrain(self, plan)
        if self.push is not None:
            self.push.start(plan)  # a step of the plan


#: commands that run the MPC whatever `mpc.enabled` says, and those that need steps
MPC_COMMANDS = ("plan", "push-sweep", "envelope")
STEP_COMMANDS = ("reference", "plan", "push-sweep")


def check_scenario(scenario: SimulationScenario, command: str) -> None:
    """Every check of the scenario that applies to `command` (a `drake-dcm` subcommand):
    `validate()`, which covers the robot, the plan, the grids, the terrain and the push,
    then what the command needs: the MPC's reach for a command that runs the MPC (`plan`
    and `push-sweep` do whatever `mpc.enabled` says), a plan with steps, a push, a
    feasible CoM height plan, and a push that starts before the run, as the file sets it,
    ends."""
    scenario.validate()
    runs_mpc = command in MPC_COMMANDS or (command != "reference" and scenario.mpc.enabled)
    if runs_mpc:
        check_mpc_reach(scenario, scenario.robot_config())
    if (command in STEP_COMMANDS or runs_mpc) and not scenario.plan.build().steps:
        why = "the MPC adjusts steps" if runs_mpc else f"`{command}` plans a walk"
        raise ConfigError(f"plan: has no steps: {why}: give plan.walk or "
                          "plan.footsteps.steps (`simulate` with mpc.enabled: false stands)")
    if command == "push-sweep" and (scenario.push is None or not any(scenario.push.force)):
        raise ConfigError("push: push-sweep needs a scenario with a non-zero push.force")
    plan = scenario.plan.build()
    if plan.steps:
        check_height_plan(scenario, plan)
    if scenario.push is not None:
        start, end = scenario.push.start(plan), simulation_duration(scenario, plan)
        if start >= end:
            field = "push.start_time" if scenario.push.start_time is not None else "push.step"
            raise ConfigError(f"{field}: the push starts at {start:g} s: must start before the "
                              f"run ends ({end:g} s, run.duration or the plan's end plus "
                              "run.settle_time)")


def check_height_plan(scenario: SimulationScenario, plan: FootstepPlan) -> None:
    """The CoM height plan over the steps' heights must be one the feet can push: omega(t)
    is planned from it (note 2) by every command that walks."""
    fields = "plan.walk.step_heights" if scenario.plan.walk is not None else \
        "plan.footsteps.steps[].z"
    ref = scenario.reference
    try:
        plan_omega(ComHeightPlan(build_cop_reference(plan, ref.cop), ref.com_height),
                   dt=ref.omega_dt)
    except ConfigError as err:
        raise ConfigError(f"{fields} and the step timing: {err} (smaller height changes or "
                          "slower steps)") from err


#: the most samples a planning grid may have (reference, omega, one MPC window)
MAX_GRID_SAMPLES = 200_000
MAX_MPC_SAMPLES = 2_000


def check_grids(scenario: SimulationScenario, plan: FootstepPlan) -> None:
    """Bound every sampled grid before anything allocates it: the reference and omega
    grids over the plan, and one MPC window (its decision steps and the step after)."""
    duration = plan.duration
    for field, dt in (("reference.dt", scenario.reference.dt),
                      ("reference.omega_dt", scenario.reference.omega_dt)):
        if duration / dt > MAX_GRID_SAMPLES:
            raise ConfigError(f"{field} = {dt:g} s: the plan's {duration:g} s would take "
                              f"{duration / dt:.3g} samples: must be >= "
                              f"{duration / MAX_GRID_SAMPLES:.3g} s (at most "
                              f"{MAX_GRID_SAMPLES} samples)")
    longest = sorted(plan.step_durations, reverse=True)[:scenario.mpc.num_steps + 1]
    window = plan.initial_double_support_duration + math.fsum(longest)
    if window / scenario.mpc.dt > MAX_MPC_SAMPLES:
        raise ConfigError(f"mpc.dt = {scenario.mpc.dt:g} s: an MPC window of up to {window:g} s "
                          f"would take {window / scenario.mpc.dt:.3g} samples: must be >= "
                          f"{window / MAX_MPC_SAMPLES:.3g} s (at most {MAX_MPC_SAMPLES} samples)")


#: m: how far the initial soles may be from the terrain under them
STANCE_HEIGHT_TOLERANCE = 0.01
#: m: the largest height between a step and the foot it steps from
MAX_STEP_RISE = 0.5


def check_terrain(scenario: SimulationScenario, plan: FootstepPlan) -> None:
    """The initial feet must stand level on the terrain (the ground or a box's top, not
    inside a box), and no step may rise or drop more than `MAX_STEP_RISE`."""
    left, right = plan.initial_left, plan.initial_right
    field = "plan.walk.ground_z" if scenario.plan.walk is not None else \
        "plan.footsteps.initial_left/initial_right"
    if abs(left.z - right.z) > STANCE_HEIGHT_TOLERANCE:
        raise ConfigError(f"{field}: the initial feet stand at z = {left.z:g} and {right.z:g} "
                          "m: must stand level")
    for foot in (left, right):
        ground = terrain_height(scenario.plant.terrain, foot.xy)
        if abs(foot.z - ground) > STANCE_HEIGHT_TOLERANCE:
            raise ConfigError(f"{field}: the initial {foot.side} sole is at z = {foot.z:g} m, "
                              f"the terrain under it (plant.terrain and the ground) at "
                              f"{ground:g} m: must stand on it (within "
                              f"{STANCE_HEIGHT_TOLERANCE} m)")
    for i, step in enumerate(plan.steps):
        rise = step.z - plan.stance_foot(i).z
        if abs(rise) > MAX_STEP_RISE:
            raise ConfigError(f"plan step {i + 1} ({step.side}) lands {rise:g} m above the foot "
                              f"it steps from: must be within +-{MAX_STEP_RISE} m")


#: m: how far the reference's CoM height may be from the robot's nominal posture
COM_HEIGHT_TOLERANCE = 1e-3
#: m: how far the plan's initial feet may be from the robot's nominal step width
STEP_WIDTH_TOLERANCE = 1e-3


def check_fits_robot(scenario: SimulationScenario, robot: RobotConfig) -> None:
    """Raise `ConfigError` where the scenario does not fit the robot.

    The reference's CoM height and the plan's initial stance must be those of
    the robot's nominal posture (the run starts there); every nominal step,
    relative to the foot it steps from, and the MPC's reachability box (when
    the MPC is on) must lie within `robot.reachability`; a push must name a
    body of the robot.
    """
    where = f"robot ({scenario.robot})" if isinstance(scenario.robot, str) else "robot"
    if abs(scenario.reference.com_height - robot.nominal_com_height) > COM_HEIGHT_TOLERANCE:
        raise ConfigError(f"reference.com_height = {scenario.reference.com_height} m: must equal "
                          f"{where}.nominal_com_height ({robot.nominal_com_height} m), the height "
                          "of the robot's nominal posture")
    plan = scenario.plan.build()
    left, right = plan.initial_left, plan.initial_right
    width = math.hypot(left.x - right.x, left.y - right.y)
    if abs(width - robot.nominal_step_width) > STEP_WIDTH_TOLERANCE:
        field = "plan.walk.step_width" if scenario.plan.walk is not None else \
            "plan.footsteps.initial_left/initial_right"
        raise ConfigError(f"{field}: the initial feet are {width:.3f} m apart: must match "
                          f"{where}.nominal_step_width ({robot.nominal_step_width} m)")
    reach = robot.reachability
    if scenario.mpc.enabled:
        check_mpc_reach(scenario, robot)
    for i, step in enumerate(plan.steps):
        x, y, yaw = step_from_stance(plan.stance_foot(i), step)
        if not (reach.x_min - 1e-9 <= x <= reach.x_max + 1e-9
                and reach.y_min - 1e-9 <= y <= reach.y_max + 1e-9
                and reach.yaw_min - 1e-9 <= yaw <= reach.yaw_max + 1e-9):
            raise ConfigError(
                f"plan step {i + 1} ({step.side}) lands at x = {x:.3f} m, y = {y:.3f} m, yaw = "
                f"{yaw:.3f} rad from the foot it steps from: must be within {where}.reachability "
                f"(x [{reach.x_min:g}, {reach.x_max:g}] m, y [{reach.y_min:g}, {reach.y_max:g}] "
                f"m, yaw [{reach.yaw_min:g}, {reach.yaw_max:g}] rad)")
    if scenario.push is not None:
        bodies = model_contents(robot.resolved_model_path()).bodies
        if scenario.push.body not in bodies:
            raise ConfigError(f"push.body = {scenario.push.body!r}: no body of that name in "
                              f"{robot.model_path} (bodies: {', '.join(sorted(bodies))})")


def check_mpc_reach(scenario: SimulationScenario, robot: RobotConfig) -> None:
    """The MPC's reachability box must lie within the robot's reach."""
    where = f"robot ({scenario.robot})" if isinstance(scenario.robot, str) else "robot"
    box, reach = scenario.mpc.reachability, robot.reachability
    for field in ("x_min", "y_min", "yaw_min", "x_max", "y_max", "yaw_max"):
        value, limit = getattr(box, field), getattr(reach, field)
        if (value < limit - 1e-9) if field.endswith("min") else (value > limit + 1e-9):
            bound = ">=" if field.endswith("min") else "<="
            raise ConfigError(f"mpc.reachability.{field} = {value:g}: must be {bound} "
                              f"{where}.reachability.{field} ({limit:g}), the robot's reach")


def step_from_stance(stance: Footstep, step: Footstep) -> tuple[float, float, float]:
    """A step's x, y (m) and yaw (rad) in the frame of the foot it steps from, mirrored for a
    right step as the reachability region is (y > 0 away from the stance foot)."""
    xy = rot2(stance.yaw).T @ (step.xy - stance.xy)
    sign = side_sign(step.side)
    return float(xy[0]), float(sign * xy[1]), sign * wrap_angle(step.yaw - stance.yaw)


def load_simulation_scenario(path: str | Path, command: str | None = None,
                             mpc: bool | None = None,
                             duration: float | None = None) -> SimulationScenario:
    """Load and validate a simulation scenario YAML file; with a `command`, also run
    `check_scenario` for it. The command line's overrides: `mpc` sets mpc.enabled before
    the check, `duration` run.duration after it (a shorter run may stop before the push).
    Errors name the file."""
    scenario = load_yaml(SimulationScenario, path)
    if mpc is not None:
        scenario.mpc.enabled = mpc
    if command is not None:
        try:
            check_scenario(scenario, command)
        except ConfigError as err:
            raise ConfigError(f"{path}: {err}") from err
    if duration is not None:
        scenario.run.duration = check_range("--duration", duration, 0.0, 600.0, lo_open=True,
                                            unit="s")
    return scenario


# -- references ---------------------------------------------------------------------------


def standing_reference(plan: FootstepPlan, com_height: float, duration: float) -> DcmReference:
    """Constant DCM/VRP above the midpoint of the initial feet (flat ground, constant omega)."""
    mid = 0.5 * (plan.initial_left.position + plan.initial_right.position)
    dcm = mid + np.array([0.0, 0.0, com_height])
    vrp = np.tile(dcm, (2, 1))
    t = np.array([0.0, duration])
    return DcmReference(t, vrp.copy(), np.zeros((2, 3)), vrp,
                        OmegaTrajectory.constant(math.sqrt(GRAVITY / com_height), duration))


def nominal_reference(scenario: SimulationScenario, plan: FootstepPlan,
                      duration: float) -> DcmReference:
    """The plan's reverse-time DCM reference, or a standing one for a plan without steps."""
    if not plan.steps:
        return standing_reference(plan, scenario.reference.com_height, duration)
    return plan_reference(plan, scenario.reference).dcm


# -- diagram ------------------------------------------------------------------------------


@dc.dataclass
class PlanSourcePorts:
    """Output ports of the reference source: abstract `FootstepPlan` and `DcmReference`.

    `logged` names further vector ports to log, each with its logging period (s).
    """

    footstep_plan: OutputPort
    dcm_reference: OutputPort
    logged: dict[str, tuple[OutputPort, float]] = dc.field(default_factory=dict)


PlanSourceFactory = Callable[
    [DiagramBuilder, "SimulationScenario", FootstepPlan, float, StateEstimator], PlanSourcePorts]
PushSourceFactory = Callable[[DiagramBuilder, RobotModel, FootstepPlan], OutputPort]


def fixed_plan_source(builder: DiagramBuilder, scenario: SimulationScenario, plan: FootstepPlan,
                      duration: float, estimator: StateEstimator) -> PlanSourcePorts:
    """The fixed-footstep source: the nominal plan and its reference, constant.

    A source that needs the robot's state (the MPC: "dcm" and "dcm_rate")
    connects to the `estimator`'s outputs.
    """
    source = builder.AddNamedSystem(
        "fixed_plan", FixedPlanSource(plan, nominal_reference(scenario, plan, duration)))
    return PlanSourcePorts(source.GetOutputPort("footstep_plan"),
                           source.GetOutputPort("dcm_reference"))


def mpc_plan_source(builder: DiagramBuilder, scenario: SimulationScenario, plan: FootstepPlan,
                    duration: float, estimator: StateEstimator) -> PlanSourcePorts:
    """The DCM-MPC source (issue 5): the planner's plan -> OmegaPlanner and DcmMpc.

    Both update every `mpc.update_period` (0.05 s); the MPC reads the
    estimated DCM and its rate (from the WBC's planned contact force) and
    outputs the adjusted steps and the DCM reference for the tracker.
    """
    if not plan.steps:
        raise ConfigError("mpc.enabled = true: needs a plan with steps (set mpc.enabled: false "
                          "to stand)")
    period = scenario.mpc.update_period
    nominal = plan_reference(plan, scenario.reference)
    planner = builder.AddNamedSystem("footstep_planner", ConstantValueSource(Value[object](plan)))
    omega = builder.AddNamedSystem("omega_planner", OmegaPlanner(
        plan, scenario.reference.com_height, period=period, omega_dt=scenario.reference.omega_dt,
        cop_config=scenario.reference.cop))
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


def simulation_duration(scenario: SimulationScenario, plan: FootstepPlan) -> float:
    return scenario.run.duration or plan.duration + scenario.run.settle_time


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
    duration = simulation_duration(scenario, plan)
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
    yaw = math.atan2(math.sin(left.yaw) + math.sin(right.yaw),
                     math.cos(left.yaw) + math.cos(right.yaw))
    X_move = RigidTransform(RotationMatrix.MakeZRotation(yaw),
                            0.5 * (left.position + right.position))
    context = robot.plant.CreateDefaultContext()
    robot.plant.SetPositions(context, q)
    X_pelvis = X_move @ robot.plant.EvalBodyPoseInWorld(context, robot.pelvis)
    robot.plant.SetFreeBodyPose(context, robot.pelvis, X_pelvis)
    return robot.plant.GetPositions(context)


# -- running ------------------------------------------------------------------------------


def simulate(diagram: Diagram, handles: DiagramHandles, progress: bool = True) -> dict:
    """Run the diagram from the initial posture; returns the raw results."""
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    plant_context = handles.plant.GetMyMutableContextFromRoot(root)
    handles.plant.SetPositions(plant_context, handles.q0)
    simulator.Initialize()
    bar = ProgressBar(handles.duration, handles.scenario.name, enabled=progress)
    wall = time.perf_counter()
    t = 0.0
    while t < handles.duration - 1e-9:
        t = min(t + 0.1, handles.duration)
        status = simulator.AdvanceTo(t)
        bar.update(root.get_time())
        if status.reason() == status.ReturnReason.kReachedTerminationCondition:
            break
    wall = time.perf_counter() - wall
    bar.close()
    fall = handles.fall_detector.record(handles.fall_detector.GetMyContextFromRoot(root))
    return {"simulator": simulator, "context": root, "wall_time": wall,
            "t_end": root.get_time(), "fall": fall}


class ProgressBar:
    """A one-line progress bar on stderr."""

    def __init__(self, total: float, label: str, enabled: bool = True, width: int = 30):
        self.total, self.label, self.enabled, self.width = total, label, enabled, width
        self.start = time.perf_counter()

    def update(self, done: float) -> None:
        if not self.enabled:
            return
        frac = min(done / self.total, 1.0) if self.total > 0 else 1.0
        filled = round(frac * self.width)
        elapsed = time.perf_counter() - self.start
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] "
                         f"{done:6.2f}/{self.total:.2f} s sim, {elapsed:6.1f} s wall")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


#: the files `run_scenario` writes (summary.json last but for the figures)
RUN_OUTPUTS = ("summary.json", "log.npz", "signals.csv", "mpc.csv", "dcm.png", "com.png",
               "footsteps.png")


def run_scenario(scenario: SimulationScenario, out_dir: str | Path,
                 plan_source: PlanSourceFactory | None = None,
                 push_source: PushSourceFactory | None = None, progress: bool = True) -> dict:
    """Build, simulate and write `log.npz`, `summary.json` and figures; returns the summary
    as written to `summary.json` (`RunSummary.to_dict()`)."""
    from drake_dcm.sim_output import summarize, write_figures, write_log

    diagram, handles = build_diagram(scenario, plan_source, push_source)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in RUN_OUTPUTS:  # an earlier run's files must not pass for this run's
        (out / name).unlink(missing_ok=True)
    result = simulate(diagram, handles, progress)
    log = write_log(handles, result, out)
    summary = summarize(handles, result, log)
    (out / "summary.json").write_text(summary.to_json())
    if scenario.run.figures:
        write_figures(handles, log, out)
    return summary.to_dict()


def cmd_simulate(args) -> int:
    """`drake-dcm simulate FILE.yaml --out DIR [--no-mpc] [--duration S] [--no-figures]
    [--video FILE]`."""
    video = getattr(args, "video", None)
    if video:
        from drake_dcm.render import check_video_path, render_run

        check_video_path(video, "--video")
    scenario = load_simulation_scenario(
        args.file, "simulate", mpc=False if getattr(args, "no_mpc", False) else None,
        duration=getattr(args, "duration", None))
    if getattr(args, "no_figures", False):
        scenario.run.figures = False
    summary = run_scenario(scenario, args.out, progress=not getattr(args, "quiet", False))
    print(json_text(summary))
    if video:
        report = render_run(args.out, video)
        print(f"wrote {video} ({report['frames']} frames, {report['wall_s']:.1f} s)",
              file=sys.stderr)
    return 1 if summary["fell"] else 0


def add_simulate_arguments(parser) -> None:
    """Flags of `drake-dcm simulate` (for the lead's `cli.py`)."""
    parser.add_argument("file", help="scenario YAML file")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--no-mpc", action="store_true",
                        help="fixed footsteps: the baseline without the MPC (mpc.enabled: false)")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated seconds (default: the scenario's)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--video", metavar="FILE", default=None,
                        help="also render the run to FILE (.mp4 or .gif) with the defaults of "
                             "`drake-dcm render`")
    parser.set_defaults(func=cmd_simulate)
