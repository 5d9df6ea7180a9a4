"""Fall detector LeafSystem: checks the fall condition periodically and can end the run."""

from __future__ import annotations

import dataclasses as dc

from pydrake.common.value import Value
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_dcm.geometry import SIDES
from drake_dcm.robot.fall import fall_reason, pelvis_height_above_feet
from drake_dcm.robot.plant import RobotModel
from drake_dcm.systems.plant_context import declare_plant_context


@dc.dataclass(frozen=True)
class FallRecord:
    """The first fall seen: time (s) and reason; time None while standing."""

    time: float | None = None
    reason: str = ""

    def __deepcopy__(self, memo) -> FallRecord:
        return self  # immutable: Drake's copies of the abstract state can share it


class FallDetector(LeafSystem):
    """Inputs "state" (plant state) and "contact_results" (the plant's). The optional input
    "kinematics" (the WBC's `WbcKinematics` of the same state) gives the pelvis and sole
    heights; unconnected, they come from "state" (in a scratch plant context held in a
    cache entry).

    Every `period` seconds it checks the fall condition (`drake_dcm.robot.fall`:
    pelvis less than the configured height above the lower sole, or a body
    other than a foot on the ground or the terrain) and records the first
    fall in its abstract state (`FallRecord`). With `stop` the simulation
    ends at the fall.
    """

    def __init__(self, robot: RobotModel, period: float, stop: bool):
        super().__init__()
        self._robot = robot
        self._stop = stop
        self._soles = [robot.sole_frame(side) for side in SIDES]
        self._state = self.DeclareVectorInputPort("state", robot.nq + robot.nv)
        self._plant_context = declare_plant_context(self, robot.plant, self._state)
        self._contacts = self.DeclareAbstractInputPort("contact_results",
                                                       Value(ContactResults()))
        self._kinematics = self.DeclareAbstractInputPort("kinematics", Value[object](None))
        self._record = self.DeclareAbstractState(Value[object](FallRecord()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._check)

    def record(self, context) -> FallRecord:
        return context.get_abstract_state(self._record).get_value()

    def _check(self, context, state) -> EventStatus:
        if self.record(context).time is not None:
            return EventStatus.DidNothing()
        if self._kinematics.HasValue(context):
            kin = self._kinematics.Eval(context)
            pelvis_z = kin.p_pelvis[2]
            sole_z = [foot.p[2] for foot in kin.feet.values()]
        else:
            plant, plant_context = self._robot.plant, self._plant_context.Eval(context)
            pelvis_z = plant.EvalBodyPoseInWorld(plant_context,
                                                 self._robot.pelvis).translation()[2]
            sole_z = [frame.CalcPoseInWorld(plant_context).translation()[2]
                      for frame in self._soles]
        height = pelvis_height_above_feet(pelvis_z, sole_z)
        reason = fall_reason(self._robot, height, self._contacts.Eval(context))
        if not reason:
            return EventStatus.DidNothing()
        state.get_mutable_abstract_state(self._record).set_value(
            FallRecord(context.get_time(), reason))
        if self._stop:
            return EventStatus.ReachedTermination(self, f"fell: {reason}")
        return EventStatus.Succeeded()
