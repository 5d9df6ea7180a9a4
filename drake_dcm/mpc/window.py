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

from drake_dcm.cop_reference import CopReferenceConfig, build_cop_reference, foot_index
from drake_dcm.dcm_reverse import reverse_dcm_initial_value
from drake_dcm.footsteps import Footstep, FootstepPlan, PhaseKind
from drake_dcm.geometry import Side, wrap_angle
from drake_dcm.omega import OmegaTrajectory
from drake_dcm.validation import ConfigError, check_finite

FINE_DT = 0.01  # s, grid of the reverse-time integration that gives xi_f


def first_adjustable_step(plan: FootstepPlan, t: float, freeze_time: float) -> int:
    """Index of the first step that may still move at time t (num_steps if none)."""
    phase = plan.phase_at(t)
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
) -> MpcWindow:
    """The window at time t0 for DCM state x0 (2, 2).

    `nominal` is the planner's plan; `current` has the same timing and the
    steps as executed or adjusted so far. Steps before the first decision step
    are taken from `current`, the rest from `nominal`.
    """
    check_finite("t0", t0)
    x0 = np.asarray(x0, dtype=float).reshape(2, 2)
    if not np.all(np.isfinite(x0)):
        raise ConfigError("DCM state x0 contains NaN or inf: must be finite (m, m/s)")
    if current.num_steps != nominal.num_steps:
        raise ConfigError(f"current plan has {current.num_steps} steps: must match the "
                          f"nominal plan ({nominal.num_steps})")
    n = nominal.num_steps
    first = first_adjustable_step(nominal, t0, freeze_time)
    decision = tuple(range(first, min(first + num_steps, n)))
    plan = nominal.with_steps([*current.steps[:first], *nominal.steps[first:]])
    after = (decision[-1] + 1) if decision else first
    t_end = plan.end_of_double_support(after) if after < n else plan.duration
    N = max(1, math.ceil((t_end - t0) / dt - 1e-9))
    t = t0 + dt * np.arange(1, N + 1)

    cop = build_cop_reference(plan, cop_config)
    cols = [foot_index(j) for j in decision]
    fixed = [c for c in range(cop.F_e.shape[1]) if c not in cols]
    P_fixed = cop.P_s[:, :2] + cop.F_e[:, fixed] @ cop.feet[fixed, :2]

    # xi_f by reverse-time integration of the plan from its end back to t_N (eq. 11, row 0)
    t_N = float(t[-1])
    if t_N < cop.duration:
        nf = max(1, math.ceil((cop.duration - t_N) / FINE_DT))
        tf = np.linspace(t_N, cop.duration, nf + 1)
        vrp_f = cop.sample(tf)[:, :2]
        bf = omega.sample(tf).b
        xi_f = reverse_dcm_initial_value(bf, vrp_f, vrp_f[-1], tf[1] - tf[0])
        xi_dot_f = bf[0] * (xi_f - vrp_f[0])
    else:
        xi_f, xi_dot_f = cop.sample(np.array([t_N]))[0, :2], np.zeros(2)

    stance = plan.stance_foot(decision[0]) if decision else plan.foot_before_step(first, Side.LEFT)
    nominal_steps = np.array([[nominal.steps[j].x, nominal.steps[j].y, nominal.steps[j].yaw]
                              for j in decision]).reshape(-1, 3)
    # unwrap the yaws along the chain stance -> step 1 -> ... so limits compare true differences
    previous = stance.yaw
    for row in nominal_steps:
        row[2] = previous + wrap_angle(row[2] - previous)
        previous = row[2]
    all_feet = [plan.initial_left, plan.initial_right, *plan.steps]
    phase = nominal.phase_at(t0)
    swinging = bool(decision) and phase.kind == PhaseKind.SINGLE and phase.step_index == decision[0]
    M = cop.M(t)
    return MpcWindow(
        t0=float(t0), dt=dt, t=t, b=omega.sample(t).b, x0=x0, xi_f=xi_f, xi_dot_f=xi_dot_f,
        step_indices=decision, sides=tuple(nominal.steps[j].side for j in decision),
        nominal=nominal_steps,
        current=np.array([[current.steps[j].x, current.steps[j].y, current.steps[j].yaw]
                          for j in decision]).reshape(-1, 3),
        stance=stance, M=M, F_dec=cop.F_e[:, cols], P_fixed=P_fixed, plan=plan,
        feet_weights=M @ cop.F_e, feet=np.array([[f.x, f.y, f.yaw] for f in all_feet]),
        feet_sides=tuple(f.side for f in all_feet), decision_cols=tuple(cols),
        swing_time_left=plan.touchdown_time(decision[0]) - float(t0) if swinging else None,
    )
