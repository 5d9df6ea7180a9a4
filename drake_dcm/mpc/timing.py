"""Step timing adaptation: the MPC also chooses when the current swing lands.

At an update in single support whose swing is not frozen, the candidates are
the current step's single-support durations on a grid from the nominal
duration down to `min_single_support` (and, with `adapt_next`, the next
step's on the same grid); a candidate that would land less than
`min_remaining` after the update is infeasible, except the duration already
in effect. With `adapt_double_support`, an update in the double support
after step i (before step i + 1 lifts off) chooses that double support's
duration instead, on the grid from `max_double_support` down to
`min_double_support`, with the same rule for `min_remaining`. Each candidate
retimes the plan (every later phase shifts),
re-plans omega(t) for it, and is the MPC of section IV on that plan; its
objective is the eq. 20 optimum plus the timing cost

    weight * sum_j (T_j - T_j^nominal)^2      (s^2, over the adapted durations).

The search is exact over the discrete set: best first over lower bounds of
each candidate's total that are refined only when needed. Its timing cost
alone is one (eq. 20 and the rows' excess are sums of squares and of
positive parts), so a candidate whose timing cost is not below the incumbent
needs no window at all; with its window, the unconstrained minimum of its
condensed cost; with the VRP rows, the solver's probe (`ExactSolver.solve`
with cutoff -inf: the relaxation of the rows, with valid cuts of the step
constraints) either settles the candidate or gives a bound that is usually
within a fraction of a percent of its optimum, which orders the candidates
and prunes the rest. A probe runs the relaxation only until the candidate's
bound is no longer the lowest (or reaches the incumbent); a later probe
resumes it. A candidate popped with its tightest bound is solved
with the incumbent (minus its timing cost) as its cutoff, and the search
ends when the lowest bound is not below the incumbent. In the frozen end of
a phase (and in double support without `adapt_double_support`) the timing
stays as it is.

The trailing leg's reach (`MpcTimingConfig.trailing_reach`): a double support
may last longer than its nominal duration only while the CoM stays that close
(horizontally) to the sole that lifts next; further, the trailing knee reaches
full extension (its joint limit) before lift-off. With the CoM at its
measured horizontal velocity, that time (`trailing_reach_deadline`) bounds the
double-support candidates longer than the nominal one (the nominal timing and
shorter ones stay); if no candidate is left, the earliest one is kept.
"""

from __future__ import annotations

import dataclasses as dc
import heapq
import itertools
import time
from collections.abc import Callable

import numpy as np

from drake_dcm.footsteps import FootstepPlan, PhaseKind
from drake_dcm.mpc.condense import CondensedCost, condense_reusing
from drake_dcm.mpc.config import MpcTimingConfig
from drake_dcm.mpc.dcm_mpc import DcmMpcSolver, MpcSolution
from drake_dcm.mpc.stats import MpcStatus
from drake_dcm.mpc.window import MpcWindow
from drake_dcm.omega import OmegaTrajectory, omega_key

OmegaOf = Callable[[FootstepPlan], OmegaTrajectory]


@dc.dataclass(frozen=True)
class TimingCandidate:
    """Single-support durations (s) of the current step and of the next, and the double
    support after the current step (None: unchanged)."""

    step_index: int
    single_support: float | None
    next_single_support: float | None
    timing_cost: float
    double_support: float | None = None

    def apply(self, plan: FootstepPlan) -> FootstepPlan:
        return plan.retimed(self.step_index, self.single_support, self.next_single_support,
                            self.double_support)

    def in_effect(self, plan: FootstepPlan, retimed: FootstepPlan | None = None) -> bool:
        """Whether `plan` already has this timing (`retimed`: `self.apply(plan)` if built)."""
        new = self.apply(plan) if retimed is None else retimed
        return all(abs(a - b) < 1e-9 for a, b in zip(new.step_durations, plan.step_durations,
                                                     strict=True))


@dc.dataclass(frozen=True)
class TimingResult:
    """The chosen candidate (None when the timing was not adapted) and its MPC solution.

    plan: the current plan retimed (steps not yet replaced by the solution's);
    omega: omega(t) of that plan; objective: MPC objective plus timing cost.
    candidates / bounded / solved: feasible candidates, windows built for a
    bound, full mixed-integer solves. search_ms: the whole search; window_ms:
    the part of it spent building windows (and their omega).
    """

    solution: MpcSolution
    plan: FootstepPlan
    omega: OmegaTrajectory
    candidate: TimingCandidate | None
    objective: float
    candidates: int
    bounded: int
    solved: int
    search_ms: float
    window_ms: float


class OmegaForTiming:
    """omega(t) of retimed plans, from `plan_omega_of(plan)` (e.g. `OmegaPlanner.plan`), cached.

    omega depends on the timing only through the CoM height plan: on flat
    ground (every foot at one height) it is the same constant for every
    timing, so one constant trajectory (the planned end value) serves every
    candidate; otherwise each timing is
    planned once and kept (up to `size` timings).
    """

    def __init__(self, plan_omega_of: OmegaOf, size: int = 256) -> None:
        self._plan_omega_of = plan_omega_of
        self._size = size
        self._cache: dict[tuple, OmegaTrajectory] = {}

    def __call__(self, plan: FootstepPlan) -> OmegaTrajectory:
        key = omega_key(plan)
        omega = self._cache.get(key)
        if omega is None:
            if len(self._cache) >= self._size:
                self._cache.pop(next(iter(self._cache)))
            omega = self._plan_omega_of(plan)
            if key[0] == "flat":  # constant: two knots sample faster than the planner's grid
                omega = OmegaTrajectory.constant(float(omega.omega[-1]), omega.t_end)
            self._cache[key] = omega
        return omega


def _grid(nominal: float, config: MpcTimingConfig, lowest: float | None = None) -> list[float]:
    """Durations (s) from `nominal` down to `lowest` (default `min_single_support`) in steps
    of `grid`."""
    lowest = config.min_single_support if lowest is None else lowest
    k = int(np.floor((nominal - lowest) / config.grid + 1e-9))
    return [round(nominal - j * config.grid, 12) for j in range(max(k, 0) + 1)]


def trailing_reach_deadline(com: np.ndarray, com_vel: np.ndarray, sole: np.ndarray,
                            reach: float) -> float:
    """Time (s from now) when the CoM, moving at its horizontal velocity `com_vel` (m/s, W),
    is `reach` (m) from the trailing sole's centre `sole` (horizontal, W): 0 if it is that
    far already, inf if it never gets there. The root of |d + v tau| = reach with d =
    com - sole."""
    d = np.asarray(com, dtype=float)[:2] - np.asarray(sole, dtype=float)[:2]
    v = np.asarray(com_vel, dtype=float)[:2]
    c = float(d @ d) - reach * reach
    if c >= 0.0:
        return 0.0
    a, b = float(v @ v), float(d @ v)
    if a <= 1e-12:
        return np.inf
    return (-b + np.sqrt(b * b - a * c)) / a


def _double_support_candidates(nominal: FootstepPlan, current: FootstepPlan, t0: float,
                               config: MpcTimingConfig, freeze_time: float, i: int,
                               latest_liftoff: float = np.inf) -> list[TimingCandidate]:
    """Durations of the double support after step i (the update at t0 lies in it); those
    longer than the nominal one must end by `latest_liftoff` (s; when no candidate is
    left, the earliest one stays)."""
    earliest = t0 + max(config.min_remaining, freeze_time) - 1e-9
    start = current.touchdown_time(i)
    in_effect = current.double_support_durations[i]
    nominal_i = nominal.double_support_durations[i]
    grid = _grid(config.max_double_support, config, config.min_double_support)
    grid += [nominal_i] if all(abs(d - nominal_i) > 1e-9 for d in grid) else []
    ds = [d for d in grid if start + d >= earliest or abs(d - in_effect) < 1e-9]
    if not any(abs(d - in_effect) < 1e-9 for d in ds):
        ds.append(in_effect)
    if np.isfinite(latest_liftoff):
        reachable = [d for d in ds
                     if d <= nominal_i + 1e-9 or start + d <= latest_liftoff + 1e-9]
        ds = reachable or [min(ds, key=lambda d: (start + d < earliest, d))]
    out = [TimingCandidate(i, None, None, config.weight * (d - nominal_i) ** 2, float(d))
           for d in ds]
    out.sort(key=lambda c: (c.timing_cost, -c.double_support))
    return out


def timing_candidates(nominal: FootstepPlan, current: FootstepPlan, t0: float,
                      config: MpcTimingConfig, freeze_time: float,
                      latest_liftoff: float = np.inf) -> list[TimingCandidate]:
    """The feasible candidates at time t0 (s), cheapest timing first; empty when the timing
    is not adapted (double support, frozen swing, no steps).

    `nominal` gives the nominal durations, `current` the timing in effect;
    `latest_liftoff` (s) bounds when a double support may end (the trailing
    leg's reach).
    """
    if not current.steps:
        return []
    phase = current.phase_at(t0)
    if t0 >= phase.t_end - freeze_time - 1e-9:
        return []
    if phase.kind == PhaseKind.DOUBLE:
        i = phase.step_index
        if not config.adapt_double_support or not 0 <= i < current.num_steps - 1:
            return []
        return _double_support_candidates(nominal, current, t0, config, freeze_time, i,
                                          latest_liftoff)
    i = phase.step_index
    earliest = t0 + max(config.min_remaining, freeze_time) - 1e-9
    in_effect = current.single_support_duration(i)
    lift = current.liftoff_time(i)
    nominal_i = nominal.single_support_duration(i)
    firsts = [s for s in _grid(nominal_i, config)
              if lift + s >= earliest or abs(s - in_effect) < 1e-9]
    if not any(abs(s - in_effect) < 1e-9 for s in firsts):
        firsts.append(in_effect)  # the timing in effect is always a candidate
    nexts: list[float | None] = [None]
    nominal_next = None
    if config.adapt_next and i + 1 < current.num_steps:
        nominal_next = nominal.single_support_duration(i + 1)
        nexts = list(_grid(nominal_next, config))
    out = []
    for s, s2 in itertools.product(firsts, nexts):
        cost = (s - nominal_i) ** 2 + (0.0 if s2 is None else (s2 - nominal_next) ** 2)
        out.append(TimingCandidate(i, float(s), s2, config.weight * cost))
    out.sort(key=lambda c: (c.timing_cost, -c.single_support))
    return out


@dc.dataclass
class _Candidate:
    """A candidate's retimed plan, window (built in `window_ms`), omega, and its condensed
    cost and programs (`DcmMpcSolver.programs`) once computed."""

    plan: FootstepPlan
    window: MpcWindow
    omega: OmegaTrajectory
    window_ms: float
    cost: CondensedCost | None = None
    programs: tuple | None = None


def unconstrained_minimum(H: np.ndarray, g: np.ndarray, c: float) -> float:
    """min over v of 1/2 v'Hv + g'v + c for a positive semidefinite H (the bound)."""
    if not len(g):
        return float(c)
    v = np.linalg.lstsq(H, -g, rcond=None)[0]
    return float(0.5 * v @ H @ v + g @ v + c)


def search_timing(solver: DcmMpcSolver, nominal: FootstepPlan, current: FootstepPlan,
                  t0: float, x0: np.ndarray, omega_of: OmegaOf, *,
                  exhaustive: bool = False, latest_liftoff: float = np.inf,
                  **solve_kwargs) -> TimingResult:
    """The MPC at t0 with the timing chosen too: the global optimum over the candidates.

    Arguments as `DcmMpcSolver.solve`; `current` carries the timing in effect,
    `nominal` the planner's. `omega_of(plan)` plans omega(t) for a retimed plan
    (use an `OmegaForTiming`). `latest_liftoff` (s) bounds a double support's
    end (`timing_candidates`). `exhaustive` solves every candidate (no
    pruning), the brute-force reference of the tests. `solve_kwargs` (the swing
    arguments of `DcmMpcSolver.solve_window`) go to its `programs`. Candidates
    that fail to solve are skipped; if none is optimal the timing in effect is
    kept with its (failed) solution.
    """
    t_start = time.perf_counter()
    solver.start_update()
    config = solver.config.timing
    candidates = timing_candidates(nominal, current, t0, config, solver.config.freeze_time,
                                   latest_liftoff)

    window_ms = 0.0

    def window_of(plan: FootstepPlan, candidate: bool = True):
        """A candidate's window (with the shared parts of `window.WindowReuse`), or with
        `candidate` False the window of a direct solve."""
        nonlocal window_ms
        tw = time.perf_counter()
        omega = omega_of(plan)
        window = solver.window(nominal.with_timing(plan), plan, t0, x0, omega,
                               share_tails=candidate)
        ms = 1e3 * (time.perf_counter() - tw)
        window_ms += ms
        return window, omega, ms

    if not candidates:
        window, omega, w_ms = window_of(current, candidate=False)
        sol = solver.solve_window(window, window_ms=w_ms, **solve_kwargs)
        return TimingResult(sol, current, omega, None, sol.objective, 0, 0, 1,
                            1e3 * (time.perf_counter() - t_start), window_ms)

    retimed = {c: c.apply(current) for c in candidates}
    in_effect = {c: c.in_effect(current, retimed[c]) for c in candidates}

    # the timing in effect first (it goes first among equal bounds; equal totals go to the
    # candidate solved first)
    order = sorted(candidates, key=lambda c: not in_effect[c])
    best: tuple[float, TimingCandidate, MpcSolution, FootstepPlan, OmegaTrajectory] | None = None
    fallback = None
    solved = bounded = 0

    def solve(c: TimingCandidate, w: _Candidate, cutoff: float | None = None,
              target: float = np.inf) -> MpcSolution:
        nonlocal best, fallback, solved
        # a candidate whose optimum is not below the incumbent's minus its timing cost loses
        if cutoff is None:
            cutoff = np.inf if exhaustive or best is None else best[0] - c.timing_cost
        if w.programs is None:
            w.programs = solver.programs(w.window, cost=w.cost, **solve_kwargs)
        sol = solver.solve_window(w.window, window_ms=w.window_ms, programs=w.programs,
                                  cutoff=cutoff, target=target)
        solved += sol.status != MpcStatus.CUTOFF or cutoff > -np.inf
        if not sol.ok:
            if fallback is None and in_effect[c] and sol.status != MpcStatus.CUTOFF:
                fallback = (sol, w.plan, w.omega)
            return sol
        total = sol.objective + c.timing_cost
        if best is None or total < best[0]:
            best = (total, c, sol, w.plan, w.omega)
        return sol

    if exhaustive:
        for c in order:
            plan = retimed[c]
            w = _Candidate(plan, *window_of(plan))
            w.cost = condense_reusing(w.window, solver.weights)
            solve(c, w)
        bounded = len(order) - 1
    else:
        # best first over lazily refined lower bounds (module docstring); a queue entry is
        # (bound, order, stage): 0 no window yet, 1 to probe, 2 to solve
        probing = solver.config.solver == "exact" and solver.config.feasibility.cop_constraints
        queue = [(c.timing_cost, k, 0, c, None) for k, c in enumerate(order)]
        heapq.heapify(queue)
        while queue:
            bound, k, stage, c, data = heapq.heappop(queue)
            if best is not None and bound >= best[0]:
                break  # the lowest bound: no candidate left can win
            if stage == 0:  # its window and the unconstrained bound
                plan = retimed[c]
                window, omega, w_ms = window_of(plan)
                bounded += k > 0
                cost = condense_reusing(window, solver.weights)
                bound = max(bound, unconstrained_minimum(cost.H, cost.g, cost.c) + c.timing_cost)
                heapq.heappush(queue, (bound, k, 1 if probing else 2, c,
                                       _Candidate(plan, window, omega, w_ms, cost)))
            elif stage == 1:  # the probe: its optimum, or the relaxation's bound
                # only as far as it takes to no longer be the lowest bound
                target = min(queue[0][0] if queue else np.inf,
                             np.inf if best is None else best[0]) - c.timing_cost
                sol = solve(c, data, cutoff=-np.inf, target=target)
                if sol.status == MpcStatus.CUTOFF:
                    # above the target: perhaps stopped there, to be resumed if it is the lowest
                    # again; below: the relaxation is done
                    heapq.heappush(queue, (max(bound, sol.objective + c.timing_cost), k,
                                           1 if sol.objective > target else 2, c, data))
            else:
                solve(c, data)

    ms = 1e3 * (time.perf_counter() - t_start)
    if best is None:
        if fallback is None:
            window, omega, w_ms = window_of(current, candidate=False)
            fallback = (solver.solve_window(window, window_ms=w_ms, **solve_kwargs), current,
                        omega)
        sol, plan, omega = fallback
        return TimingResult(sol, plan, omega, None, sol.objective, len(candidates), bounded,
                            solved, ms, window_ms)
    total, c, sol, plan, omega = best
    return TimingResult(sol, plan, omega, c, total, len(candidates), bounded, solved, ms,
                        window_ms)
