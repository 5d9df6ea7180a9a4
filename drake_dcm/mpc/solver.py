"""Exact global solver of the condensed DCM-MPC (our method, on Drake's Clarabel).

The condensed problem (see `condense`) is a mixed-integer SOCP in the steps
alone: a convex quadratic cost, two Lorentz cones per step, linear yaw limits,
and the piecewise-linear sin/cos of eqs. 22-23. We solve it by branch and bound
on the segments, with three ingredients:

1. If the unconstrained minimiser of the cost is feasible, it is optimal.
2. Node relaxations use the convex-combination form of the piecewise-linear
   graph: theta, c, s = sum_k lambda_k (phi_k, cos phi_k, sin phi_k) with
   lambda >= 0, sum lambda = 1, and lambda_k = 0 outside the node's segments.
   It is the convex hull of the graph over those segments, the tightest convex
   relaxation, so a relaxation that lands on the graph is optimal for its node.
3. SOS2 branching at the breakpoint nearest the relaxed yaw, best-first, with
   the leaf containing the root's yaws solved first for an incumbent.

Each node is a small SOCP solved by Clarabel through one reused
MathematicalProgram whose coefficients and bounds are updated in place.

With `mpc.feasibility.cop_constraints` the program gains the VRP rows of
`feasibility`. Ingredient 1 becomes: the paper form's optimum (unconstrained,
or from branch and bound on the condensed program) is optimal if its planned
VRP keeps the rows. Otherwise the same branch and bound runs on nodes that
carry the DCM states (`program.add_dcm_states`), built once per window.
"""

from __future__ import annotations

import dataclasses as dc
import heapq
import time

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolutionResult, SolverOptions

from drake_dcm.mpc.condense import CondensedCost
from drake_dcm.mpc.config import MpcWeights
from drake_dcm.mpc.feasibility import VrpConstraints
from drake_dcm.mpc.program import StepConstraints, add_dcm_states
from drake_dcm.mpc.window import MpcWindow

FEAS_TOL = 1e-9  # m: cone tolerance of the unconstrained shortcut and of graph checks
VRP_TOL = 1e-9  # m: VRP row tolerance of the paper-form optimum's feasibility check


@dc.dataclass(frozen=True)
class SolveResult:
    """Outcome of one mixed-integer solve in the steps.

    status: "optimal", "infeasible", "time_limit" or "error: ...".
    steps: (m, 3) [x, y, yaw]; objective: eq. 20 value (with constants);
    gap: relative optimality gap proven; nodes: relaxations solved.
    u: (N, 2) DCM accelerations when they were decision variables (the VRP
    rows of `feasibility` bind), else None (they follow from the steps).
    """

    status: str
    steps: np.ndarray
    objective: float
    gap: float
    solve_ms: float
    nodes: int
    u: np.ndarray | None = None


class _NodeProgram:
    """The relaxation of one node, for a fixed number of steps m and segments L.

    With `box`, the swing box on step 0. With `full` = (window, weights, vrp),
    the program is the one of `feasibility` (DCM states as variables, eq. 20
    over them, the VRP rows) for that window instead of the condensed cost;
    a solve then returns x = [v, u (N, 2) flattened].
    """

    def __init__(self, m: int, L: int, box: bool = False, full=None) -> None:
        self.m, self.L = m, L
        prog = self.prog = MathematicalProgram()
        self.v = prog.NewContinuousVariables(3 * m, "v")  # [x, y, yaw] per step
        nl = max(m - 1, 0)
        self.lam = prog.NewContinuousVariables(nl, L + 1, "lam")
        if full is None:
            self.cost = prog.AddQuadraticCost(np.eye(3 * m), np.zeros(3 * m), 0.0, self.v,
                                              is_convex=True)
            self.x = self.v
        else:
            self.cost = None
            window, weights, vrp = full
            _, _, u = add_dcm_states(prog, window, weights, self.v, vrp)
            self.x = np.concatenate([self.v, u.reshape(-1)])
        self.yaw_box = prog.AddBoundingBoxConstraint(np.zeros(m), np.zeros(m), self.v[2::3])
        self.swing_box = (prog.AddBoundingBoxConstraint(-np.ones(2), np.ones(2), self.v[0:2])
                          if box else None)
        self.lam_box = prog.AddBoundingBoxConstraint(np.zeros(nl * (L + 1)),
                                                     np.ones(nl * (L + 1)), self.lam.reshape(-1))
        self.cones = []
        for j in range(m):
            for _ in range(2):
                if j == 0:
                    A = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
                    self.cones.append(prog.AddLorentzConeConstraint(A, np.zeros(3),
                                                                    self.v[0:2]))
                else:
                    x = np.concatenate([self.v[3 * j:3 * j + 2], self.v[3 * j - 3:3 * j - 1],
                                        self.lam[j - 1]])
                    self.cones.append(prog.AddLorentzConeConstraint(
                        np.zeros((3, 4 + L + 1)), np.zeros(3), x))
        self.yaw_diff = [prog.AddLinearConstraint(np.array([[1.0, -1.0]]), [0.0], [0.0],
                                                  [self.v[3 * j + 2], self.v[3 * j - 1]])
                         for j in range(1, m)]
        self.sum_one = [prog.AddLinearEqualityConstraint(np.ones((1, L + 1)), [1.0], self.lam[j])
                        for j in range(nl)]
        self.yaw_of_lam = [prog.AddLinearEqualityConstraint(
            np.zeros((1, L + 2)), [0.0], np.concatenate([[self.v[3 * j + 2]], self.lam[j]]))
            for j in range(nl)]
        self.solver = ClarabelSolver()
        self.options = SolverOptions()
        for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):  # the full form is larger:
            self.options.SetOption(self.solver.solver_id(), name,  # 1e-10 can stall it
                                   1e-10 if full is None else 1e-9)

    def load(self, cost: CondensedCost, cons: StepConstraints) -> None:
        """Put one window's data into the program."""
        m, L, r = self.m, self.L, cons.radius
        if self.cost is not None:
            self.cost.evaluator().UpdateCoefficients(cost.H, cost.g, cost.c, is_convex=True)
        if self.swing_box is not None:
            self.swing_box.evaluator().set_bounds(cons.swing_box[0], cons.swing_box[1])
        yaw_lo, yaw_hi = cons.yaw_domain[:, 0].copy(), cons.yaw_domain[:, 1].copy()
        yaw_lo[0] = max(yaw_lo[0], cons.stance_yaw + cons.yaw_lo[0])
        yaw_hi[0] = min(yaw_hi[0], cons.stance_yaw + cons.yaw_hi[0])
        self.yaw_box.evaluator().set_bounds(yaw_lo, yaw_hi)
        for j in range(m):
            for i, (ox, oy) in enumerate(cons.offsets[j]):
                cone = self.cones[2 * j + i].evaluator()
                if j == 0:
                    cx, cy = cons.stance_centers[i]
                    cone.UpdateCoefficients(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
                                            np.array([r, -cx, -cy]))
                    continue
                phi = cons.pwl[j - 1].breakpoints
                A = np.zeros((3, 4 + L + 1))
                A[1, [0, 2]] = [1.0, -1.0]
                A[2, [1, 3]] = [1.0, -1.0]
                A[1, 4:] = -(np.cos(phi) * ox - np.sin(phi) * oy)
                A[2, 4:] = -(np.sin(phi) * ox + np.cos(phi) * oy)
                cone.UpdateCoefficients(A, np.array([r, 0.0, 0.0]))
        for j in range(1, m):
            self.yaw_diff[j - 1].evaluator().set_bounds([cons.yaw_lo[j]], [cons.yaw_hi[j]])
        for j in range(m - 1):
            A = np.concatenate([[1.0], -cons.pwl[j].breakpoints])[None, :]
            self.yaw_of_lam[j].evaluator().UpdateCoefficients(A, [0.0])

    def solve(self, ranges: list[tuple[int, int]]) -> tuple[bool, float, np.ndarray, np.ndarray]:
        """Relaxation with step j's segments limited to ranges[j] = (first, last)."""
        ub = np.zeros((max(self.m - 1, 0), self.L + 1))
        for j, (a, b) in enumerate(ranges):
            ub[j, a:b + 2] = 1.0
        self.lam_box.evaluator().set_bounds(np.zeros(ub.size), ub.reshape(-1))
        result = self.solver.Solve(self.prog, None, self.options)
        if result.get_solution_result() != SolutionResult.kSolutionFound:
            return False, np.inf, np.zeros(len(self.x)), np.zeros(self.lam.shape)
        return (True, result.get_optimal_cost(), result.GetSolution(self.x),
                result.GetSolution(self.lam))


class ExactSolver:
    """Global branch and bound for the condensed MPC; programs are cached per (m, L, box)."""

    def __init__(self) -> None:
        self._nodes: dict[tuple[int, int, bool], _NodeProgram] = {}

    def prepare(self, max_steps: int, num_segments: int, box: bool = False) -> None:
        """Build the node programs for 1..max_steps steps ahead of time (not in a solve)."""
        for m in range(1, max_steps + 1):
            self._node(m, num_segments, box)

    def _node(self, m: int, L: int, box: bool = False) -> _NodeProgram:
        L = L if m > 1 else 0  # a single step has no sin/cos to approximate
        node = self._nodes.get((m, L, box))
        if node is None:
            node = self._nodes[(m, L, box)] = _NodeProgram(m, L, box)
        return node

    def solve(self, cost: CondensedCost, cons: StepConstraints, *, rel_gap: float = 1e-8,
              time_limit: float = 1.0, window: MpcWindow | None = None,
              weights: MpcWeights | None = None,
              vrp: VrpConstraints | None = None) -> SolveResult:
        """Global optimum of the condensed program, or with `vrp` (and its window and
        weights) of the program with the VRP rows of `feasibility`.

        The paper's program is a relaxation of the one with VRP rows, so its
        optimum is optimal for both when its planned VRP satisfies the rows:
        the unconstrained minimiser is checked against the cones and the rows;
        if it satisfies the rows but not the cones, the paper's program is
        solved and its optimum checked against the rows. Otherwise the program
        with the DCM states as variables (`program.add_dcm_states`) is solved
        by the same branch and bound.
        """
        t_start = time.perf_counter()
        m = cons.num_steps
        box = cons.swing_box is not None and m > 0
        L = cons.pwl[0].num_segments if cons.pwl else 0
        if m == 0 and vrp is None:
            return SolveResult("optimal", np.zeros((0, 3)), cost.c, 0.0, _ms(t_start), 0)
        # 1. the unconstrained minimiser, if feasible, is optimal
        v_free = np.linalg.solve(cost.H, -cost.g) if m else np.zeros(0)
        rows_ok = vrp is None or _vrp_ok(cost, vrp, v_free, window.x0.T)
        if rows_ok and cons.violation(v_free) <= FEAS_TOL:
            return SolveResult("optimal", v_free.reshape(m, 3), cost.cost(v_free), 0.0,
                               _ms(t_start), 0)
        if rows_ok:
            node = self._node(m, L, box)
            node.load(cost, cons)
            res = _branch_and_bound(node, cons, rel_gap, time_limit, t_start)
            if vrp is None or res.status != "optimal" or _vrp_ok(
                    cost, vrp, res.steps.reshape(-1), window.x0.T):
                return res
        node = _NodeProgram(m, L if m > 1 else 0, box, (window, weights, vrp))
        node.load(cost, cons)
        res, x = _branch_and_bound(node, cons, rel_gap, time_limit, t_start, return_x=True)
        u = x[3 * m:].reshape(-1, 2) if res.status == "optimal" else None
        return dc.replace(res, u=u)


def _vrp_ok(cost: CondensedCost, vrp: VrpConstraints, v_f: np.ndarray, x0: np.ndarray) -> bool:
    """Whether the paper-form plan of steps v_f (its optimal u) from x0 (2 state, 2 axes)
    keeps the VRP rows."""
    m = len(v_f) // 3
    u = cost.accelerations(v_f.reshape(m, 3)[:, :2])
    ops = cost.blocks.ops
    y = ops.Y0 @ x0 + ops.Yu @ u
    return bool(np.all(vrp.residual(v_f, y) <= VRP_TOL))


def _graph_error(cons: StepConstraints, v: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Distance of each relaxed (theta, c, s) from the piecewise-linear graph, per step."""
    err = np.zeros(len(cons.pwl))
    for j, pwl in enumerate(cons.pwl):
        s, c = pwl.evaluate(v[3 * j + 2])
        err[j] = abs(lam[j] @ pwl.sin_values - s) + abs(lam[j] @ pwl.cos_values - c)
    return err


def _branch_and_bound(node: _NodeProgram, cons: StepConstraints, rel_gap: float,
                      time_limit: float, t_start: float, return_x: bool = False):
    """Best-first branch and bound; the SolveResult, and with `return_x` also the best x."""
    res, x = _branch_and_bound_x(node, cons, rel_gap, time_limit, t_start)
    return (res, x) if return_x else res


def _branch_and_bound_x(node: _NodeProgram, cons: StepConstraints, rel_gap: float,
                        time_limit: float, t_start: float) -> tuple[SolveResult, np.ndarray]:
    m, L = node.m, node.L
    root = [(0, L - 1)] * max(m - 1, 0)
    ok, bound, v, lam = node.solve(root)
    solved = 1
    if not ok:
        return SolveResult("infeasible", np.full((m, 3), np.nan), np.inf, np.inf,
                           _ms(t_start), solved), v
    best_val, best_v = np.inf, None

    def consider(val: float, v_node: np.ndarray, lam_node: np.ndarray) -> bool:
        nonlocal best_val, best_v
        if np.all(_graph_error(cons, v_node, lam_node) <= FEAS_TOL) and val < best_val:
            best_val, best_v = val, v_node
            return True
        return False

    if not consider(bound, v, lam) and m > 1:
        # incumbent: the leaf of the segments that hold the root's relaxed yaws
        leaf = [(p.segment(v[3 * j + 2]),) * 2 for j, p in enumerate(cons.pwl)]
        ok_leaf, val, v_leaf, lam_leaf = node.solve(leaf)
        solved += 1
        if ok_leaf:
            consider(val, v_leaf, lam_leaf)

    heap = [(bound, 0, root, v, lam)]
    counter = 1
    lower = bound
    while heap:
        lower = heap[0][0]
        if best_v is not None and lower >= best_val - rel_gap * max(1.0, abs(best_val)):
            break
        if time.perf_counter() - t_start > time_limit:
            break
        parent_bound, _, ranges, v_p, lam_p = heapq.heappop(heap)
        err = _graph_error(cons, v_p, lam_p)
        if np.all(err <= FEAS_TOL):
            continue  # already counted as an incumbent
        j = int(np.argmax(err))
        a, b = ranges[j]
        phi = cons.pwl[j].breakpoints
        # SOS2 branch at the breakpoint strictly inside the range nearest the relaxed yaw
        split = int(np.clip(np.argmin(np.abs(phi[a + 1:b + 1] - v_p[3 * j + 2])) + a + 1, a + 1, b))
        for child in ((a, split - 1), (split, b)):
            ranges_c = list(ranges)
            ranges_c[j] = child
            ok_c, val_c, v_c, lam_c = node.solve(ranges_c)
            solved += 1
            if not ok_c or val_c >= best_val:
                continue
            if not consider(val_c, v_c, lam_c):
                heapq.heappush(heap, (max(val_c, parent_bound), counter, ranges_c, v_c, lam_c))
                counter += 1
    if best_v is None:
        status = "time_limit" if heap else "infeasible"
        return (SolveResult(status, np.full((m, 3), np.nan), np.inf, np.inf, _ms(t_start),
                            solved), v)
    lower = min(lower, best_val) if heap else best_val
    gap = max(0.0, (best_val - lower) / max(1.0, abs(best_val)))
    status = "optimal" if gap <= rel_gap else "time_limit"
    return (SolveResult(status, best_v[:3 * m].reshape(m, 3), best_val, gap, _ms(t_start),
                        solved), best_v)


def _ms(t_start: float) -> float:
    return 1e3 * (time.perf_counter() - t_start)
