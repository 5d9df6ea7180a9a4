"""Scenario files: one YAML schema for every command (`reference`, `plan`, `simulate`, ...).

Each command reads the sections it needs; unknown keys are errors.
"""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

from drake_dcm.footsteps import PlanConfig, WalkConfig
from drake_dcm.mpc.config import MpcConfig
from drake_dcm.reference import ReferenceConfig
from drake_dcm.validation import ConfigError, load_yaml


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


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario YAML file."""
    return load_yaml(Scenario, path)
