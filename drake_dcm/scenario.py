"""The scenario file's schema: footstep plan, reference and MPC (`Scenario`), and the
robot, plant, control, run, push and simulator sections of `SimulationScenario`.

Every command (`reference`, `plan`, `simulate`, ...) loads that one schema with
`load_simulation_scenario` and reads the sections it needs. Unknown keys are
errors; `validate()` checks every section's ranges and how the sections fit
together (`drake_dcm.scenario_checks`).
"""

from __future__ import annotations

import dataclasses as dc
import re
from collections.abc import Sequence
from pathlib import Path

from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from drake_dcm.footsteps import FootstepPlan, PlanConfig, WalkConfig
from drake_dcm.mpc.config import MpcConfig
from drake_dcm.reference import ReferenceConfig
from drake_dcm.robot import PlantConfig, RobotConfig
from drake_dcm.robot.config import load_robot_config
from drake_dcm.scenario_checks import (
    check_fits_robot,
    check_grids,
    check_scenario,
    check_terrain,
)
from drake_dcm.systems.push import PushConfig
from drake_dcm.tracker import TrackerConfig
from drake_dcm.validation import ConfigError, check_choice, check_range, show
from drake_dcm.wbc.config import WbcConfig
from drake_dcm.wbc.contact import ContactConfig
from drake_dcm.yaml_input import load_yaml, overlay_yaml

#: a scenario's name names its output files (`NAME.dot`)
NAME_PATTERN = re.compile(r"[A-Za-z0-9_\-][A-Za-z0-9_.\-]{0,99}")


@dc.dataclass
class Scenario:
    """A named experiment: the footstep plan, the reference, and the MPC."""

    name: str = "scenario"
    plan: PlanConfig = dc.field(default_factory=lambda: PlanConfig(walk=WalkConfig()))
    reference: ReferenceConfig = dc.field(default_factory=ReferenceConfig)
    mpc: MpcConfig = dc.field(default_factory=MpcConfig)

    def validate(self) -> None:
        if not isinstance(self.name, str) or not NAME_PATTERN.fullmatch(self.name):
            raise ConfigError(f"name = {show(self.name)}: must be a file name of 1 to 100 "
                              "letters, digits, '_', '-' and '.', not starting with '.'")
        self.plan.validate("plan")
        self.reference.validate("reference")
        self.mpc.validate("mpc")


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
    (`check_fits_robot`). `plant.multibody` is Drake's `MultibodyPlantConfig`
    and `simulator` Drake's `SimulatorConfig` (applied by `drake_dcm.runner`).
    """

    robot: RobotConfig | str = dc.field(default_factory=RobotConfig)
    plant: PlantConfig = dc.field(default_factory=PlantConfig)
    control: ControlConfig = dc.field(default_factory=ControlConfig)
    run: RunConfig = dc.field(default_factory=RunConfig)
    push: PushConfig | None = None
    simulator: SimulatorConfig = dc.field(default_factory=SimulatorConfig)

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
        validate_simulator(self.simulator, "simulator")
        if self.control.period < self.plant.time_step - 1e-12:
            raise ConfigError(f"control.period = {self.control.period} s: must be >= "
                              f"plant.multibody.time_step ({self.plant.time_step} s)")
        plan = self.plan.build()
        check_grids(self, plan)
        check_fits_robot(self, robot)
        check_terrain(self, plan)
        if self.push is not None:
            self.push.start(plan)  # a step of the plan

    def run_duration(self, plan: FootstepPlan) -> float:
        """Simulated seconds: `run.duration`, or the plan's end plus `run.settle_time`."""
        return self.run.duration or plan.duration + self.run.settle_time


def validate_simulator(config: SimulatorConfig, name: str = "simulator") -> None:
    """Drake's `SimulatorConfig`: a known integration scheme (the closed loop is discrete,
    so it only steps between updates), a run that starts at 0 s."""
    check_choice(f"{name}.integration_scheme", config.integration_scheme,
                 tuple(GetIntegrationSchemes()))
    check_range(f"{name}.max_step_size", config.max_step_size, 0.0, 10.0, lo_open=True, unit="s")
    check_range(f"{name}.accuracy", config.accuracy, 0.0, 1.0, lo_open=True)
    check_range(f"{name}.start_time", config.start_time, 0.0, 0.0, unit="s")
    check_range(f"{name}.target_realtime_rate", config.target_realtime_rate, 0.0, 100.0)


#: the command-line flag whose YAML is layered over a scenario file
SCENARIO_TEXT_FLAG = "--scenario-text"
#: command-line flags that stand for scenario text, layered after `--scenario-text`
SHORTHANDS = {"--no-mpc": "{mpc: {enabled: false}}", "--no-figures": "{run: {figures: false}}"}


def load_simulation_scenario(path: str | Path, command: str | None = None,
                             scenario_text: str | None = None,
                             shorthands: Sequence[str] = ()) -> SimulationScenario:
    """Load and validate a simulation scenario YAML file; with a `command`, also run
    `check_scenario` for it. The command line's overrides: `scenario_text`, a YAML mapping
    layered over the file (`--scenario-text '{run: {duration: 2}}'`, as Drake's
    `hardware_sim`), then the text of each flag in `shorthands` (`SHORTHANDS`: `--no-mpc`
    is `{mpc: {enabled: false}}`). The push must start before the run, as the file sets it,
    ends (a shorter run from the command line may stop before the push). Errors name the
    file."""
    scenario = load_yaml(SimulationScenario, path)
    file_end = scenario.run_duration(scenario.plan.build())
    where = str(path)
    if scenario_text is not None:
        scenario = overlay_yaml(scenario, scenario_text, SCENARIO_TEXT_FLAG, where)
        where = f"{path} with {SCENARIO_TEXT_FLAG}"
    for flag in shorthands:
        scenario = overlay_yaml(scenario, SHORTHANDS[flag], flag, where)
    if command is not None:
        try:
            check_scenario(scenario, command, run_end=file_end)
        except ConfigError as err:
            raise ConfigError(f"{where}: {err}") from err
    return scenario
