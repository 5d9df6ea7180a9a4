"""Footsteps, footstep plans with timing, walk generators and the phase schedule.

Frames and units: world frame, x forward, y left, z up; metres, radians, seconds.
A footstep pose is the sole centre of that foot, with yaw about +z.

Timing of a plan with n steps (section V of the paper: "total step duration"
is single support plus the double support that follows it):

    [initial DS] [SS_1 DS_1] [SS_2 DS_2] ... [SS_n DS_n]

* initial DS: both feet down, the CoP moves from the initial CoP to the first
  stance foot.
* SS_i: the foot `steps[i].side` swings to `steps[i]`; the other foot stands.
* DS_i: both feet down; the CoP moves onto the foot just placed, or for the
  last step onto the midpoint of the final feet.
"""

from __future__ import annotations

import dataclasses as dc
import functools
import math
import operator

import numpy as np

from drake_dcm.geometry import SIDES, Side, other_side, side_sign
from drake_dcm.validation import (
    Choice,
    ConfigError,
    check_choice,
    check_range,
)

MAX_POSITION = 100.0  #: m: how far from the world origin a foot or a walk's start may be
MAX_HEIGHT = 10.0  #: m: how far above or below the ground (z = 0) a foot may be
MAX_YAW = 4 * math.pi  #: rad: the largest yaw of a foot (two turns either way)
MAX_STEP_DURATION = 10.0  #: s: the longest step (single plus double support)
MAX_STAND_DURATION = 60.0  #: s: the longest initial double support
MAX_STEPS = 200  #: the most steps of a plan
LIFTOFF_TIMINGS_KEPT = 1024  #: plan timings whose liftoff times are kept
VALID_PLANS_KEPT = 4096  #: how many valid feet and timings `FootstepPlan.validate` remembers

_FOOT_CONTENT = operator.attrgetter("side", "x", "y", "z", "yaw")  #: a `Footstep`'s fields

#: the feet (`FootstepPlan.content_key`'s first entry) and the timings (step count,
#: durations) of plans that passed `FootstepPlan.validate` (the MPC builds windows of the
#: same plans at every update, and the timing candidates share the feet)
_valid_feet: set[tuple] = set()
_valid_timings: set[tuple] = set()


@dc.dataclass
class Footstep:
    """A foot placement: which foot, sole centre position (m) and yaw (rad), world frame."""

    side: str = Side.LEFT
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    yaw: float = 0.0

    def validate(self, name: str = "footstep") -> None:
        check_choice(f"{name}.side", self.side, SIDES)
        for field, limit, unit in (("x", MAX_POSITION, "m"), ("y", MAX_POSITION, "m"),
                                   ("z", MAX_HEIGHT, "m"), ("yaw", MAX_YAW, "rad")):
            check_range(f"{name}.{field}", getattr(self, field), -limit, limit, unit=unit)

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.x, self.y])

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    def moved(self, x: float, y: float, yaw: float) -> Footstep:
        """A copy at a new x, y, yaw (same side and height)."""
        return dc.replace(self, x=float(x), y=float(y), yaw=float(yaw))


class PhaseKind(Choice):
    """The contact phase of an interval of the schedule: both feet down, or one swinging."""

    DOUBLE = "double"
    SINGLE = "single"


@dc.dataclass
class Phase:
    """One interval of the contact schedule.

    In single support `swing_side` swings to `steps[step_index]`. In double support
    `step_index` is the step just placed, or -1 for the initial weight shift.
    """

    kind: PhaseKind
    t_start: float
    t_end: float
    step_index: int
    stance_side: str | None
    swing_side: str | None

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start


@dc.dataclass
class FootstepPlan:
    """Initial feet, the steps to take, and per-step timing (s).

    `step_durations[i]` is single plus double support of step i and
    `double_support_durations[i]` the double support that follows its
    touchdown (section V). Steps alternate feet.
    """

    initial_left: Footstep = dc.field(default_factory=lambda: Footstep(Side.LEFT, 0.0, 0.125))
    initial_right: Footstep = dc.field(default_factory=lambda: Footstep(Side.RIGHT, 0.0, -0.125))
    steps: list[Footstep] = dc.field(default_factory=list)
    step_durations: list[float] = dc.field(default_factory=list)
    double_support_durations: list[float] = dc.field(default_factory=list)
    initial_double_support_duration: float = 1.0

    def validate(self, name: str = "plan") -> None:
        """Raise a ConfigError naming the first field out of range. The feet and the timing
        are checked apart when the other part is known valid (a retimed plan, or a plan with
        adjusted steps and a known timing), in the same order: the same error is raised."""
        feet_key, *timing = self.content_key()
        timing_key = (len(self.steps), *timing)
        feet_ok, timing_ok = feet_key in _valid_feet, timing_key in _valid_timings
        if feet_ok and timing_ok:
            return
        self._validate(name, feet=not feet_ok, timing=not timing_ok)
        for kept, key in ((_valid_feet, feet_key), (_valid_timings, timing_key)):
            if len(kept) >= VALID_PLANS_KEPT:
                kept.clear()
            kept.add(key)

    def content_key(self) -> tuple:
        """Every field of the plan as one hashable tuple (equal plans, equal keys)."""
        feet = (self.initial_left, self.initial_right, *self.steps)
        return (tuple(map(_FOOT_CONTENT, feet)), tuple(self.step_durations),
                tuple(self.double_support_durations), self.initial_double_support_duration)

    def _validate(self, name: str, feet: bool = True, timing: bool = True) -> None:
        """The checks of `validate`, of the feet and/or of the timing."""
        if feet:
            self.initial_left.validate(f"{name}.initial_left")
            self.initial_right.validate(f"{name}.initial_right")
            if self.initial_left.side != Side.LEFT:
                raise ConfigError(
                    f"{name}.initial_left.side = {self.initial_left.side!r}: must be 'left'"
                )
            if self.initial_right.side != Side.RIGHT:
                raise ConfigError(
                    f"{name}.initial_right.side = {self.initial_right.side!r}: must be 'right'"
                )
        n = len(self.steps)
        if n > MAX_STEPS:
            raise ConfigError(f"{name}.steps has {n} entries: must have at most {MAX_STEPS}")
        if timing:
            for field in ("step_durations", "double_support_durations"):
                if len(getattr(self, field)) != n:
                    raise ConfigError(
                        f"{name}.{field} has {len(getattr(self, field))} entries: must have one "
                        f"per step ({n})"
                    )
            check_range(f"{name}.initial_double_support_duration",
                        self.initial_double_support_duration, 0.0, MAX_STAND_DURATION,
                        lo_open=True, unit="s")
        for i, step in enumerate(self.steps):
            if feet:
                step.validate(f"{name}.steps[{i}]")
                if i > 0 and step.side == self.steps[i - 1].side:
                    raise ConfigError(
                        f"{name}.steps[{i}].side = {step.side!r}: steps must alternate feet "
                        f"(steps[{i - 1}] is also {step.side!r})"
                    )
            if timing:
                total = check_range(f"{name}.step_durations[{i}]", self.step_durations[i], 0.0,
                                    MAX_STEP_DURATION, lo_open=True, unit="s")
                check_range(f"{name}.double_support_durations[{i}]",
                            self.double_support_durations[i], 0.0, total, lo_open=True,
                            hi_open=True, unit="s")

    # -- geometry -------------------------------------------------------------

    @property
    def num_steps(self) -> int:
        return len(self.steps)

    def initial_foot(self, side: str) -> Footstep:
        return self.initial_left if side == Side.LEFT else self.initial_right

    def foot_before_step(self, i: int, side: str) -> Footstep:
        """Where foot `side` stands just before step i lifts off (i may equal num_steps)."""
        for j in range(min(i, self.num_steps) - 1, -1, -1):
            if self.steps[j].side == side:
                return self.steps[j]
        return self.initial_foot(side)

    def stance_foot(self, i: int) -> Footstep:
        """The foot that stands while step i swings."""
        return self.foot_before_step(i, other_side(self.steps[i].side))

    def final_feet(self) -> tuple[Footstep, Footstep]:
        """(left, right) after the last step."""
        n = self.num_steps
        return self.foot_before_step(n, Side.LEFT), self.foot_before_step(n, Side.RIGHT)

    def with_steps(self, steps: list[Footstep]) -> FootstepPlan:
        """A copy with the same timing and new step poses."""
        if len(steps) != self.num_steps:
            raise ConfigError(f"with_steps: got {len(steps)} steps, plan has {self.num_steps}")
        return dc.replace(self, steps=list(steps))

    # -- timing ---------------------------------------------------------------

    def with_timing(self, other: FootstepPlan) -> FootstepPlan:
        """A copy with these steps and the timing (durations) of `other`."""
        if other.num_steps != self.num_steps:
            raise ConfigError(f"with_timing: other plan has {other.num_steps} steps, this plan "
                              f"has {self.num_steps}")
        return dc.replace(self, step_durations=list(other.step_durations),
                          double_support_durations=list(other.double_support_durations),
                          initial_double_support_duration=other.initial_double_support_duration)

    def retimed(self, step_index: int, single_support: float | None = None,
                next_single_support: float | None = None,
                double_support: float | None = None) -> FootstepPlan:
        """A copy in which step `step_index` swings for `single_support` seconds, the double
        support after it lasts `double_support` seconds and step `step_index + 1` (if any)
        swings for `next_single_support`; None keeps a duration.

        Every later phase shifts by the changes: the phases stay contiguous.
        """
        if not 0 <= step_index < self.num_steps:
            raise ConfigError(f"retimed: step_index = {step_index}: must be in "
                              f"[0, {self.num_steps - 1}]")
        durations = list(self.step_durations)
        doubles = list(self.double_support_durations)
        if double_support is not None:
            check_range(f"retimed: double support after step {step_index}", double_support,
                        0.0, 1e3, lo_open=True, unit="s")
            if abs(double_support - doubles[step_index]) > 1e-12:
                durations[step_index] += float(double_support) - doubles[step_index]
                doubles[step_index] = float(double_support)
        for j, ss in ((step_index, single_support), (step_index + 1, next_single_support)):
            if ss is None or j >= self.num_steps:
                continue
            check_range(f"retimed: single support of step {j}", ss, 0.0, 1e3, lo_open=True,
                        unit="s")
            if abs(ss - (durations[j] - doubles[j])) > 1e-12:
                durations[j] = float(ss) + doubles[j]
        return dc.replace(self, step_durations=durations, double_support_durations=doubles)

    def single_support_duration(self, i: int) -> float:
        return self.step_durations[i] - self.double_support_durations[i]

    def liftoff_time(self, i: int) -> float:
        """Start of step i's single support (s)."""
        lifts = self._liftoff_times()
        if 0 <= i < len(lifts):
            return lifts[i]
        return self.initial_double_support_duration + math.fsum(self.step_durations[:i])

    def _liftoff_times(self) -> tuple[float, ...]:
        """`liftoff_time(i)` for i = 0..num_steps (the last: the end of the plan)."""
        return _liftoff_times(self.initial_double_support_duration, tuple(self.step_durations))

    def touchdown_time(self, i: int) -> float:
        """End of step i's single support (s)."""
        return self.liftoff_time(i) + self.single_support_duration(i)

    def end_of_double_support(self, i: int) -> float:
        """End of the double support after step i (s)."""
        return self.liftoff_time(i) + self.step_durations[i]

    @property
    def duration(self) -> float:
        """Time at which the last double support ends (s)."""
        return self._liftoff_times()[-1]  # (initial + fsum of every step's duration)

    def phases(self) -> list[Phase]:
        """The contact schedule as a list of phases covering [0, duration]."""
        return [self._phase(*bounds) for bounds in self._bounds()]

    def _bounds(self) -> tuple[tuple[PhaseKind, float, float, int], ...]:
        """(kind, t_start, t_end, step_index) of every phase in order (s); a plan without a
        duration per step raises validate's error naming the field."""
        if not len(self.step_durations) == len(self.double_support_durations) == self.num_steps:
            self.validate()
        return _phase_bounds(self.num_steps, self.initial_double_support_duration,
                             tuple(self.step_durations), tuple(self.double_support_durations))

    def _phase(self, kind: PhaseKind, t_start: float, t_end: float, i: int) -> Phase:
        """The `Phase` of one entry of `_bounds`."""
        if kind == PhaseKind.SINGLE:
            side = self.steps[i].side
            return Phase(kind, t_start, t_end, i, other_side(side), side)
        nxt = i + 1 < self.num_steps
        return Phase(kind, t_start, t_end, i, other_side(self.steps[i + 1].side) if nxt else None,
                     None)

    def phase_at(self, t: float) -> Phase:
        """The phase containing time t; before 0 the first, after the end the last."""
        for bounds in self._bounds():
            if t < bounds[2]:
                break
        return self._phase(*bounds)


@functools.lru_cache(maxsize=LIFTOFF_TIMINGS_KEPT)
def _liftoff_times(initial: float, durations: tuple[float, ...]) -> tuple[float, ...]:
    """initial + the sum (math.fsum) of the first i durations (s), for i = 0..len(durations),
    kept by timing (a plan's phases, windows and CoP segments ask for them many times)."""
    return tuple(initial + math.fsum(durations[:i]) for i in range(len(durations) + 1))


@functools.lru_cache(maxsize=LIFTOFF_TIMINGS_KEPT)
def _phase_bounds(n: int, initial: float, durations: tuple[float, ...],
                  doubles: tuple[float, ...]) -> tuple[tuple[PhaseKind, float, float, int], ...]:
    """`FootstepPlan._bounds` of a plan with n steps and this timing (s), kept by timing."""
    bounds = [(PhaseKind.DOUBLE, 0.0, initial, -1)]
    lifts = _liftoff_times(initial, durations)
    for i in range(n):
        t0 = lifts[i]  # liftoff_time(i)
        t1 = t0 + (durations[i] - doubles[i])  # touchdown_time(i)
        bounds += [(PhaseKind.SINGLE, t0, t1, i),
                   (PhaseKind.DOUBLE, t1, t0 + durations[i], i)]  # end_of_double_support
    return tuple(bounds)


# -- generators -------------------------------------------------------------------


@dc.dataclass
class WalkConfig:
    """A straight or turning walk from standing.

    The walk's midline advances `step_length` (m) per step along a heading that
    turns uniformly to `total_yaw` (rad); feet sit `step_width`/2 either side.
    The last of the `num_steps` steps closes: it lands beside the other foot.
    `step_heights`, if given, holds one sole height (m above `ground_z`) per
    step, for stairs and uneven terrain; empty means flat ground.
    """

    num_steps: int = 6
    step_length: float = 0.2
    step_width: float = 0.25
    total_yaw: float = 0.0
    step_duration: float = 1.5
    double_support_duration: float = 0.45
    initial_double_support_duration: float = 1.0
    first_side: str = Side.LEFT
    start_x: float = 0.0
    start_y: float = 0.0
    start_yaw: float = 0.0
    ground_z: float = 0.0
    step_heights: list[float] = dc.field(default_factory=list)

    def validate(self, name: str = "walk") -> None:
        if int(self.num_steps) != self.num_steps or not 1 <= self.num_steps <= MAX_STEPS:
            raise ConfigError(
                f"{name}.num_steps = {self.num_steps}: must be an integer in [1, {MAX_STEPS}]"
            )
        check_range(f"{name}.step_length", self.step_length, -1.0, 1.0, unit="m")
        check_range(f"{name}.step_width", self.step_width, 0.0, 1.0, lo_open=True, unit="m")
        check_range(f"{name}.total_yaw", self.total_yaw, -2 * math.pi, 2 * math.pi, unit="rad")
        total = check_range(f"{name}.step_duration", self.step_duration, 0.0, MAX_STEP_DURATION,
                            lo_open=True, unit="s")
        check_range(f"{name}.double_support_duration", self.double_support_duration, 0.0, total,
                    lo_open=True, hi_open=True, unit="s")
        check_range(f"{name}.initial_double_support_duration",
                    self.initial_double_support_duration, 0.0, MAX_STAND_DURATION, lo_open=True,
                    unit="s")
        check_choice(f"{name}.first_side", self.first_side, SIDES)
        for field, limit, unit in (("start_x", MAX_POSITION, "m"), ("start_y", MAX_POSITION, "m"),
                                   ("start_yaw", 2 * math.pi, "rad"),
                                   ("ground_z", MAX_HEIGHT, "m")):
            check_range(f"{name}.{field}", getattr(self, field), -limit, limit, unit=unit)
        if self.step_heights and len(self.step_heights) != self.num_steps:
            raise ConfigError(f"{name}.step_heights has {len(self.step_heights)} entries: must "
                              f"be empty or have one per step ({self.num_steps})")
        for i, h in enumerate(self.step_heights):
            check_range(f"{name}.step_heights[{i}]", h, -1.0, 1.0, unit="m")


def generate_walk(config: WalkConfig) -> FootstepPlan:
    """Footstep plan for a straight (total_yaw = 0) or turning walk."""
    config.validate()
    n = int(config.num_steps)
    half_width = 0.5 * config.step_width

    def foot(side: str, mid: np.ndarray, heading: float, height: float = 0.0) -> Footstep:
        lateral = side_sign(side) * half_width * np.array([-math.sin(heading), math.cos(heading)])
        p = mid + lateral
        return Footstep(side, float(p[0]), float(p[1]), config.ground_z + height, heading)

    mid = np.array([config.start_x, config.start_y])
    heading = config.start_yaw
    plan = FootstepPlan(
        initial_left=foot(Side.LEFT, mid, heading),
        initial_right=foot(Side.RIGHT, mid, heading),
        initial_double_support_duration=config.initial_double_support_duration,
    )
    side = config.first_side
    advancing = max(n - 1, 1)  # the last step closes beside the other foot
    for i in range(1, n + 1):
        if i <= advancing:
            new_heading = config.start_yaw + config.total_yaw * i / advancing
            mean_heading = 0.5 * (heading + new_heading)
            if n > 1:
                mid = mid + config.step_length * np.array([math.cos(mean_heading),
                                                           math.sin(mean_heading)])
            heading = new_heading
        height = config.step_heights[i - 1] if config.step_heights else 0.0
        plan.steps.append(foot(side, mid, heading, height))
        plan.step_durations.append(config.step_duration)
        plan.double_support_durations.append(config.double_support_duration)
        side = other_side(side)
    plan.validate()
    return plan


@dc.dataclass
class PlanConfig:
    """A footstep plan given either by a generator (`walk`) or explicitly (`footsteps`)."""

    walk: WalkConfig | None = None
    footsteps: FootstepPlan | None = None

    def validate(self, name: str = "plan") -> None:
        if (self.walk is None) == (self.footsteps is None):
            raise ConfigError(f"{name}: give exactly one of 'walk' or 'footsteps'")
        if self.walk is not None:
            self.walk.validate(f"{name}.walk")
        else:
            self.footsteps.validate(f"{name}.footsteps")

    def build(self) -> FootstepPlan:
        self.validate()
        return generate_walk(self.walk) if self.walk is not None else self.footsteps
