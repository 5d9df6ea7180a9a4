"""Contact sequencer LeafSystem: contact flags and swing-foot targets from the footstep plan."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem

from drake_dcm.footsteps import FootstepPlan
from drake_dcm.geometry import SIDES, mean_yaw, rot_z, yaw_of
from drake_dcm.robot.plant import RobotModel
from drake_dcm.systems.plant_context import declare_plant_context
from drake_dcm.wbc.contact import ContactConfig, ContactState, advance, initial_contact_state
from drake_dcm.wbc.swing import SwingTrajectory


@dc.dataclass(frozen=True)
class ContactCommand:
    """The sequencer's state and what the WBC needs from it: the contact state, the plan it
    follows, and the heading (rad) of that plan at the current step with R_z(heading).

    The WBC samples the swing trajectory (`swing`, None in double support) at its own tick.
    """

    state: ContactState
    plan: FootstepPlan | None
    heading: float = 0.0
    R_heading: np.ndarray = dc.field(default_factory=lambda: np.eye(3))

    def __deepcopy__(self, memo) -> ContactCommand:
        return self  # immutable: Drake's copies of the abstract state can share it

    @staticmethod
    def of(state: ContactState, plan: FootstepPlan) -> ContactCommand:
        """The command of a contact state; heading = mean yaw of the feet's targets."""
        yaw = heading(plan, state.step_index)
        return ContactCommand(state, plan, yaw, rot_z(yaw))

    @property
    def contact(self) -> dict[str, bool]:
        return self.state.contact

    @property
    def swing(self) -> SwingTrajectory | None:
        return self.state.swing


def heading(plan: FootstepPlan, step_index: int) -> float:
    """Mean yaw (rad) of where both feet are or are going once step `step_index` lands."""
    i = min(step_index + 1, plan.num_steps)
    return mean_yaw(plan.foot_before_step(i, side).yaw for side in SIDES)


class ContactSequencer(LeafSystem):
    """Inputs "footstep_plan" (abstract `FootstepPlan`) and "state" (plant state).

    Abstract state: a `ContactCommand` holding the `ContactState`, advanced
    every `config.update_period` seconds (at least `period`, the control
    period) from the plan's timing and the measured sole pose
    of the swing foot (touchdown detection); an initialization event builds
    the first one from the plan. The optional input "kinematics" (the WBC's
    `WbcKinematics` of the same state) gives the sole poses; unconnected,
    they come from "state" (in a scratch plant context held in a cache
    entry). Outputs "contact_command" (that abstract state) and
    "contact_flags" (2: left, right in contact).
    """

    def __init__(self, robot: RobotModel, config: ContactConfig, period: float):
        super().__init__()
        config.validate()
        self._robot = robot
        self._config = config
        self._soles = {side: robot.sole_frame(side) for side in SIDES}
        self._plan = self.DeclareAbstractInputPort("footstep_plan", Value[object](None))
        self._state = self.DeclareVectorInputPort("state", robot.nq + robot.nv)
        self._plant_context = declare_plant_context(self, robot.plant, self._state)
        self._kinematics = self.DeclareAbstractInputPort("kinematics", Value[object](None))
        self._command = self.DeclareAbstractState(
            Value[object](ContactCommand(initial_contact_state(), None)))
        self.DeclareStateOutputPort("contact_command", self._command)
        self.DeclareVectorOutputPort(
            "contact_flags", 2, self._calc_flags,
            prerequisites_of_calc={self.abstract_state_ticket(self._command)})
        self.DeclarePeriodicUnrestrictedUpdateEvent(max(period, config.update_period), 0.0,
                                                    self._update)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._update)

    def contact_state(self, context) -> ContactState:
        return context.get_abstract_state(self._command).get_value().state

    def _measure(self, context, side: str) -> tuple[np.ndarray, float, float]:
        """Sole position (m, W), yaw (rad) and vertical velocity (m/s) of one foot."""
        if self._kinematics.HasValue(context):
            foot = self._kinematics.Eval(context).foot(side)
            return foot.p, yaw_of(foot.R), float(foot.V[5])
        ctx, frame = self._plant_context.Eval(context), self._soles[side]
        X = frame.CalcPoseInWorld(ctx).GetAsMatrix34()
        vz = frame.CalcSpatialVelocityInWorld(ctx).get_coeffs()[5]
        return X[:, 3], yaw_of(X), float(vz)

    def _update(self, context, state) -> None:
        old = context.get_abstract_state(self._command).get_value()
        plan = self._plan.Eval(context)
        new = advance(old.state, plan, context.get_time(),
                      lambda side: self._measure(context, side), self._config)
        if new is not old.state or plan is not old.plan:
            state.get_mutable_abstract_state(self._command).set_value(ContactCommand.of(new, plan))

    def _calc_flags(self, context, output) -> None:
        contact = self.contact_state(context).contact
        output.SetFromVector([float(contact[side]) for side in SIDES])
