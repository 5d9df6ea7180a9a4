"""Whole-body controller LeafSystem: the inverse-dynamics QP at the control rate -> torques."""

from __future__ import annotations

import time

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RotationMatrix
from pydrake.systems.framework import LeafSystem

from drake_dcm.robot.plant import SIDES, RobotModel
from drake_dcm.wbc.config import WbcConfig
from drake_dcm.wbc.controller import WholeBodyControl
from drake_dcm.wbc.qp import WbcSolution
from drake_dcm.wbc.tasks import WbcReference


def planned_cop(solution: WbcSolution, corners: np.ndarray) -> np.ndarray:
    """Centre of pressure (m, world) of the QP's corner forces; NaN with no normal force."""
    fz = solution.forces[:, 2]
    total = fz.sum()
    if total <= 1e-9:
        return np.full(3, np.nan)
    return fz @ corners / total


class WholeBodyController(LeafSystem):
    """Inputs "state" (plant state), "ldot_d" (3, N) and "contact_command" (`ContactCommand`).

    Every `period` seconds it solves the QP and holds the joint torques in its
    discrete state (zero-order hold; the plant sees them from the next step);
    an initialization event solves it once at the initial state.
    On a solver failure it keeps the previous torques and counts the failure.
    Outputs "actuation" (nu, N m, actuator order), "cop" (3, m: centre of
    pressure of the planned contact forces) and "solver_stats" (failures so
    far, DAQP iterations and wall time (s) of the last tick).
    """

    def __init__(self, robot: RobotModel, config: WbcConfig, q_nominal: np.ndarray,
                 period: float):
        super().__init__()
        self._robot = robot
        self._control = WholeBodyControl(robot, config)
        self._q_joints = np.asarray(q_nominal)[robot.actuated_q]
        nu = robot.nu
        self._state = self.DeclareVectorInputPort("state", robot.nq + robot.nv)
        self._ldot = self.DeclareVectorInputPort("ldot_d", 3)
        self._command = self.DeclareAbstractInputPort("contact_command", Value[object](None))
        # Discrete state: [tau (nu), cop (3), failures, iterations, tick time].
        initial = np.concatenate([np.zeros(nu), np.full(3, np.nan), np.zeros(3)])
        self._xd = self.DeclareDiscreteState(initial)
        ticket = {self.discrete_state_ticket(self._xd)}
        self.DeclareVectorOutputPort(
            "actuation", nu, lambda c, o: o.SetFromVector(self._get(c)[:nu]),
            prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort(
            "cop", 3, lambda c, o: o.SetFromVector(self._get(c)[nu:nu + 3]),
            prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort(
            "solver_stats", 3, lambda c, o: o.SetFromVector(self._get(c)[nu + 3:]),
            prerequisites_of_calc=ticket)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)  # torques before tick 1

    @property
    def control(self) -> WholeBodyControl:
        return self._control

    def _get(self, context) -> np.ndarray:
        return context.get_discrete_state(self._xd).get_value()

    def _update(self, context, discrete_state) -> None:
        start = time.perf_counter()
        nu = self._robot.nu
        x = self._state.Eval(context)
        command = self._command.Eval(context)
        R = RotationMatrix.MakeZRotation(command.heading).matrix()
        ref = WbcReference(ldot_d=self._ldot.Eval(context), contact=command.contact,
                           swing=command.swing, R_pelvis=R, R_torso=R, q_joints=self._q_joints)
        solution, kin = self._control.compute(x[:self._robot.nq], x[self._robot.nq:], ref)
        previous = self._get(context)
        out = previous.copy()
        if solution.success:
            corners = np.concatenate([kin.feet[side].corners for side in SIDES])
            out[:nu] = solution.tau
            out[nu:nu + 3] = planned_cop(solution, corners)
        else:
            out[nu + 3] += 1.0
        out[nu + 4] = solution.iterations
        out[nu + 5] = time.perf_counter() - start
        discrete_state.set_value(self._xd, out)
