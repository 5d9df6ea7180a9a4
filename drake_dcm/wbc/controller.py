"""The whole-body controller as pure math: state + reference -> joint torques."""

from __future__ import annotations

import numpy as np

from drake_dcm.robot.plant import RobotModel
from drake_dcm.wbc.config import WbcConfig
from drake_dcm.wbc.kinematics import KinematicsEvaluator, WbcKinematics
from drake_dcm.wbc.qp import WbcQp, WbcSolution
from drake_dcm.wbc.tasks import WbcReference, make_command


class WholeBodyControl:
    """Kinematics (one context update), task PD laws and the inverse-dynamics QP."""

    def __init__(self, robot: RobotModel, config: WbcConfig):
        config.validate()
        self.robot = robot
        self.config = config
        self.evaluator = KinematicsEvaluator(robot)
        self.qp = WbcQp(robot, config)

    def compute(self, x: np.ndarray, ref: WbcReference) -> tuple[WbcSolution, WbcKinematics]:
        """Torques for plant state x = [q; v] from a cold start (and the kinematics they were
        computed from), in a plant context of its own: for one-off solves."""
        kin = self.evaluator.evaluate(self.evaluator.at_state(x))
        return self.solve(kin, ref), kin

    def solve(self, kin: WbcKinematics, ref: WbcReference,
              active: np.ndarray | None = None) -> WbcSolution:
        """Torques for the state whose kinematics are `kin`, warm-started with the QP rows
        `active` at the previous tick (`WbcSolution.active`)."""
        return self.qp.solve(kin, make_command(self.robot, kin, ref, self.config), active)
