"""Contact sequencing: which feet stand, which swings where, following the plan's timing.

The sequence follows the footstep plan's phases (`FootstepPlan.phases`):
at the lift-off time of step i the swing foot leaves contact and follows a
minimum-jerk swing from where it actually is to `plan.steps[i]`; the swing is
replanned whenever that target moves (the MPC adjusts steps) or its touchdown
time does (the MPC retimes the step). Touchdown is
detected: after `min_swing_fraction` of the single support, a sole whose
height is within `touchdown_height` of the target and that is not rising
counts as landed, early or late. If nothing is detected `touchdown_timeout`
seconds after the planned touchdown, contact is declared anyway.

`ContactState` is immutable; `advance` returns a new one.
"""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Callable

import numpy as np

from drake_dcm.footsteps import Footstep, FootstepPlan
from drake_dcm.geometry import SIDES
from drake_dcm.validation import check_range
from drake_dcm.wbc.swing import SwingConfig, SwingTrajectory


@dc.dataclass
class ContactConfig:
    """Touchdown detection thresholds and rate.

    The contact sequence advances every `update_period` seconds (at least
    the control period): a lift-off or touchdown takes effect up to that
    much later than it would at the control rate, while the WBC still
    samples the swing trajectory at every control tick.
    """

    touchdown_height: float = 0.0015  # m above the target height
    min_swing_fraction: float = 0.6  # of single support before touchdown can be detected
    touchdown_timeout: float = 0.15  # s after the planned touchdown
    target_tolerance: float = 1e-4  # m, rad: a target that moves more is replanned
    update_period: float = 0.002  # s
    swing: SwingConfig = dc.field(default_factory=SwingConfig)

    def validate(self, name: str = "contact") -> None:
        check_range(f"{name}.touchdown_height", self.touchdown_height, 0.0, 0.05, lo_open=True,
                    unit="m")
        check_range(f"{name}.min_swing_fraction", self.min_swing_fraction, 0.0, 1.0)
        check_range(f"{name}.touchdown_timeout", self.touchdown_timeout, 0.0, 1.0, unit="s")
        check_range(f"{name}.target_tolerance", self.target_tolerance, 0.0, 0.1, lo_open=True)
        check_range(f"{name}.update_period", self.update_period, 0.0, 0.02, unit="s")
        self.swing.validate(f"{name}.swing")


@dc.dataclass(frozen=True)
class Touchdown:
    """A landed step: plan index, side, time (s), sole pose (m, rad) and the step it aimed at."""

    step_index: int
    side: str
    time: float
    position: np.ndarray
    yaw: float
    target: Footstep


@dc.dataclass(frozen=True)
class ContactState:
    """Feet in contact, the current swing (if any) and the touchdowns so far."""

    contact: dict[str, bool]
    step_index: int = -1  # the step swinging or last landed; -1 before the first lift-off
    swing: SwingTrajectory | None = None
    touchdowns: tuple[Touchdown, ...] = ()

    def __deepcopy__(self, memo) -> ContactState:
        # Immutable (never mutated once built): Drake's copies of the abstract state can share it.
        return self

    @property
    def swing_side(self) -> str | None:
        for side in SIDES:
            if not self.contact[side]:
                return side
        return None


def initial_contact_state() -> ContactState:
    return ContactState(contact={side: True for side in SIDES})


SoleMeasurement = Callable[[str], tuple[np.ndarray, float, float]]


def advance(state: ContactState, plan: FootstepPlan, t: float, measure: SoleMeasurement,
            config: ContactConfig) -> ContactState:
    """The contact state at time t (s).

    `measure(side)` returns that sole's measured position (m, W), yaw (rad)
    and vertical velocity (m/s, to reject a rising foot); it is only called
    for the swing foot, at lift-off and when a touchdown can be detected.
    """
    if state.swing is not None:
        return _advance_swing(state, plan, t, measure, config)
    nxt = state.step_index + 1
    if nxt < plan.num_steps and t >= plan.liftoff_time(nxt):
        step = plan.steps[nxt]
        p0, yaw0, _ = measure(step.side)
        swing = SwingTrajectory.plan(t, max(plan.touchdown_time(nxt), t + 1e-3), p0, yaw0, step,
                                     config.swing)
        contact = dict(state.contact)
        contact[step.side] = False
        return dc.replace(state, contact=contact, step_index=nxt, swing=swing)
    return state


def _advance_swing(state: ContactState, plan: FootstepPlan, t: float, measure: SoleMeasurement,
                   config: ContactConfig) -> ContactState:
    i, swing = state.step_index, state.swing
    target = plan.steps[i]
    t_touchdown = plan.touchdown_time(i)
    if t < t_touchdown and abs(t_touchdown - swing.touchdown_request) > 1e-6:  # retimed step
        swing = swing.retimed(t, target, t_touchdown, config.swing.max_acceleration)
    elif _moved(swing.target, target, config.target_tolerance):
        swing = swing.retarget(t, target)
    side = target.side
    late_enough = t >= swing.t_start + config.min_swing_fraction * (swing.t_end - swing.t_start)
    timed_out = t >= swing.t_end + config.touchdown_timeout
    landed = False
    if late_enough or timed_out:
        p, yaw, vz = measure(side)
        landed = p[2] <= target.z + config.touchdown_height and vz <= 0.0
    if landed or timed_out:
        contact = dict(state.contact)
        contact[side] = True
        touchdown = Touchdown(i, side, t, np.array(p, dtype=float), float(yaw), target)
        return dc.replace(state, contact=contact, swing=None,
                          touchdowns=(*state.touchdowns, touchdown))
    if swing is not state.swing:
        return dc.replace(state, swing=swing)
    return state


def _moved(a: Footstep, b: Footstep, tol: float) -> bool:
    return (abs(a.x - b.x) > tol or abs(a.y - b.y) > tol or abs(a.z - b.z) > tol
            or abs(a.yaw - b.yaw) > tol)
