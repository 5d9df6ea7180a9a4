"""How a scenario's sections fit together and what each command needs of them.

The robot-fit checks (CoM height, stance width, every step and the MPC's box
within the robot's reach, the push's body), the bounds on the sampled grids,
the terrain under the feet, and `check_scenario`, which adds what a
`drake-dcm` subcommand needs. Every error is a `ConfigError` naming the field.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from drake_dcm.cop_reference import build_cop_reference
from drake_dcm.footsteps import Footstep, FootstepPlan
from drake_dcm.geometry import rot2, side_sign, wrap_angle
from drake_dcm.omega import ComHeightPlan, plan_omega
from drake_dcm.robot.config import RobotConfig, model_contents
from drake_dcm.terrain import terrain_height
from drake_dcm.validation import ConfigError

if TYPE_CHECKING:  # the schema calls these checks from its validate()
    from drake_dcm.scenario import SimulationScenario


#: commands that run the MPC whatever `mpc.enabled` says, and those that need steps
MPC_COMMANDS = ("plan", "push-sweep", "envelope")
STEP_COMMANDS = ("reference", "plan", "push-sweep")


def check_scenario(scenario: SimulationScenario, command: str,
                   run_end: float | None = None) -> None:
    """Every check of the scenario that applies to `command` (a `drake-dcm` subcommand):
    `validate()`, which covers the robot, the plan, the grids, the terrain and the push,
    then what the command needs: the MPC's reach for a command that runs the MPC (`plan`
    and `push-sweep` do whatever `mpc.enabled` says), a plan with steps, a push, a
    feasible CoM height plan, and a push that starts before the run ends (at `run_end`, s,
    when given: the file's end, before the command line's overrides)."""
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
        start = scenario.push.start(plan)
        end = scenario.run_duration(plan) if run_end is None else run_end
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
