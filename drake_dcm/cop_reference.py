"""CoP/VRP reference from footsteps as linear operators (paper eq. 19, note section 5).

The reference CoP holds at the stance foot (plus an inward offset) during single
support and moves along a minimum-jerk segment during double support. Every
segment s has end conditions (p0, p0dot, pf, pfdot); stacking them gives a
vector E of length 4S per axis, affine in the footstep coordinates f:

    E = P_s + F_e f                       (end conditions from the steps)
    v_y,s = M E = M (P_s + F_e f)         (eq. 19: samples of the reference)

`f` holds one axis of every foot in the plan: [initial_left, initial_right,
steps[0], ..., steps[n-1]]. `F_e` is the same for x, y and z; `P_s` has one
column per axis (the inward offsets in x and y, nothing in z). The offset is
expressed in the frame of each foot's *nominal* yaw, so the reference stays
affine in the step positions when the MPC changes a yaw (note section 5).
In x-y the VRP equals the CoP (zero angular momentum); z is the CoP height.
"""

from __future__ import annotations

import dataclasses as dc
import functools
from collections.abc import Callable, Hashable
from typing import TypeVar

import numpy as np

from drake_dcm.footsteps import FootstepPlan
from drake_dcm.geometry import SIDES, min_jerk_basis, other_side, rot2, side_sign
from drake_dcm.validation import ConfigError, check_range

_T = TypeVar("_T")

COP_REFERENCES_KEPT = 512  #: how many references `build_cop_reference` keeps

#: references by plan and config (the MPC builds the references of the same plans, the
#: timing candidates', at every update), and their end conditions with `CopReference.derived`
#: by feet and config (the timing candidates share their feet, and so do the updates of one
#: single support)
_references: dict[tuple, CopReference] = {}
_ends: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray, dict]] = {}


@dc.dataclass
class CopReferenceConfig:
    """Shape of the reference CoP: inward offset (m) toward the other foot (section V: 2 cm)."""

    cop_inward_offset: float = 0.02
    cop_forward_offset: float = 0.0

    def validate(self, name: str = "cop") -> None:
        check_range(f"{name}.cop_inward_offset", self.cop_inward_offset, -0.1, 0.1, unit="m")
        check_range(f"{name}.cop_forward_offset", self.cop_forward_offset, -0.1, 0.1, unit="m")


@dc.dataclass(frozen=True)
class CopReference:
    """Minimum-jerk CoP segments of a plan as the operators of eq. 19.

    Attributes:
        t_start, t_end: segment times (s), shape (S,), contiguous.
        F_e: (4S, F) map from foot coordinates (one axis) to end conditions.
        P_s: (4S, 3) constant end conditions per axis (x, y, z).
        feet: (F, 3) nominal foot positions [initial_left, initial_right, steps...].
        derived: values of the feet alone (`kept`), shared by the references of equal feet.
    """

    t_start: np.ndarray
    t_end: np.ndarray
    F_e: np.ndarray
    P_s: np.ndarray
    feet: np.ndarray
    derived: dict = dc.field(default_factory=dict, compare=False, repr=False)

    @property
    def num_segments(self) -> int:
        return len(self.t_start)

    @functools.cached_property
    def segment_durations(self) -> np.ndarray:
        """t_end - t_start (s), (S,)."""
        return self.t_end - self.t_start

    @functools.cached_property
    def bounds(self) -> np.ndarray:
        """Rows t_start and t_end (s), (2, S), read-only."""
        bounds = np.stack([self.t_start, self.t_end])
        bounds.flags.writeable = False
        return bounds

    @property
    def duration(self) -> float:
        return float(self.t_end[-1])

    def segment_index(self, t: np.ndarray) -> np.ndarray:
        """Index of the segment containing each t; times outside clamp to the ends."""
        idx = self.t_end.searchsorted(np.asarray(t, dtype=float), side="right")
        return np.minimum(idx, self.num_segments - 1)  # (searchsorted is never negative)

    def M(self, t: np.ndarray, derivative: int = 0) -> np.ndarray:
        """Sampling operator M of eq. 19, shape (len(t), 4S).

        Times after the last segment hold its end value (zero derivatives).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        seg = self.segment_index(t)
        T = self.segment_durations[seg]
        s = (t - self.t_start[seg]) / T
        basis = min_jerk_basis(np.minimum(np.maximum(s, 0.0, out=s), 1.0, out=s), T, derivative)
        if derivative > 0:
            basis[t > self.t_end[-1]] = 0.0
        out = np.zeros((len(t), self.num_segments, 4))  # (sample, segment, end condition)
        out[np.arange(len(t)), seg] = basis
        return out.reshape(len(t), -1)

    def kept(self, key: Hashable, compute: Callable[[], _T]) -> _T:
        """`compute()`, a value of the plan's feet alone (and the config), kept under `key` for
        the references of equal feet (`derived`); its arrays are made read-only."""
        out = self.derived.get(key)
        if out is None:
            out = self.derived[key] = compute()
            for a in out if isinstance(out, tuple) else (out,):
                if isinstance(a, np.ndarray):
                    a.flags.writeable = False
        return out

    def split_feet(self, cols: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """(F_dec, P_fixed) for the feet in columns `cols` as variables: F_e[:, cols]
        (4S, len(cols)), and P_s plus the other (nominal) feet in x and y (4S, 2), m;
        read-only, kept."""
        def compute() -> tuple[np.ndarray, np.ndarray]:
            fixed = [c for c in range(self.F_e.shape[1]) if c not in cols]
            return (self.F_e[:, list(cols)],
                    self.P_s[:, :2] + self.F_e[:, fixed] @ self.feet[fixed, :2])
        return self.kept(("split", cols), compute)

    def tail_end_conditions(self, s: int) -> np.ndarray:
        """End conditions (4(S - s), 2) in x and y of the segments s.. for the nominal feet,
        m; read-only, kept."""
        return self.kept(("tail", s),
                         lambda: self.P_s[4 * s:, :2] + self.F_e[4 * s:] @ self.feet[:, :2])

    def end_conditions(self, feet: np.ndarray | None = None) -> np.ndarray:
        """E = P_s + F_e f for all three axes, shape (4S, 3); defaults to the nominal feet (then
        read-only, kept)."""
        if feet is None:
            return self.kept(("ends",), lambda: self.P_s + self.F_e @ self.feet)
        return self.P_s + self.F_e @ np.asarray(feet, dtype=float)

    def sample(
        self, t: np.ndarray, derivative: int = 0, feet: np.ndarray | None = None
    ) -> np.ndarray:
        """Reference CoP (or its derivatives) at times t, shape (len(t), 3), world frame."""
        return self.M(t, derivative) @ self.end_conditions(feet)


def foot_index(step_index: int) -> int:
    """Column of `F_e` for steps[step_index] (columns 0 and 1 are the initial feet)."""
    return 2 + step_index


def build_cop_reference(
    plan: FootstepPlan, config: CopReferenceConfig | None = None
) -> CopReference:
    """CoP segments and the operators F_e, P_s of eq. 19 for a whole plan (read-only arrays,
    kept for the next call with an equal plan and config)."""
    config = config or CopReferenceConfig()
    key = (plan.content_key(), tuple(vars(config).items()))  # (the fields by name)
    cop = _references.get(key)  # (a kept reference's plan and config were validated)
    if cop is None:
        config.validate()
        plan.validate()
        if plan.num_steps == 0:
            raise ConfigError("plan.steps is empty: a reference needs at least one step")
        feet_key = (key[0][0], key[1])
        ends = _ends.get(feet_key)
        if ends is None:
            ends = _end_conditions(plan, config)
            for a in ends:
                a.flags.writeable = False
            ends = (*ends, {})
            if len(_ends) >= COP_REFERENCES_KEPT:
                _ends.pop(next(iter(_ends), None), None)
            _ends[feet_key] = ends
        t_start, t_end = _segment_times(plan)
        t_start.flags.writeable = t_end.flags.writeable = False
        cop = CopReference(t_start, t_end, *ends)
        if len(_references) >= COP_REFERENCES_KEPT:
            _references.pop(next(iter(_references), None), None)
        _references[key] = cop
    return cop


def _segment_times(plan: FootstepPlan) -> tuple[np.ndarray, np.ndarray]:
    """(t_start, t_end) (s) of the segments: per step the transfer onto its stance foot (the
    initial double support, or the one after the previous step) and the hold in its single
    support, then the final transfer."""
    t_start, t_end = [], []
    for i in range(plan.num_steps):
        t_lift = plan.liftoff_time(i)
        t_start += [t_lift - (plan.initial_double_support_duration if i == 0
                              else plan.double_support_durations[i - 1]), t_lift]
        t_end += [t_lift, plan.touchdown_time(i)]
    t_start.append(plan.touchdown_time(plan.num_steps - 1))
    t_end.append(plan.duration)
    return np.array(t_start), np.array(t_end)


def _end_conditions(plan: FootstepPlan,
                    config: CopReferenceConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F_e, P_s, feet) of the segments of `_segment_times`: they depend on the feet alone (and
    the config), not on the timing."""
    all_feet = [plan.initial_left, plan.initial_right, *plan.steps]
    F = len(all_feet)
    feet = np.array([f.position for f in all_feet])

    # the column of the foot each side stands on just before the step at hand (step i below)
    col_of = {side: SIDES.index(side) for side in SIDES}

    def stance_anchor(col: int) -> tuple[np.ndarray, np.ndarray]:
        w = np.zeros(F)
        w[col] = 1.0
        foot = all_feet[col]
        offset = rot2(foot.yaw) @ np.array(
            [config.cop_forward_offset, -side_sign(foot.side) * config.cop_inward_offset]
        )
        return w, np.array([offset[0], offset[1], 0.0])

    def midpoint_anchor(left_col: int, right_col: int) -> tuple[np.ndarray, np.ndarray]:
        w = np.zeros(F)
        w[left_col] += 0.5
        w[right_col] += 0.5
        return w, np.zeros(3)

    anchors = [midpoint_anchor(0, 1)]
    ends = []  # (from anchor, to anchor) per segment
    for i, step in enumerate(plan.steps):
        anchors.append(stance_anchor(col_of[other_side(step.side)]))
        prev, cur = len(anchors) - 2, len(anchors) - 1
        ends += [(prev, cur), (cur, cur)]  # the transfer onto the stance foot, the hold
        col_of[step.side] = foot_index(i)
    anchors.append(midpoint_anchor(*(col_of[side] for side in SIDES)))
    ends.append((len(anchors) - 2, len(anchors) - 1))

    S = len(ends)
    F_e = np.zeros((4 * S, F))
    P_s = np.zeros((4 * S, 3))
    for s, (a, b) in enumerate(ends):
        F_e[4 * s] = anchors[a][0]
        P_s[4 * s] = anchors[a][1]
        F_e[4 * s + 2] = anchors[b][0]
        P_s[4 * s + 2] = anchors[b][1]
        # rows 4s+1 and 4s+3 (end velocities) stay zero: the CoP rests at anchors
    return F_e, P_s, feet
