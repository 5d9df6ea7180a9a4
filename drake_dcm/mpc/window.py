"""The preview window of one MPC update (paper section IV.G; note section 9).

At time t0 the decision steps are the next m steps that may still move (a
swinging step freezes for its last `freeze_time` of single support, section V).
The window runs to the end of the double support that follows step m+1, where
the CoP rests on a fixed foot, so the final DCM xi_f and its rate do not depend
on the decision steps. Samples are t_k = t0 + k dt, k = 1..N, with t_N at or
just past the window end. World frame, SI units.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np

from drake_dcm.cop_reference import (
    CopReference,
    CopReferenceConfig,
    build_cop_reference,
    foot_index,
)
from drake_dcm.dcm_reverse import reverse_dcm_initial_value
from drake_dcm.footsteps import Footstep, FootstepPlan, Phase, PhaseKind
from drake_dcm.geometry import Side, wrap_angle
from drake_dcm.omega import OmegaTrajectory
from drake_dcm.validation import ConfigError, check_finite

FINE_DT = 0.01  # s, grid of the reverse-time integration that gives xi_f
TAILS_KEPT = 256  # plan tails whose xi_f a `WindowReuse` keeps


def first_adjustable_step(plan: FootstepPlan, t: float, freeze_time: float,
                          phase: Phase | None = None) -> int:
    """Index of the first step that may still move at time t (num_steps if none); `phase`:
    `plan.phase_at(t)` if known."""
    phase = plan.phase_at(t) if phase is None else phase
    if phase.kind == PhaseKind.SINGLE:
        frozen = t >= plan.touchdown_time(phase.step_index) - freeze_time - 1e-9
        return phase.step_index + 1 if frozen else phase.step_index
    if t >= plan.duration:
        return plan.num_steps
    return phase.step_index + 1


@dc.dataclass(frozen=True)
class MpcWindow:
    """Data of one MPC update.

    Attributes:
        t0, dt: update time and sample period (s); t: (N,) sample times.
        b: (N,) b(t_k) = omega - omegadot/omega (1/s).
        x0: (2, 2) current DCM, rows (x, y), columns (position m, velocity m/s).
        xi_f, xi_dot_f: (2,) reference DCM and its rate at t_N.
        step_indices: plan indices of the m decision steps; sides: their feet.
        nominal: (m, 3) the planner's [x, y, yaw] of the decision steps, yaws
            unwrapped along the chain from the stance foot.
        current: (m, 3) the same steps as currently adjusted (the fallback).
        stance: the fixed foot that the first decision step steps from.
        M: (N, 4S) sampling operator of eq. 19 at t_1..t_N.
        F_dec: (4S, m) end conditions per unit decision-step coordinate.
        P_fixed: (4S, 2) the rest of the end conditions in x and y (P_s plus
            the fixed feet): v_y,s = M (P_fixed[:, a] + F_dec p_a) on axis a.
        plan: the plan in effect (executed steps as adjusted, the rest nominal).
        feet_weights: (N, F) weight of each foot of the plan ([initial_left,
            initial_right, steps...]) in the reference CoP at t_k (eq. 19 without
            the offsets): 1 for the stance foot in single support, the
            minimum-jerk interpolation fraction in double support.
        feet: (F, 3) [x, y, yaw] of those feet in `plan` (decision steps nominal);
            feet_sides: their sides; decision_cols: the columns of the decision steps.
        swing_time_left: time (s) from t0 to the touchdown of the first decision
            step if it is swinging at t0, else None.
    """

    t0: float
    dt: float
    t: np.ndarray
    b: np.ndarray
    x0: np.ndarray
    xi_f: np.ndarray
    xi_dot_f: np.ndarray
    step_indices: tuple[int, ...]
    sides: tuple[str, ...]
    nominal: np.ndarray
    current: np.ndarray
    stance: Footstep
    M: np.ndarray
    F_dec: np.ndarray
    P_fixed: np.ndarray
    plan: FootstepPlan
    feet_weights: np.ndarray | None = None
    feet: np.ndarray | None = None
    feet_sides: tuple[str, ...] = ()
    decision_cols: tuple[int, ...] = ()
    swing_time_left: float | None = None

    @property
    def num_samples(self) -> int:
        return len(self.t)

    @property
    def num_steps(self) -> int:
        return len(self.step_indices)

    def vrp_from_steps(self, steps_xy: np.ndarray) -> np.ndarray:
        """VRP reference (N, 2) of eq. 19 for decision-step positions (m, 2)."""
        return self.M @ (self.P_fixed + self.F_dec @ np.asarray(steps_xy).reshape(-1, 2))


def terminal_dcm(cop: CopReference, omega: OmegaTrajectory,
                 t_N: float) -> tuple[np.ndarray, np.ndarray]:
    """xi_f and its rate (2,) at t_N: the reverse-time integration of the plan from its end
    back to t_N (eq. 11, row 0) on a grid of about FINE_DT."""
    if t_N >= cop.duration:
        return cop.sample(np.array([t_N]))[0, :2], np.zeros(2)
    nf = max(1, math.ceil((cop.duration - t_N) / FINE_DT))
    tf = np.linspace(t_N, cop.duration, nf + 1)
    vrp_f = cop.sample(tf)[:, :2]
    bf = omega.sample(tf).b
    xi_f = reverse_dcm_initial_value(bf, vrp_f, vrp_f[-1], tf[1] - tf[0])
    return xi_f, bf[0] * (xi_f - vrp_f[0])


def _tail_terminal(b: float, nf: int, start: np.ndarray, end: np.ndarray,
                   ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`terminal_dcm` of a tail of VRP segments for a constant b (1/s): segment times (s)
    relative to t_N, end conditions `ends` (4S, 2), nf samples of the integration."""
    S = len(start)
    tail = CopReference(start, end, np.zeros((4 * S, 1)), np.c_[ends, np.zeros(4 * S)],
                        np.zeros((1, 3)))
    tf = np.linspace(0.0, tail.duration, nf + 1)
    vrp = tail.sample(tf)[:, :2]
    xi_f = reverse_dcm_initial_value(np.full(nf + 1, b), vrp, vrp[-1], tf[1] - tf[0])
    return xi_f, b * (xi_f - vrp[0])


class WindowReuse:
    """What the windows of timing candidates and of successive updates share
    (`build_window`), for a constant omega (flat ground); a varying omega is sampled and
    integrated for every window.

    b is then omega at every sample, exactly (sampling the constant
    trajectory gives it up to rounding, which would make every window's
    operators new), and xi_f depends only on the reference VRP after t_N as a
    function of t - t_N: the segments that end after t_N (times relative to
    t_N, to 1e-12 s) and their end conditions. Timing candidates shift the
    plan after the current swing, and successive updates the window, so they
    share those tails. A tail's xi_f is computed from exactly those relative
    times and end conditions (`_tail_terminal`), so a kept one is the value the
    window would compute itself: the windows do not depend on which windows
    came before (up to TAILS_KEPT tails are kept). Equal to the windows
    without reuse up to rounding.
    """

    def __init__(self) -> None:
        self._kept: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self._last: tuple[OmegaTrajectory, bool] | None = None  # the last omega, if constant

    def _constant(self, omega: OmegaTrajectory) -> bool:
        """Whether omega is constant (kept for the last omega: a window asks twice, the
        timing candidates share it, and an `OmegaTrajectory` is immutable)."""
        if self._last is None or self._last[0] is not omega:
            self._last = (omega, bool(np.all(omega.omega == omega.omega[0])
                                      and not np.any(omega.omega_dot)))
        return self._last[1]

    def b(self, omega: OmegaTrajectory, t: np.ndarray) -> np.ndarray:
        """b(t) (1/s) at the samples t (s)."""
        return np.full(len(t), float(omega.omega[0])) if self._constant(omega) else omega.sample(
            t).b

    def terminal(self, cop: CopReference, omega: OmegaTrajectory,
                 t_N: float) -> tuple[np.ndarray, np.ndarray]:
        """`terminal_dcm`, from its tail (class docstring)."""
        if t_N >= cop.duration - 1e-12 or not self._constant(omega):  # (no tail to 1e-12 s)
            return terminal_dcm(cop, omega, t_N)
        s = int(cop.t_end.searchsorted(t_N, side="right"))
        ends = cop.tail_end_conditions(s)
        times = cop.bounds[:, s:] - t_N  # rows (start, end)
        times.round(12, out=times)
        times += 0.0  # (a rounded -0.0 is the key of 0.0)
        b, nf = float(omega.omega[0]), math.ceil((cop.duration - t_N) / FINE_DT)
        key = (b, nf, times.tobytes(), ends.tobytes())
        out = self._kept.get(key)
        if out is None:
            if len(self._kept) >= TAILS_KEPT:
                self._kept.pop(next(iter(self._kept)))
            out = self._kept[key] = _tail_terminal(b, nf, times[0], times[1], ends)
        return out


def _decision_steps(plan: FootstepPlan, decision: tuple[int, ...],
                    stance: Footstep) -> tuple[np.ndarray, tuple[str, ...]]:
    """[x, y, yaw] (m, 3) of the decision steps of `plan` (m, rad), the yaws unwrapped along
    the chain stance -> step 1 -> ... so that limits compare true differences, and their
    sides."""
    steps = np.array([[plan.steps[j].x, plan.steps[j].y, plan.steps[j].yaw]
                      for j in decision]).reshape(-1, 3)
    previous = stance.yaw
    for row in steps:
        row[2] = previous + wrap_angle(row[2] - previous)
        previous = row[2]
    return steps, tuple(plan.steps[j].side for j in decision)


def _feet(plan: FootstepPlan) -> tuple[np.ndarray, tuple[str, ...]]:
    """[x, y, yaw] (F, 3) of the feet [initial_left, initial_right, steps...] (m, rad), and
    their sides."""
    feet = [plan.initial_left, plan.initial_right, *plan.steps]
    return np.array([[f.x, f.y, f.yaw] for f in feet]), tuple(f.side for f in feet)


def build_window(
    nominal: FootstepPlan,
    current: FootstepPlan,
    t0: float,
    x0: np.ndarray,
    omega: OmegaTrajectory,
    *,
    num_steps: int,
    dt: float,
    freeze_time: float,
    cop_config: CopReferenceConfig | None = None,
    reuse: WindowReuse | None = None,
) -> MpcWindow:
    """The window at time t0 for DCM state x0 (2, 2).

    `nominal` is the planner's plan; `current` has the same timing and the
    steps as executed or adjusted so far. Steps before the first decision step
    are taken from `current`, the rest from `nominal`. `reuse`: b and xi_f
    shared with other windows (timing candidates).
    """
    check_finite("t0", t0)
    x0 = np.asarray(x0, dtype=float).reshape(2, 2)
    if not np.isfinite(x0).all():
        raise ConfigError("DCM state x0 contains NaN or inf: must be finite (m, m/s)")
    if current.num_steps != nominal.num_steps:
        raise ConfigError(f"current plan has {current.num_steps} steps: must match the "
                          f"nominal plan ({nominal.num_steps})")
    n = nominal.num_steps
    phase = nominal.phase_at(t0)
    first = first_adjustable_step(nominal, t0, freeze_time, phase)
    decision = tuple(range(first, min(first + num_steps, n)))
    plan = nominal.with_steps([*current.steps[:first], *nominal.steps[first:]])
    after = (decision[-1] + 1) if decision else first
    t_end = plan.end_of_double_support(after) if after < n else plan.duration
    N = max(1, math.ceil((t_end - t0) / dt - 1e-9))
    t = t0 + dt * np.arange(1, N + 1)

    cop = build_cop_reference(plan, cop_config)
    cols = tuple(foot_index(j) for j in decision)
    F_dec, P_fixed = cop.split_feet(cols)

    t_N = float(t[-1])
    xi_f, xi_dot_f = (terminal_dcm(cop, omega, t_N) if reuse is None
                      else reuse.terminal(cop, omega, t_N))

    stance = plan.stance_foot(decision[0]) if decision else plan.foot_before_step(first, Side.LEFT)
    nominal_steps, sides = cop.kept(("decision steps", first, decision),
                                    lambda: _decision_steps(plan, decision, stance))
    feet, feet_sides = cop.kept(("feet",), lambda: _feet(plan))
    swinging = bool(decision) and phase.kind == PhaseKind.SINGLE and phase.step_index == decision[0]
    M = cop.M(t)
    return MpcWindow(
        t0=float(t0), dt=dt, t=t, b=omega.sample(t).b if reuse is None else reuse.b(omega, t),
        x0=x0, xi_f=xi_f, xi_dot_f=xi_dot_f,
        step_indices=decision, sides=sides, nominal=nominal_steps,
        current=np.array([[current.steps[j].x, current.steps[j].y, current.steps[j].yaw]
                          for j in decision]).reshape(-1, 3),
        stance=stance, M=M, F_dec=F_dec, P_fixed=P_fixed, plan=plan,
        feet_weights=M @ cop.F_e, feet=feet, feet_sides=feet_sides, decision_cols=cols,
        swing_time_left=plan.touchdown_time(decision[0]) - float(t0) if swinging else None,
    )
