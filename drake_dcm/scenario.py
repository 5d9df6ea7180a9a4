"""The planning sections of a scenario file: footstep plan, reference and MPC.

`drake_dcm.simulation.SimulationScenario` adds the robot, plant, control, run
and push sections; every command (`reference`, `plan`, `simulate`, ...) loads
that one schema with `load_simulation_scenario` and reads the sections it
needs. Unknown keys are errors.
"""

from __future__ import annotations

import dataclasses as dc

from drake_dcm.footsteps import PlanConfig, WalkConfig
from drake_dcm.mpc.config import MpcConfig
from drake_dcm.reference import ReferenceConfig
from drake_dcm.validation import ConfigError


@dc.dataclass
class Scenario:
    """A named experiment: the footstep plan, the reference, and the MPC."""

    name: str = "scenario"
    plan: PlanConfig = dc.field(default_factory=lambda: PlanConfig(walk=WalkConfig()))
    reference: ReferenceConfig = dc.field(default_factory=ReferenceConfig)
    mpc: MpcConfig = dc.field(default_factory=MpcConfig)

    def validate(self) -> None:
        if not self.name or any(c in self.name for c in "/\\"):
            raise ConfigError(f"name = {self.name!r}: must be a non-empty file-name-safe string")
        self.plan.validate("plan")
        self.reference.validate("reference")
        self.mpc.validate("mpc")
