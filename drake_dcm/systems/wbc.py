"""Whole-body controller LeafSystem: the inverse-dynamics QP at the control rate -> torques."""

from __future__ import annotations

import time

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem

from drake_dcm.robot.plant import RobotModel
from drake_dcm.systems.plant_context import declare_plant_context
from drake_dcm.wbc.config import WbcConfig
from drake_dcm.wbc.controller import WholeBodyControl
from drake_dcm.wbc.qp import WbcSolution
from drake_dcm.wbc.stats import WbcStats
from drake_dcm.wbc.tasks import WbcReference, swing_target

# "solver_stats" entries, by index (`WbcStats`)
_FAILURES, _ITERATIONS, _TICK_S = (WbcStats.get_fields().index(name)
                                   for name in ("failures", "iterations", "tick_s"))


def planned_cop(solution: WbcSolution, corners: np.ndarray) -> np.ndarray:
    """Centre of pressure (m, world) of the QP's corner forces; NaN with no normal force."""
    fz = solution.forces[:, 2]
    total = np.add.reduce(fz)
    if total <= 1e-9:
        return np.full(3, np.nan)
    return fz.dot(corners) / total


class WholeBodyController(LeafSystem):
    """Inputs "state" (plant state), "ldot_d" (3, N) and "contact_command" (`ContactCommand`).

    Every `period` seconds it solves the QP, sampling the command's swing
    trajectory at its own tick, and holds the joint torques in its discrete
    state (zero-order hold; the plant sees them from the next step); an
    initialization event solves it once at the initial state. On a solver
    failure it keeps the previous torques and counts the failure. Outputs
    (straight from the discrete state) "actuation" (nu, N m, actuator order),
    "cop" (3, m: centre of pressure of the planned contact forces),
    "contact_force" (3, N: total planned contact force on the robot) and
    "solver_stats" (failures so far, DAQP iterations and wall time (s) of the
    last tick, including the kinematics wherever they were evaluated first).
    Output "kinematics" is the `WbcKinematics` of the current state, computed
    once per state for the QP and for any system connected to it (the
    estimator's CoM, the sequencer's sole poses), in a scratch plant context
    held in a cache entry. The QP's warm start (the rows active at the last
    tick) is discrete state too, so every context of the diagram is
    independent.
    """

    def __init__(self, robot: RobotModel, config: WbcConfig, q_nominal: np.ndarray,
                 period: float):
        super().__init__()
        self._robot = robot
        self._period = period
        self._control = WholeBodyControl(robot, config)
        self._q_joints = np.asarray(q_nominal)[robot.joint_q]  # joint positions, velocity order
        self._state = self.DeclareVectorInputPort("state", robot.nq + robot.nv)
        self._ldot = self.DeclareVectorInputPort("ldot_d", 3)
        self._command = self.DeclareAbstractInputPort("contact_command", Value[object](None))
        self._tau = self.DeclareDiscreteState(robot.nu)
        self._cop = self.DeclareDiscreteState(np.full(3, np.nan))
        self._force = self.DeclareDiscreteState(3)
        self._stats = self.DeclareDiscreteState(len(WbcStats.get_fields()))
        # the QP rows active at the last tick: their number, then their indices
        self._active = self.DeclareDiscreteState(self._control.qp.num_rows + 1)
        self._no_active = np.zeros(0, dtype=int)
        self.DeclareStateOutputPort("actuation", self._tau)
        self.DeclareStateOutputPort("cop", self._cop)
        self.DeclareStateOutputPort("contact_force", self._force)
        self.DeclareStateOutputPort("solver_stats", self._stats)
        self._plant_context = declare_plant_context(self, robot.plant, self._state)
        self._kinematics = self.DeclareAbstractOutputPort(
            "kinematics", lambda: Value[object](None), self._calc_kinematics,
            prerequisites_of_calc={self._plant_context.ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)  # torques before tick 1

    @property
    def control(self) -> WholeBodyControl:
        return self._control

    def _calc_kinematics(self, context, value) -> None:
        start = time.perf_counter()
        kin = self._control.evaluator.evaluate(self._plant_context.Eval(context))
        kin.calc_time = time.perf_counter() - start  # for "solver_stats"
        value.set_value(kin)

    def _update(self, context, discrete_state) -> None:
        kin = self._kinematics.Eval(context)
        start = time.perf_counter()
        command = self._command.Eval(context)
        swing = command.swing
        targets = {} if swing is None else {
            swing.target.side: swing_target(swing, context.get_time(), self._period)}
        R = command.R_heading
        ref = WbcReference(self._ldot.Eval(context), command.contact, targets, R, R,
                           self._q_joints)
        # The warm start: the number of rows active at the last tick, then their indices.
        previous = context.get_discrete_state(self._active).get_value()
        count = int(previous[0])
        active = self._no_active if count == 0 else previous[1:count + 1].astype(int)
        solution = self._control.solve(kin, ref, active)
        # The discrete state starts as a copy of the context's: write what changed, in place.
        stats = discrete_state.get_mutable_value(self._stats)
        if solution.success:
            discrete_state.set_value(self._tau, solution.tau)
            discrete_state.set_value(self._cop, planned_cop(solution, kin.corners))
            discrete_state.set_value(self._force, np.add.reduce(solution.forces))
        else:
            stats[_FAILURES] += 1.0
        new = len(solution.active)
        if new or count:
            rows = discrete_state.get_mutable_value(self._active)
            rows[0] = new
            rows[1:new + 1] = solution.active
        stats[_ITERATIONS] = solution.iterations
        stats[_TICK_S] = time.perf_counter() - start + kin.calc_time
