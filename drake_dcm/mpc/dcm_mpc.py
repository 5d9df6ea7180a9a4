"""One DCM-MPC update as plain math: window -> condensation -> mixed-integer solve -> trajectories.

`DcmMpcSolver.solve` is what the `DcmMpc` LeafSystem, `drake-dcm plan` and
`drake-dcm bench mpc` call. It never raises on a solver failure: the status
says what happened and `ok` is False.
"""

from __future__ import annotations

import dataclasses as dc
import time

import numpy as np

from drake_dcm.cop_reference import CopReferenceConfig
from drake_dcm.footsteps import FootstepPlan
from drake_dcm.mpc.condense import CondensedCost, condense
from drake_dcm.mpc.config import MpcConfig
from drake_dcm.mpc.feasibility import (
    SoleRectangle,
    VrpConstraints,
    default_sole,
    swing_box,
    vrp_constraints,
)
from drake_dcm.mpc.program import StepConstraints, build_program, step_constraints
from drake_dcm.mpc.reference_solvers import ReferenceStatus, solve_with_gurobi, solve_with_scip
from drake_dcm.mpc.solver import ExactSolver, SolveResult
from drake_dcm.mpc.stats import MpcStatus
from drake_dcm.mpc.window import MpcWindow, WindowReuse, build_window
from drake_dcm.omega import OmegaTrajectory
from drake_dcm.reachability import TwoCircleRegion

#: the MPC status of a reference solver's (SCIP, Gurobi) status; any other is an error
_BACKEND_STATUS = {ReferenceStatus.OPTIMAL: MpcStatus.OPTIMAL,
                   ReferenceStatus.INFEASIBLE: MpcStatus.INFEASIBLE,
                   ReferenceStatus.TIME_LIMIT: MpcStatus.TIME_LIMIT}


@dc.dataclass(frozen=True)
class MpcSolution:
    """Result of one update (world frame, SI).

    steps: (m, 3) adjusted [x, y, yaw] of `window.step_indices`; if not ok,
    the current (last good) steps, which the trajectories then use.
    t: (N+1,) times t0..t_N; dcm, dcm_dot: (N+1, 2) planned DCM and rate;
    u: (N, 2) DCM accelerations; vrp: (N, 2) VRP of the planned DCM (eq. 9) at
    t_1..t_N; vrp_steps: (N, 2) VRP from the adjusted steps (eq. 19).
    solve_ms: condensation plus mixed-integer solve; window_ms: building the window.
    With status "cutoff" (no solution below the cutoff) the arrays t to
    vrp_steps are empty.
    """

    status: MpcStatus
    window: MpcWindow
    steps: np.ndarray
    objective: float
    gap: float
    solve_ms: float
    window_ms: float
    nodes: int
    t: np.ndarray
    dcm: np.ndarray
    dcm_dot: np.ndarray
    u: np.ndarray
    vrp: np.ndarray
    vrp_steps: np.ndarray
    detail: str = ""  # what failed, for status error

    @property
    def ok(self) -> bool:
        return self.status == MpcStatus.OPTIMAL


class DcmMpcSolver:
    """Solves the DCM-MPC of `config` at any time along a plan."""

    def __init__(self, config: MpcConfig | None = None,
                 cop_config: CopReferenceConfig | None = None,
                 sole: SoleRectangle | None = None) -> None:
        """`sole` is the robot's sole for `mpc.feasibility.cop_constraints`: by default
        `feasibility.sole_size` if set, else the default robot's (`models/humanoid.sdf`)."""
        self.config = config or MpcConfig()
        self.config.validate()
        self.cop_config = cop_config or CopReferenceConfig()
        self.weights = self.config.resolved_weights()
        self.region = TwoCircleRegion.from_config(self.config.reachability)
        feas = self.config.feasibility
        if feas.sole_size:
            sole = SoleRectangle.from_size(feas.sole_size)
        elif sole is None and feas.cop_constraints:
            sole = default_sole()
        self.sole = sole
        self._exact = ExactSolver()
        self._reuse = WindowReuse()  # what the windows of timing candidates and updates share
        if self.config.solver == "exact":
            for box in {False, feas.swing_reach}:
                self._exact.prepare(self.config.num_steps, self.config.num_segments, box,
                                    cuts=feas.cop_constraints)

    def window(self, nominal: FootstepPlan, current: FootstepPlan, t0: float, x0: np.ndarray,
               omega: OmegaTrajectory, share_tails: bool = False) -> MpcWindow:
        """`build_window` per the config; with `share_tails`, b and xi_f from the solver's
        `WindowReuse` (the timing candidates: equal up to rounding)."""
        c = self.config
        return build_window(nominal, current, t0, x0, omega, num_steps=c.num_steps, dt=c.dt,
                            freeze_time=c.freeze_time, cop_config=self.cop_config,
                            reuse=self._reuse if share_tails else None)

    def solve(self, nominal: FootstepPlan, current: FootstepPlan, t0: float, x0: np.ndarray,
              omega: OmegaTrajectory, *, swing_foot: np.ndarray | None = None,
              swing_time_left: float | None = None) -> MpcSolution:
        """The MPC at time t0 (s) from DCM state x0 (2, 2): rows x, y; columns pos., velocity.

        `swing_foot` (2, 2), same layout: the swing foot's sole centre, world
        frame, for `mpc.feasibility.swing_reach`; `swing_time_left` (s)
        overrides the plan's time to its touchdown.
        """
        t_start = time.perf_counter()
        self.start_update()
        window = self.window(nominal, current, t0, x0, omega)
        return self.solve_window(window, window_ms=1e3 * (time.perf_counter() - t_start),
                                 swing_foot=swing_foot, swing_time_left=swing_time_left)

    def programs(self, window: MpcWindow, swing_foot: np.ndarray | None = None,
                 swing_time_left: float | None = None, cost: CondensedCost | None = None
                 ) -> tuple[CondensedCost, StepConstraints, VrpConstraints | None]:
        """The condensed cost (`cost` if given: `condense(window, self.weights)`), step
        constraints and VRP rows of one window (per the config)."""
        c, feas = self.config, self.config.feasibility
        cost = condense(window, self.weights) if cost is None else cost
        box = (swing_box(window, swing_foot, feas.swing_max_acc, swing_time_left)
               if feas.swing_reach else None)
        cons = step_constraints(window, self.region, c.yaw_range, c.num_segments, box)
        vrp = None
        if feas.cop_constraints:
            vrp = vrp_constraints(window, self.sole, feas.cop_margin, c.yaw_range,
                                  feas.cop_penalty, feas.double_support_hull,
                                  feas.step_cop_margin)
        return cost, cons, vrp

    def start_update(self) -> None:
        """An MPC update begins (`solve`, `timing.search_timing`): forget what earlier ones
        left (`ExactSolver.start_update`), so that an update depends on its arguments only
        (the window tails of `WindowReuse` are kept: each is a function of its key); two
        contexts of one diagram can share the solver."""
        self._exact.start_update()

    def solve_window(self, window: MpcWindow, window_ms: float = 0.0, *,
                     swing_foot: np.ndarray | None = None,
                     swing_time_left: float | None = None,
                     programs: tuple | None = None, cutoff: float = np.inf,
                     target: float = np.inf) -> MpcSolution:
        """The MPC of a built window; `programs`: its `programs` if already built (then the
        swing arguments are not used).
        `cutoff` (exact solver): the solve may end with status "cutoff" once its optimum
        is known not to be below it; `target`: a probe's (cutoff -inf) stopping bound
        (`ExactSolver.solve`)."""
        c = self.config
        t_start = time.perf_counter()
        cost, cons, vrp = programs or self.programs(window, swing_foot, swing_time_left)
        if c.solver == "exact":
            res = self._exact.solve(cost, cons, rel_gap=c.rel_gap, time_limit=c.time_limit,
                                    x0=window.x0, vrp=vrp, cutoff=cutoff, target=target)
        else:
            res = self._solve_with_backend(window, cost, cons, vrp)
        solve_ms = 1e3 * (time.perf_counter() - t_start)
        return self._trajectories(window, cost, res, solve_ms, window_ms)

    def _solve_with_backend(self, window: MpcWindow, cost: CondensedCost, cons: StepConstraints,
                            vrp: VrpConstraints | None = None) -> SolveResult:
        """The same condensed program through a reference solver (SCIP or Gurobi)."""
        t_start = time.perf_counter()
        mp = build_program(window, cost, cons, self.weights, vrp=vrp)
        m = window.num_steps
        idx = [mp.prog.FindDecisionVariableIndex(v) for v in mp.steps.reshape(-1)]
        fn = solve_with_scip if self.config.solver == "scip" else solve_with_gurobi
        out = fn(mp.prog, rel_gap=self.config.rel_gap, time_limit_s=self.config.time_limit)
        status = _BACKEND_STATUS.get(out.status, MpcStatus.ERROR)
        detail = out.message or ("" if status != MpcStatus.ERROR else str(out.status))
        obj, gap = out.objective, out.gap
        steps = out.x[idx] if out.ok else None
        steps = steps.reshape(m, 3) if steps is not None else np.full((m, 3), np.nan)
        u = None
        if vrp is not None and out.ok:
            u = out.x[[mp.prog.FindDecisionVariableIndex(v) for v in mp.u.reshape(-1)]]
            u = u.reshape(-1, 2)
        return SolveResult(status, steps, obj, gap, 1e3 * (time.perf_counter() - t_start), 0, u,
                           detail)

    @staticmethod
    def _trajectories(window: MpcWindow, cost: CondensedCost, res: SolveResult,
                      solve_ms: float, window_ms: float) -> MpcSolution:
        if res.status == MpcStatus.CUTOFF:
            empty = np.zeros((0, 2))
            return MpcSolution(res.status, window, window.current, res.objective, res.gap,
                               solve_ms, window_ms, res.nodes, np.zeros(0), empty, empty, empty,
                               empty, empty, res.detail)
        ops = cost.blocks.ops
        ok = res.status == MpcStatus.OPTIMAL
        steps = res.steps if ok else window.current
        u = res.u if ok and res.u is not None else cost.accelerations(steps[:, :2])
        x0 = window.x0.T
        dcm = np.vstack([x0[0], ops.P0 @ x0 + ops.Pu @ u])
        dcm_dot = np.vstack([x0[1], ops.V0 @ x0 + ops.Vu @ u])
        vrp = ops.Y0 @ x0 + ops.Yu @ u
        t = np.concatenate([[window.t0], window.t])
        return MpcSolution(res.status, window, steps, res.objective, res.gap, solve_ms,
                           window_ms, res.nodes, t, dcm, dcm_dot, u, vrp,
                           window.vrp_from_steps(steps[:, :2]), res.detail)
