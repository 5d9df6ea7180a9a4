"""Contact sequencer LeafSystem: contact flags and swing-foot targets from the footstep plan."""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem

from drake_dcm.footsteps import FootstepPlan
from drake_dcm.robot.plant import SIDES, RobotModel
from drake_dcm.wbc.contact import ContactConfig, ContactState, advance, initial_contact_state
from drake_dcm.wbc.tasks import FootTarget


@dc.dataclass(frozen=True)
class ContactCommand:
    """For the WBC at one instant: feet in contact, the swing target, and the heading (rad)."""

    contact: dict[str, bool]
    swing: dict[str, FootTarget]
    heading: float
    step_index: int

    def __deepcopy__(self, memo) -> ContactCommand:
        return self  # immutable: Drake's copies of the output value can share it


def command_at(state: ContactState, plan: FootstepPlan, t: float) -> ContactCommand:
    """Sample the current swing (if any) at time t; heading = mean yaw of the feet's targets."""
    swing = {}
    if state.swing is not None:
        s = state.swing.sample(t)
        side = state.swing.target.side
        c, sn = math.cos(s.yaw), math.sin(s.yaw)
        swing[side] = FootTarget(p=s.p, v=s.v, a=s.a,
                                 R=np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]]),
                                 w=np.array([0.0, 0.0, s.yaw_rate]),
                                 alpha=np.array([0.0, 0.0, s.yaw_acc]))
    return ContactCommand(dict(state.contact), swing, heading(plan, state.step_index),
                          state.step_index)


def heading(plan: FootstepPlan, step_index: int) -> float:
    """Mean yaw (rad) of where both feet are or are going once step `step_index` lands."""
    i = min(step_index + 1, plan.num_steps)
    a, b = (plan.foot_before_step(i, side).yaw for side in SIDES)
    return math.atan2(math.sin(a) + math.sin(b), math.cos(a) + math.cos(b))


class ContactSequencer(LeafSystem):
    """Inputs "footstep_plan" (abstract `FootstepPlan`) and "state" (plant state).

    Abstract state: `ContactState`, advanced every `period` seconds from the
    plan's timing and the measured sole poses (touchdown detection). Outputs
    "contact_command" (abstract `ContactCommand`) and "contact_flags"
    (2: left, right in contact).
    """

    def __init__(self, robot: RobotModel, config: ContactConfig, period: float):
        super().__init__()
        config.validate()
        self._robot = robot
        self._config = config
        self._plant_context = robot.plant.CreateDefaultContext()
        self._soles = {side: robot.sole_frame(side) for side in SIDES}
        self._plan = self.DeclareAbstractInputPort("footstep_plan", Value[object](None))
        self._state = self.DeclareVectorInputPort("state", robot.nq + robot.nv)
        self._contact = self.DeclareAbstractState(Value[object](initial_contact_state()))
        self.DeclareAbstractOutputPort(
            "contact_command", lambda: Value[object](None), self._calc_command,
            prerequisites_of_calc={self.abstract_state_ticket(self._contact),
                                   self.input_port_ticket(self._plan.get_index()),
                                   self.time_ticket()})
        self.DeclareVectorOutputPort(
            "contact_flags", 2, self._calc_flags,
            prerequisites_of_calc={self.abstract_state_ticket(self._contact)})
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)

    def contact_state(self, context) -> ContactState:
        return context.get_abstract_state(self._contact).get_value()

    def _sole_poses(self, context):
        plant, ctx = self._robot.plant, self._plant_context
        plant.SetPositionsAndVelocities(ctx, self._state.Eval(context))
        poses, vz = {}, {}
        for side, frame in self._soles.items():
            X = frame.CalcPoseInWorld(ctx)
            yaw = math.atan2(X.rotation().matrix()[1, 0], X.rotation().matrix()[0, 0])
            poses[side] = (X.translation(), yaw)
            vz[side] = frame.CalcSpatialVelocityInWorld(ctx).translational()[2]
        return poses, vz

    def _update(self, context, state) -> None:
        old = self.contact_state(context)
        new = advance(old, self._plan.Eval(context), context.get_time(),
                      lambda: self._sole_poses(context), self._config)
        if new is not old:
            state.get_mutable_abstract_state(self._contact).set_value(new)

    def _calc_command(self, context, output) -> None:
        output.set_value(command_at(self.contact_state(context), self._plan.Eval(context),
                                    context.get_time()))

    def _calc_flags(self, context, output) -> None:
        contact = self.contact_state(context).contact
        output.SetFromVector([float(contact[side]) for side in SIDES])
