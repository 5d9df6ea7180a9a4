"""The planning sections of a scenario file: footstep plan, reference and MPC.

`drake_dcm.simulation.SimulationScenario` adds the robot, plant, control, run
and push sections; every command (`reference`, `plan`, `simulate`, ...) loads
that one schema with `load_simulation_scenario` and reads the sections it
needs. Unknown keys are errors.
"""

from __future__ import annotations

import dataclasses as dc
import re

from drake_dcm.footsteps import PlanConfig, WalkConfig
from drake_dcm.mpc.config import MpcConfig
from drake_dcm.reference import ReferenceConfig
from drake_dcm.validation import ConfigError, show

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
