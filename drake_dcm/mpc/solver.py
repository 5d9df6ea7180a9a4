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
VRP keeps the rows. Otherwise the same branch and bound runs with the rows,
in the condensed variables and by cutting planes (`_VrpCuts`):

- With e_a = R1 u_a + Z p_a + z_a per axis (the QR of `condense`), eq. 20 is
  1/2 ||e||^2 plus the condensed cost of the steps, and the VRP of eq. 9 is
  y_a = y_free_a(p) + G e_a with G = Yu R1^-1, affine in (e, p).
- A node keeps only a set S of the rows (with their L1 excess), and e only
  in the row space of S's e-coefficients (any other part of e costs and
  changes no row in S), so it has |S| + 3m + lambda variables.
- After a solve every row is checked; violated rows join S (for all later
  nodes: they are rows of the problem) and the node is solved again. The
  node's optimum with a subset of the rows is a lower bound of the node's
  optimum with all rows, and equal to it once it violates none: each node's
  bound and solution are those of the full node program, so the branch and
  bound stays exact.
- A node is first solved by the rows' active set (`_CutNode`): with the
  rows of S split into inactive, binding and exceeded, the minimum over e
  is a least-squares term in the steps, so the node is the paper form's node
  program (steps and lambda, a few variables) with that term; the KKT
  conditions of the node with the rows of S (the binding rows' multipliers
  in [0, penalty], the other rows on their side) confirm it, or the split
  is updated. A node that does not settle that way goes to the cut program
  (Clarabel over the rows and e, up to hundreds of dense rows).

Before any node program, the rows' relaxation (`_CopRelaxation`): eq. 20
with the L1 excess of the rows, the reachability cones, yaw limits and swing
box replaced by cuts that every feasible point keeps (`_step_cuts`), solved
in numpy through its dual, a box-constrained QP in the multipliers (mu in
[0, penalty] for the rows, >= 0 for the cuts), by row and cut generation.
Any multipliers in the box give a valid lower bound (weak duality), so its
value cuts off a timing candidate at once or orders the candidates (the
search of `timing` probes them with cutoff -inf); when the relaxation's
minimiser keeps every step constraint, with the duality gap closed, it is
the optimum of the whole program (a relaxation's optimum that is feasible is
optimal), found without a node program. Otherwise its rows with mu > 0 or
binding seed S. A relaxation starts from the point of the timing search's
relaxation with the highest bound so far (its multipliers by row key, scaled
to the best of [0, 1], and its step cuts when the step constraints are the
same), and a resumed one takes that point when it bounds higher: the
candidates of one update share their rows and step constraints, so their
relaxations need few rounds each.
"""

from __future__ import annotations

import dataclasses as dc
import heapq
import math
import time

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolutionResult, SolverOptions
from scipy.linalg.lapack import dgeqp3, dorgqr, dposv, dtrtrs

from drake_dcm.mpc.condense import CondensedCost, vrp_gain
from drake_dcm.mpc.feasibility import VrpConstraints
from drake_dcm.mpc.program import StepConstraints
from drake_dcm.mpc.stats import MpcStatus

FEAS_TOL = 1e-9  # m: cone tolerance of the unconstrained shortcut and of graph checks
VRP_TOL = 1e-9  # m: VRP row tolerance (the paper-form optimum's check, and the cuts)
RETRY_TOL = 1e-8  # Clarabel tolerances of a cut program's second try
BIND_TOL = 1e-6  # m: a row within this of its bound at an optimum seeds the next solve
CUT_CAPACITIES = (16, 32, 48, 64, 96, 128, 192, 256, 384, 512)  # rows per cut program
RELAX_ROUNDS = 20  # row and cut generation rounds of the relaxation
RELAX_ITERATIONS = 200  # active-set iterations of a box QP
PREPARED_CACHE = 32  # windows whose rows and relaxation are kept
STEP_CUT_ROUNDS = 6  # rounds of step cuts in the relaxation
ACTIVE_SET_ROUNDS = 16  # splits of the rows a node tries before its cut program
RANK_TOL = 1e-9  # relative pivot of the binding rows' QR below which a row is dependent
REFINE_ROUNDS = 2  # iterative refinement of the binding rows' multipliers
MU_TOL = 1e-9  # relative to the penalty: a binding row's multiplier outside [0, penalty]


@dc.dataclass(frozen=True)
class SolveResult:
    """Outcome of one mixed-integer solve in the steps.

    status: optimal, infeasible, time_limit, cutoff or error (`detail` says what failed).
    steps: (m, 3) [x, y, yaw]; objective: eq. 20 value (with constants);
    gap: relative optimality gap proven; nodes: relaxations solved.
    u: (N, 2) DCM accelerations when they were decision variables (the VRP
    rows of `feasibility` bind), else None (they follow from the steps).
    """

    status: MpcStatus
    steps: np.ndarray
    objective: float
    gap: float
    solve_ms: float
    nodes: int
    u: np.ndarray | None = None
    detail: str = ""


_SETTLED = (SolutionResult.kSolutionFound, SolutionResult.kInfeasibleConstraints)


class _RelaxationError(RuntimeError):
    """A node relaxation that Clarabel neither solved nor proved infeasible."""


class _NodeProgram:
    """The relaxation of one node, for a fixed number of steps m and segments L.

    With `box`, the swing box on step 0. With `cap` > 0, room for up to `cap`
    VRP rows in the form of `_VrpCuts` (`set_rows`): variables t (cap) for e
    in the rows' row space and the rows' excess (cap); a solve then returns
    x = [v, t].
    """

    def __init__(self, m: int, L: int, box: bool = False, cap: int = 0,
                 aux: bool = False) -> None:
        self.m, self.L, self.cap = m, L, cap
        prog = self.prog = MathematicalProgram()
        self.v = prog.NewContinuousVariables(3 * m, "v")  # [x, y, yaw] per step
        nl = max(m - 1, 0)
        self.lam = prog.NewContinuousVariables(nl, L + 1, "lam")
        self.cost = (prog.AddQuadraticCost(np.eye(3 * m), np.zeros(3 * m), 0.0, self.v,
                                           is_convex=True) if m else None)
        self.constant = 0.0  # the cost's constant when there is no step (no cost term)
        self.x = self.v
        if cap:
            self.t = prog.NewContinuousVariables(cap, "t")
            self.excess = prog.NewContinuousVariables(cap, "excess")
            prog.AddQuadraticCost(np.eye(cap), np.zeros(cap), 0.0, self.t, is_convex=True)
            self.penalty = prog.AddLinearCost(np.ones(cap), 0.0, self.excess)
            prog.AddBoundingBoxConstraint(np.zeros(cap), np.full(cap, np.inf), self.excess)
            self.rows = prog.AddLinearConstraint(
                np.zeros((cap, 2 * cap + 3 * m)), np.full(cap, -np.inf), np.ones(cap),
                np.concatenate([self.t, self.v, self.excess]))
            self.x = np.concatenate([self.v, self.t])
        if aux:  # 1/2 ||z||^2 with z = R v - d (`set_aux`)
            z = prog.NewContinuousVariables(3 * m, "z")
            prog.AddQuadraticCost(np.eye(3 * m), np.zeros(3 * m), 0.0, z, is_convex=True)
            self.aux = prog.AddLinearEqualityConstraint(
                np.hstack([np.eye(3 * m), -np.eye(3 * m)]), np.zeros(3 * m),
                np.concatenate([z, self.v]))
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
        self.retry_options = SolverOptions()
        for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
            self.options.SetOption(self.solver.solver_id(), name, 1e-10)
            self.retry_options.SetOption(self.solver.solver_id(), name, RETRY_TOL)

    def set_aux(self, R: np.ndarray, d: np.ndarray) -> None:
        """The cost term 1/2 ||R v - d||^2 (R (3m, 3m)) of a program built with `aux`."""
        self.aux.evaluator().UpdateCoefficients(np.hstack([np.eye(3 * self.m), -R]), -d)

    def set_rows(self, C_t: np.ndarray, B: np.ndarray, h: np.ndarray, penalty: float) -> None:
        """Rows C_t t + B v - excess <= h (k <= cap rows, C_t (k, r) with r <= cap)."""
        k, r = C_t.shape
        A = np.zeros((self.cap, 2 * self.cap + 3 * self.m))
        A[:k, :r] = C_t
        A[:k, self.cap:self.cap + 3 * self.m] = B
        A[np.arange(k), self.cap + 3 * self.m + np.arange(k)] = -1.0
        ub = np.ones(self.cap)
        ub[:k] = h
        self.rows.evaluator().UpdateCoefficients(A, np.full(self.cap, -np.inf), ub)
        self.penalty.evaluator().UpdateCoefficients(np.full(self.cap, penalty), 0.0)

    def set_cost(self, H: np.ndarray, g: np.ndarray, c: float) -> None:
        """The quadratic cost 1/2 v'Hv + g'v + c of the steps."""
        if self.cost is None:
            self.constant = c
        else:
            self.cost.evaluator().UpdateCoefficients(H, g, c, is_convex=True)

    def load(self, cost: CondensedCost, cons: StepConstraints) -> None:
        """Put one window's data into the program."""
        m, L, r = self.m, self.L, cons.radius
        self.set_cost(cost.H, cost.g, cost.c)
        if self.swing_box is not None:
            self.swing_box.evaluator().set_bounds(cons.swing_box[0], cons.swing_box[1])
        if m:  # (at the end of the plan no step is left to adjust)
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
        if self.cap and result.get_solution_result() not in _SETTLED:
            # the cut programs are denser: retry a stalled solve at looser tolerances, and
            # never take a relaxation that did not solve for an infeasible node
            result = self.solver.Solve(self.prog, None, self.retry_options)
            if result.get_solution_result() not in _SETTLED:
                raise _RelaxationError(str(result.get_solution_result()))
        if result.get_solution_result() != SolutionResult.kSolutionFound:
            return False, np.inf, np.zeros(len(self.x)), np.zeros(self.lam.shape)
        return (True, result.get_optimal_cost() + self.constant, result.GetSolution(self.x),
                result.GetSolution(self.lam))


class _VrpCuts:
    """The VRP rows of one window in the variables (e, v) of the module docstring.

    Row r: C[r] e + B[r] v - excess_r <= h[r], with e = [e_x (N), e_y (N)].
    `active` is the set S of rows the node programs carry, in order of addition.
    """

    def __init__(self, cost: CondensedCost, vrp: VrpConstraints, x0: np.ndarray) -> None:
        ops, N = cost.blocks.ops, cost.R1.shape[0]
        m = cost.Z.shape[1]
        self.cost, self.penalty = cost, vrp.penalty
        G = cost.factor.vrp_gain if cost.factor else vrp_gain(cost.R1, ops)  # Yu R1^-1
        c0 = ops.Y0 @ x0 - G @ cost.z  # VRP at e = 0, p = 0 (N, 2)
        Gz = -G @ cost.Z  # its rate in p_a (N, m)
        k, nx, ny = vrp.sample, vrp.normals[:, 0], vrp.normals[:, 1]
        # row r: [nx_r G[k_r], ny_r G[k_r]]
        self.C = (vrp.normals[:, :, None] * G.take(k, axis=0)[:, None, :]).reshape(len(k), 2 * N)
        self._G, self._normals, self._sample = G, vrp.normals, k
        # G G', once `gram` needs it
        self._GG: np.ndarray | None = cost.factor.vrp_gram if cost.factor else None
        self.B = vrp.A_p.copy()
        self.B[:, 0::3] += nx[:, None] * Gz[k]
        self.B[:, 1::3] += ny[:, None] * Gz[k]
        self.h = vrp.ub - nx * c0[k, 0] - ny * c0[k, 1]
        self.N, self.m, self.keys = N, m, vrp.keys
        self.num_rows = len(self.h)
        self.active: list[int] = []
        self._in_active = np.zeros(self.num_rows, dtype=bool)  # S as a mask
        self._basis, self._basis_rows = np.zeros((2 * N, 0)), 0

    def add(self, v: np.ndarray, e: np.ndarray | None = None) -> bool:
        """Add the rows that (v, e) violates to S (e None: zero); whether there were any."""
        res = self.B @ v - self.h if e is None else self.C @ e + self.B @ v - self.h
        return self.include(((res > VRP_TOL) & ~self._in_active).nonzero()[0])

    def include(self, rows: np.ndarray) -> bool:
        """Add `rows` (increasing indices, e.g. from `nonzero`) to S; whether any was not in
        it yet."""
        new = rows[~self._in_active[rows]]
        if not new.size:
            return False
        self.active.extend(int(r) for r in new)
        self._in_active[new] = True
        return True

    def _update_basis(self) -> None:
        """U: an orthonormal basis of the row space of S's e-coefficients (for the cut
        program; kept until S grows)."""
        if self._basis_rows != len(self.active):
            U, sv, _ = np.linalg.svd(self.C[self.active].T, full_matrices=False)
            self._basis = U[:, sv > 1e-12 * sv[0]] if sv.size and sv[0] > 0 else U[:, :0]
            self._basis_rows = len(self.active)

    def gram(self, rows: np.ndarray) -> np.ndarray:
        """C_rows C_rows': row r's e-coefficients are n_r (x) G[k_r], so (C C')_rs =
        n_r'n_s (G G')_{k_r k_s}."""
        if self._GG is None:
            self._GG = self._G @ self._G.T
        n, k = self._normals[rows], self._sample[rows]
        return (n @ n.T) * self._GG.take(k, 0).take(k, 1)

    def rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(C_S U, B_S, h_S): the rows of S over t, with e = U t."""
        self._update_basis()
        S = self.active
        return self.C[S] @ self._basis, self.B[S], self.h[S]

    def e_of(self, t: np.ndarray) -> np.ndarray:
        """e = U t for the t of a cut program with the rows of `rows`."""
        return self._basis @ t[:self._basis.shape[1]]

    def binding_keys(self, v: np.ndarray, e: np.ndarray) -> np.ndarray:
        """Keys of the rows of S that bind or are exceeded at (v, e)."""
        if self.keys is None or not self.active:
            return np.zeros(0, np.int64)
        S = np.asarray(self.active)
        res = self.C[S] @ e + self.B[S] @ v - self.h[S]
        return self.keys[S[res > -BIND_TOL]]

    def accelerations(self, v: np.ndarray, e: np.ndarray) -> np.ndarray:
        """DCM accelerations (N, 2) of steps v and e: u_a = R1^-1 (e_a - Z p_a - z_a)."""
        p = v.reshape(-1, 3)[:, :2]
        rhs = e.reshape(2, self.N).T - self.cost.z - (self.cost.Z @ p if p.size else 0.0)
        return _solve_triangular(self.cost.R1, rhs)


@dc.dataclass
class _Relaxation:
    """Outcome of `_CopRelaxation.solve`: `bound` is a valid lower bound of the program's
    optimum; (v, e) the relaxation's minimiser for the multipliers `mu` (over all rows),
    `value` the program's objective at it when v keeps the step constraints (else inf)."""

    bound: float
    value: float
    v: np.ndarray
    e: np.ndarray
    mu: np.ndarray

    @staticmethod
    def none(m: int, cuts: _VrpCuts) -> _Relaxation:
        """No relaxation: no bound, no point."""
        return _Relaxation(-np.inf, np.inf, np.zeros(3 * m), np.zeros(cuts.C.shape[1]),
                           np.zeros(cuts.num_rows))


@dc.dataclass(frozen=True)
class _Start:
    """A point of a relaxation's box: row multipliers (R,), step cuts Bs v <= hs and their
    multipliers (>= 0)."""

    mu_rows: np.ndarray
    Bs: np.ndarray
    hs: np.ndarray
    mu_steps: np.ndarray


def _same_constraints(a: StepConstraints, b: StepConstraints) -> bool:
    """Whether two windows have the same step constraints (so the same valid step cuts)."""
    if a is b:
        return True
    if a.num_steps != b.num_steps or (a.swing_box is None) != (b.swing_box is None):
        return False
    arrays = [(a.stance_centers, b.stance_centers), (a.yaw_lo, b.yaw_lo), (a.yaw_hi, b.yaw_hi),
              (a.yaw_domain, b.yaw_domain), *zip(a.offsets, b.offsets, strict=True),
              *((p.breakpoints, q.breakpoints) for p, q in zip(a.pwl, b.pwl, strict=True))]
    if a.swing_box is not None:
        arrays.append((a.swing_box, b.swing_box))
    return (a.radius == b.radius and a.stance_yaw == b.stance_yaw
            and all(np.array_equal(x, y) for x, y in arrays))


class _CopRelaxation:
    """The relaxation of the program with the VRP rows (module docstring).

    Primal: min over (v, e) of 1/2 v'Hv + g'v + c + 1/2 ||e||^2
    + penalty * sum_r max(0, C_r e + B_r v - h_r). With multipliers mu in
    [0, penalty]^R, penalty * max(0, z) >= mu z, so the Lagrangian's minimum
    (over v and e, unconstrained: v = -H^-1 (g + B'mu), e = -C'mu)

        D(mu) = c - 1/2 (g + B'mu)' H^-1 (g + B'mu) - 1/2 ||C'mu||^2 - mu'h

    is a lower bound of the primal, and so of the program (which adds
    constraints), for every mu in the box; a cut a'v <= b that the program
    keeps adds nu (a'v - b) <= 0 with nu >= 0 and the same form (B, h gain
    the row, C a zero row). Strong duality makes the maximum of
    D the primal's optimum: the box-constrained QP min 1/2 mu'Q mu + l'mu with
    Q = C C' + B H^-1 B', l = h - B v_free, solved over a growing subset of the
    rows (the rest at mu = 0, still a point of the box) by an active-set method.
    `solve` runs it up to a target bound and resumes it on a later call.
    """

    def __init__(self, cost: CondensedCost, cuts: _VrpCuts, cons: StepConstraints,
                 rel_gap: float, start: _Start | None = None) -> None:
        """The relaxation of one window from `start` (row multipliers and step cuts; default
        none) (`solve` runs it)."""
        n = len(cost.g)
        start = start or _Start(np.zeros(cuts.num_rows), np.zeros((0, n)), np.zeros(0),
                                np.zeros(0))
        self.cost, self.cuts, self._cons, self._rel_gap = cost, cuts, cons, rel_gap
        # L^-1 for H = L L' (a singular H raises LinAlgError)
        self.linv = (_solve_triangular(np.linalg.cholesky(cost.H), np.eye(n), lower=True)
                     if n else np.zeros((0, 0)))
        self.v_free = self._hinv(-cost.g)
        self.Bs, self.hs = start.Bs, start.hs  # step cuts Bs v <= hs
        self._BL = self._lin = None  # L^-1 B' and l over all rows (`_dual_qp`)
        # the state of `solve`: mu (rows, then step cuts), the subset S of the box QP, ...
        self._mu = np.concatenate([np.clip(start.mu_rows, 0.0, cuts.penalty),
                                   np.maximum(start.mu_steps, 0.0)])
        # the subset S of the box QP (rows, then step cuts): the start's rows and cuts
        self._in_S = self._mu > 0
        if self._mu.any():  # the best of the start scaled by [0, 1] (D is a concave quadratic)
            D0 = cost.c + 0.5 * float(cost.g @ self.v_free)  # D(0): no rows
            D_half, D_one = self.minimiser(0.5 * self._mu)[0], self.minimiser(self._mu)[0]
            curv = 4.0 * (D_one - 2.0 * D_half + D0)  # D(a) = D0 + slope a + curv a^2 / 2
            slope = D_one - D0 - 0.5 * curv
            self._mu *= float(np.clip(-slope / curv, 0.0, 1.0)) if curv < 0 else float(
                slope > 0)
        self._solved = False  # whether mu is the box QP's optimum over S
        self._step_rounds, self._D_cut = 0, -np.inf
        self._rounds = 0  # points evaluated (at most RELAX_ROUNDS)
        self._point = None  # `_evaluate` at mu, once done
        self._best = None  # (D, v, e, row multipliers, value) of the best D so far
        self._best_steps = np.zeros(0)  # and the step cuts' multipliers there
        self._done = False

    def _hinv(self, x: np.ndarray) -> np.ndarray:
        return self.linv.T @ (self.linv @ x)

    def minimiser(self, mu: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """(D(mu), v, e) for mu = [row multipliers (R,) in the box, step cut multipliers >= 0]."""
        cuts, R = self.cuts, self.cuts.num_rows
        nz = mu[:R].nonzero()[0]
        mu_nz = mu[nz]
        Bmu = cuts.B.take(nz, 0).T @ mu_nz + self.Bs.T @ mu[R:]
        v = self.v_free - self._hinv(Bmu)
        e = -(cuts.C.take(nz, 0).T @ mu_nz)
        q = self.cost.g + Bmu  # D = c - 1/2 q'H^-1 q - 1/2 e'e - mu'h with H^-1 q = -v
        D = (self.cost.c + 0.5 * float(q @ v) - 0.5 * float(e @ e)
             - float(mu_nz @ cuts.h[nz]) - float(mu[R:] @ self.hs))
        return D, v, e

    def primal(self, v: np.ndarray, e: np.ndarray) -> tuple[float, np.ndarray]:
        """The primal objective at (v, e) over all rows, and the rows' residuals."""
        cuts = self.cuts
        res = cuts.C @ e + cuts.B @ v - cuts.h
        value = (self.cost.cost(v) + 0.5 * float(e @ e)
                 + cuts.penalty * float(np.sum(np.maximum(res, 0.0))))
        return value, res

    def step_cuts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Bs, hs, their multipliers at the best D so far: cuts added since, at 0)."""
        mu = np.zeros(len(self.hs))
        mu[:len(self._best_steps)] = self._best_steps
        return self.Bs, self.hs, mu

    @property
    def done(self) -> bool:
        """Whether `solve` has finished (a later call returns the same, and `offer` is
        ignored)."""
        return self._done

    def offer(self, start: _Start) -> None:
        """Go on from `start`, another relaxation's point (its step cuts join this one's, the
        cuts of this one's alone at 0), if it gives a higher D than the best so far: any
        point of the box is valid."""
        if self._done or self._best is None or not (start.mu_rows.any() or start.mu_steps.any()):
            return
        index = {b.tobytes() + h.tobytes(): i
                 for i, (b, h) in enumerate(zip(self.Bs, self.hs, strict=True))}
        mu_own, new = np.zeros(len(self.hs)), []
        for k, (b, h) in enumerate(zip(start.Bs, start.hs, strict=True)):
            i = index.get(b.tobytes() + h.tobytes())
            if i is None:
                new.append(k)
            else:
                mu_own[i] = start.mu_steps[k]
        mu = np.concatenate([np.clip(start.mu_rows, 0.0, self.cuts.penalty), mu_own,
                             np.maximum(start.mu_steps[new], 0.0)])
        Bs, hs = self.Bs, self.hs
        self.Bs, self.hs = np.vstack([Bs, start.Bs[new]]), np.concatenate([hs, start.hs[new]])
        if self.minimiser(mu)[0] <= self._best[0]:
            self.Bs, self.hs = Bs, hs
            return
        self._mu = mu
        self._in_S = np.concatenate([self._in_S, np.zeros(len(new), dtype=bool)]) | (mu > 0)
        self._solved, self._point = False, None

    def solve(self, target: float = np.inf) -> _Relaxation:
        """Maximise D, adding the rows that the minimiser violates, and then the step cuts
        (`_step_cuts`) that it violates. Stops early once the bound reaches `target`; a
        later call with a higher target resumes where this one stopped."""
        R = self.cuts.num_rows
        while not self._done:
            if self._point is None:
                if self._rounds == RELAX_ROUNDS:
                    self._done = True
                    break
                self._rounds += 1
                self._point = self._evaluate()
            D, v, value, res, feasible = self._point
            if D >= target:
                break
            if feasible and value - D <= self._rel_gap * max(1.0, abs(value)):
                self._done = True
                break
            new = ((res > VRP_TOL) & ~self._in_S[:R]).nonzero()[0]
            if not new.size and self._solved:
                stalled = self._step_rounds and D - self._D_cut <= 1e-9 * max(1.0, abs(D))
                if feasible or self._step_rounds >= STEP_CUT_ROUNDS or stalled:
                    self._done = True
                    break
                self._D_cut = D
                # valid halfspaces of the step constraints that v violates (row indices R..)
                a, b = _step_cuts(self._cons, v)
                if not len(b):
                    self._done = True
                    break
                self._step_rounds += 1
            elif not feasible:  # rows join too: the cuts that v violates join them at once
                a, b = _step_cuts(self._cons, v)
            else:
                b = ()
            if len(b):
                new = np.concatenate([new, R + len(self.hs) + np.arange(len(b))])
                self.Bs, self.hs = np.vstack([self.Bs, a]), np.concatenate([self.hs, b])
                self._mu = np.concatenate([self._mu, np.zeros(len(b))])
                self._in_S = np.concatenate([self._in_S, np.zeros(len(b), dtype=bool)])
            self._in_S[new] = True
            self._mu = self._dual_qp(self._in_S.nonzero()[0], self._mu)
            self._solved = True
            self._point = None
        D, v, e, mu, value = self._best
        return _Relaxation(D, value, v, e, mu)

    def _evaluate(self) -> tuple[float, np.ndarray, float, np.ndarray, bool]:
        """(D, v, primal value or inf if v breaks a step constraint, the rows' residuals,
        whether v keeps the step constraints) at the current mu; keeps the best D."""
        D, v, e = self.minimiser(self._mu)
        value, res = self.primal(v, e)
        feasible = self._cons.violation(v) <= FEAS_TOL
        if not feasible:
            value = np.inf
        if self._best is None or D > self._best[0]:
            self._best = (D, v, e, self._mu[:self.cuts.num_rows].copy(), value)
            self._best_steps = self._mu[self.cuts.num_rows:].copy()
        return D, v, value, res, feasible

    def _dual_qp(self, S: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """mu with mu[S] maximising D over the box (rows: [0, penalty]; step cuts: >= 0),
        the other entries zero."""
        cuts, R = self.cuts, self.cuts.num_rows
        if self._BL is None:  # once per relaxation
            self._BL = self.linv @ cuts.B.T
            self._lin = cuts.h - cuts.B @ self.v_free
        rows, steps = S[S < R], S[S >= R] - R
        BL_r = self._BL.take(rows, 1)
        r = len(rows)
        Q = np.empty((len(S), len(S)))
        Q[:r, :r] = cuts.gram(rows) + BL_r.T @ BL_r
        if len(steps):
            BL_s = self.linv @ self.Bs[steps].T
            Q[:r, r:] = cross = BL_r.T @ BL_s
            Q[r:, :r] = cross.T
            Q[r:, r:] = BL_s.T @ BL_s
        lin = np.concatenate([self._lin[rows], self.hs[steps] - self.Bs[steps] @ self.v_free])
        ub = np.concatenate([np.full(len(rows), cuts.penalty), np.full(len(steps), np.inf)])
        out = np.zeros_like(mu)
        out[S] = _box_qp(Q, lin, mu[S], ub)
        return out



def _box_qp(Q: np.ndarray, lin: np.ndarray, x0: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """Minimiser of 1/2 x'Qx + lin'x over 0 <= x <= ub (Q positive semidefinite, ub may be
    inf), from x0 (a warm start): a primal active-set method on the bounds (Newton steps on
    the free variables with a ratio test; bounds whose multiplier has the wrong sign are
    released). Any point it returns is in the box, which is all that the bounds need."""
    x = x0.clip(0.0, ub)
    n = len(x)
    if not n:
        return x
    reg = 1e-12 * max(1.0, float(Q.diagonal().max()))
    scale = max(1.0, float(np.where(np.isfinite(ub), ub, 0.0).max()))
    tol = 1e-12 * scale
    grad = Q @ x + lin
    fixed = ((x <= 0.0) & (grad >= 0)) | ((x >= ub) & (grad <= 0))
    QT = Q.T
    for _ in range(RELAX_ITERATIONS):
        free = (~fixed).nonzero()[0]
        if free.size:
            # Q[free][:, free], column-major for LAPACK (no copy in dposv)
            Qf = QT.take(free, 0).take(free, 1).T
            Qf.flat[::free.size + 1] += reg
            _, step, info = dposv(Qf, grad[free], overwrite_a=True)
            d = -(grad[free] if info else step)  # not positive definite: a gradient step
            xf, uf = x[free], ub[free]
            ratio = np.full(free.size, np.inf)  # the step to each bound it moves toward
            np.divide(-xf, d, out=ratio, where=d < 0)
            np.divide(uf - xf, d, out=ratio, where=d > 0)
            alpha = min(1.0, float(ratio.min()))
            x[free] = (xf + alpha * d).clip(0.0, uf)
            if alpha < 1.0:  # the blocking bounds join the working set, exactly on the bound
                hit = ratio <= alpha + 1e-15
                x[free[hit]] = np.where(d[hit] < 0, 0.0, uf[hit])
                fixed[free[hit]] = True
                grad = Q @ x + lin
                continue
            grad = Q @ x + lin
        # the minimiser over the free variables: release every bound that pushes inwards (the
        # Newton step on the larger free set still descends, and the ratio test keeps x in
        # the box; a cycle would only end at the iteration limit, with a valid x)
        release = fixed & (((x <= 0.0) & (grad < -tol)) | ((x >= ub) & (grad > tol)))
        if not release.any():
            break
        fixed &= ~release
    return x


def _step_cuts(cons: StepConstraints, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows a v <= b that every point of the mixed-integer program keeps and v violates.

    Step 0's reach circles around the fixed stance centres c: with n the unit
    vector from c to p_0, n'p_0 <= n'c + r holds on the disc. Step j's circles
    around p_{j-1} + R(c, s) o with (c, s) on the piecewise-linear graph, a
    convex combination of breakpoints: n'(p_j - p_{j-1}) <= r + max_k n'R(phi_k) o.
    The yaw limits, the yaw domain and the swing box are rows already.
    """
    n_v = len(v)
    st = v.reshape(-1, 3)
    rows, rhs = [], []

    def row(entries: dict[int, float], b: float) -> None:
        a = np.zeros(n_v)
        for i, val in entries.items():
            a[i] += val
        rows.append(a)
        rhs.append(b)

    for j in range(cons.num_steps):
        if j == 0:
            for c in cons.stance_centers:
                d = st[0, :2] - c
                dist = math.sqrt(d.dot(d))  # |d|, as np.linalg.norm computes it
                if dist - cons.radius > FEAS_TOL:
                    n = d / dist
                    row({0: n[0], 1: n[1]}, float(n @ c) + cons.radius)
        else:
            pwl = cons.pwl[j - 1]
            s_, c_ = pwl.evaluate(st[j - 1, 2])
            rot = np.array([[c_, -s_], [s_, c_]])
            for o in cons.offsets[j]:
                d = st[j, :2] - st[j - 1, :2] - rot @ o
                dist = math.sqrt(d.dot(d))  # |d|, as np.linalg.norm computes it
                if dist - cons.radius > FEAS_TOL:
                    n = d / dist
                    cos, sin = pwl.cos_values, pwl.sin_values  # at the breakpoints
                    ro = np.stack([cos * o[0] - sin * o[1], sin * o[0] + cos * o[1]], axis=1)
                    row({3 * j: n[0], 3 * j + 1: n[1], 3 * j - 3: -n[0], 3 * j - 2: -n[1]},
                        cons.radius + float(np.max(ro @ n)))
        th, th_prev = 3 * j + 2, 3 * j - 1
        prev = cons.stance_yaw if j == 0 else st[j - 1, 2]
        dyaw = st[j, 2] - prev
        ref = {th: 1.0} if j == 0 else {th: 1.0, th_prev: -1.0}
        off = cons.stance_yaw if j == 0 else 0.0
        if dyaw - cons.yaw_hi[j] > FEAS_TOL:
            row(ref, cons.yaw_hi[j] + off)
        if cons.yaw_lo[j] - dyaw > FEAS_TOL:
            row({i: -val for i, val in ref.items()}, -cons.yaw_lo[j] - off)
        if st[j, 2] - cons.yaw_domain[j, 1] > FEAS_TOL:
            row({th: 1.0}, cons.yaw_domain[j, 1])
        if cons.yaw_domain[j, 0] - st[j, 2] > FEAS_TOL:
            row({th: -1.0}, -cons.yaw_domain[j, 0])
    if cons.swing_box is not None and cons.num_steps:
        for a in (0, 1):
            if st[0, a] - cons.swing_box[1, a] > FEAS_TOL:
                row({a: 1.0}, cons.swing_box[1, a])
            if cons.swing_box[0, a] - st[0, a] > FEAS_TOL:
                row({a: -1.0}, -cons.swing_box[0, a])
    if not rows:
        return np.zeros((0, n_v)), np.zeros(0)
    return np.array(rows), np.array(rhs)


class _CutNode:
    """Node relaxations with the VRP rows added as they are violated (same interface as
    `_NodeProgram.solve`; x = [v, e]).

    A node first tries the rows' active set (`_solve_active_set`): with the
    rows of S split into inactive (mu = 0), binding (C e + B v = h) and
    exceeded (mu = penalty), the minimum over e is a quadratic in v, so the
    node is the paper form's node program (steps and lambda only) with that
    cost added; its solution is the node's optimum when the binding rows'
    multipliers lie in [0, penalty], the inactive rows hold and the exceeded
    ones are exceeded (the KKT conditions of the node with the rows of S).
    Otherwise the split is updated and the program solved again, up to
    ACTIVE_SET_ROUNDS times, and then the cut program with the rows (Clarabel
    on e too) decides. The split carries over from node to node.
    """

    def __init__(self, solver: ExactSolver, m: int, L: int, box: bool, cost: CondensedCost,
                 cons: StepConstraints, cuts: _VrpCuts, mu: np.ndarray | None = None) -> None:
        """`mu`: row multipliers (e.g. the relaxation's) that start the split: rows at the
        penalty exceeded, the others binding."""
        self.m, self.L = m, L
        self._solver, self._key, self._cost, self._cons = solver, (m, L, box), cost, cons
        self.cuts = cuts
        self._program: _NodeProgram | None = None
        # results by node: a node's result keeps every row, so rows added later leave it
        # as it is (the branch and bound meets its first leaf again as a child)
        self._results: dict[tuple, tuple[bool, float, np.ndarray, np.ndarray]] = {}
        # the split of the rows of S (by row index): 0 inactive, 1 binding, 2 exceeded;
        # rows not in it start binding
        self._split: dict[int, int] = ({} if mu is None else dict.fromkeys(
            (mu >= cuts.penalty * (1.0 - MU_TOL)).nonzero()[0].tolist(), 2))

    def solve(self, ranges: list[tuple[int, int]]) -> tuple[bool, float, np.ndarray, np.ndarray]:
        """The node relaxation (as `_NodeProgram.solve`) with every violated row added."""
        key = tuple(ranges)
        if key not in self._results:
            self._results[key] = self._solve_active_set(ranges) or self._solve(ranges)
        return self._results[key]

    def _solve_active_set(self, ranges: list[tuple[int, int]]
                          ) -> tuple[bool, float, np.ndarray, np.ndarray] | None:
        """The node by the rows' active set (class docstring), or None if it did not settle."""
        cuts, cost = self.cuts, self._cost
        P = cuts.penalty
        if not self.m:
            return None  # no step: nothing for the program to solve over
        program = self._solver._node(*self._key, aux=True)
        program.load(cost, self._cons)
        for _ in range(ACTIVE_SET_ROUNDS):
            S = np.asarray(cuts.active, dtype=int)
            split = np.array([self._split.get(int(r), 1) for r in S], dtype=int)
            A, X = S[split == 1], S[split == 2]
            reduced = _binding_rows_cost(cuts, A, X)
            if isinstance(reduced, np.ndarray):  # rows of A dependent in e: they turn inactive
                for r in reduced:
                    self._split[int(r)] = 0
                continue
            R_A, d_A, g_A, c_A, mu_of = reduced
            program.set_cost(cost.H, cost.g + g_A, cost.c + c_A)
            program.set_aux(R_A, d_A)
            ok, _, v, lam = program.solve(ranges)
            if not ok:
                return None  # infeasible or unsolved: the cut program decides
            mu_A, e = mu_of(v)
            res = cuts.C[S] @ e + cuts.B[S] @ v - cuts.h[S]
            if A.size and np.max(np.abs(res[split == 1])) > VRP_TOL:
                return None  # the binding rows' solve lost accuracy
            mu = np.zeros(len(S))
            mu[split == 1], mu[split == 2] = mu_A, P
            tol = MU_TOL * max(1.0, P)
            wrong = [(split == 1) & (mu < -tol), (split == 1) & (mu > P + tol),
                     (split == 0) & (res > VRP_TOL), (split == 2) & (res < -VRP_TOL)]
            if not any(w.any() for w in wrong):
                if not cuts.add(v, e):  # the KKT conditions hold, with every row
                    value = (cost.cost(v) + 0.5 * float(e @ e)
                             + P * float(np.sum(np.maximum(res, 0.0))))
                    return True, value, np.concatenate([v, e]), lam
                continue  # rows outside S were violated: they join S, binding
            for r in S[wrong[0]]:
                self._split[int(r)] = 0
            for r in S[wrong[1]]:
                self._split[int(r)] = 2
            for r in S[wrong[2] | wrong[3]]:
                self._split[int(r)] = 1
        return None

    def _solve(self, ranges: list[tuple[int, int]]) -> tuple[bool, float, np.ndarray, np.ndarray]:
        m, cuts = self.m, self.cuts
        while True:
            k = len(cuts.active)
            if self._program is None or self._program.cap < k:
                cap = next((c for c in CUT_CAPACITIES if c >= k), k)
                self._program = self._solver._node(*self._key, cap)
                self._program.load(self._cost, self._cons)
            C_t, B, h = cuts.rows()
            self._program.set_rows(C_t, B, h, cuts.penalty)
            ok, val, x, lam = self._program.solve(ranges)
            if not ok:
                return ok, val, x, lam
            v, e = x[:3 * m], cuts.e_of(x[3 * m:])
            if not cuts.add(v, e):
                return ok, val, np.concatenate([v, e]), lam


def _binding_rows_cost(cuts: _VrpCuts, A: np.ndarray, X: np.ndarray):
    """The minimum over e of 1/2||e||^2 + penalty * (the excess of the rows X) with the rows A
    binding (C_A e + B_A v = h_A), as a quadratic in v: 1/2 ||R_A v - d_A||^2 + g_A'v + c_A,
    returned as (R_A, d_A, g_A, c_A, mu_of) with mu_of(v) the rows A's multipliers and e;
    if the rows A are linearly dependent in e, the rows of A past its rank instead.

    With the rows X at the penalty, e = -C_A' mu_A - penalty C_X' 1 and C_A' = Q R (QR with
    column pivoting): e(v) = -Q R^-T (B_A v - q) - penalty C_X' 1 with q = h_A + penalty
    C_A C_X' 1 is affine, and the minimum is 1/2 ||e(v)||^2 + penalty * 1'(C_X e(v) + B_X v
    - h_X). Its square is written over the (at most 3m) columns of e's rate in v, so that
    the program sees the size of ||e||, not of the multipliers."""
    P = cuts.penalty
    n = cuts.B.shape[1]
    C_X1 = cuts.C[X].sum(axis=0)  # C_X' 1
    cx = P * C_X1
    if A.size:
        Qc, Rc, piv = _pivoted_qr(cuts.C[A].T)
        diag = np.abs(np.diag(Rc))
        rank = int(np.sum(diag > RANK_TOL * diag[0]))
        if rank < len(A):
            return A[piv[rank:]]
        Ap = A[piv]
        C_A, B_A, h_A = cuts.C[Ap], cuts.B[Ap], cuts.h[Ap]
        q = h_A + C_A @ cx

        def rt_solve(w: np.ndarray) -> np.ndarray:  # R^-T w
            return _solve_triangular(Rc, w, trans=True)

        M, e0 = -Qc @ rt_solve(B_A), Qc @ rt_solve(q) - cx
    else:
        M, e0 = np.zeros((cuts.C.shape[1], n)), -cx

    def mu_of(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mu_A, e) at v, refined so that the rows A bind to rounding."""
        if not A.size:
            return np.zeros(0), -cx
        y = rt_solve(B_A @ v - q)
        for _ in range(REFINE_ROUNDS):  # iterative refinement of C_A e + B_A v = h_A
            y += rt_solve(C_A @ (-(Qc @ y) - cx) + B_A @ v - h_A)
        mu = np.empty(len(A))
        mu[piv] = _solve_triangular(Rc, y)
        return mu, -(Qc @ y) - cx

    Q, R = np.linalg.qr(M)  # thin: ||M v + e0||^2 = ||R v + Q'e0||^2 + ||e0||^2 - ||Q'e0||^2
    d = -(Q.T @ e0)
    g = P * (M.T @ C_X1 + cuts.B[X].sum(axis=0))
    c = 0.5 * float(e0 @ e0 - d @ d) + P * float(C_X1 @ e0 - cuts.h[X].sum())
    return R, d, g, c, mu_of


class ExactSolver:
    """Global branch and bound for the condensed MPC; programs are cached per
    (m, L, box, VRP row capacity)."""

    def __init__(self) -> None:
        self._nodes: dict[tuple[int, int, bool, int, bool], _NodeProgram] = {}
        self._seed = np.zeros(0, np.int64)  # keys of the rows that bound at the last optimum
        # the start of the next relaxation (`_warm_start`): the row keys and multipliers, step
        # constraints, step cuts, their multipliers, and the relaxation of the highest bound
        # since `start_update`, and that bound
        self._last: tuple | None = None
        self._last_bound = -np.inf
        self._last_order: np.ndarray | None = None  # argsort of its row keys, once needed
        # per condensed cost (by identity): its rows and relaxation, kept for a later solve
        # of the same window (a timing candidate probed first, solved later)
        self._prepared: dict[int, tuple] = {}
        # `_same_constraints` of two step constraints of the update, by identity (they are
        # immutable; the entries hold them)
        self._same: dict[tuple[int, int], tuple] = {}

    def start_update(self) -> None:
        """An MPC update begins: forget what earlier updates left (the row seeds, the
        relaxations' starts and the prepared rows), so that an update depends on its own
        programs only; within it, the timing candidates' relaxations start from the
        highest bound so far."""
        self._seed = np.zeros(0, np.int64)
        self._last, self._last_bound, self._last_order = None, -np.inf, None
        self._prepared.clear()
        self._same.clear()

    def _warm_start(self, vrp: VrpConstraints, cons: StepConstraints) -> _Start:
        """The last relaxation's point for the rows of `vrp`: its multipliers on the rows with
        the same keys, and its step cuts if its step constraints are `cons` (a timing
        candidate's: they do not depend on the timing). Any point of the box is valid."""
        n = 3 * cons.num_steps
        start = _Start(np.zeros(vrp.num_rows), np.zeros((0, n)), np.zeros(0), np.zeros(0))
        if self._last is None or vrp.keys is None:
            return start
        keys, mu, last_cons, Bs, hs, mu_s, _ = self._last
        if mu.any():  # (a window's row keys are unique)
            if self._last_order is None:
                self._last_order = np.argsort(keys)
            order = self._last_order
            at = np.minimum(np.searchsorted(keys, vrp.keys, sorter=order), len(keys) - 1)
            same = keys[order[at]] == vrp.keys
            start.mu_rows[same] = mu[order[at[same]]]
        if len(hs) and self._same_constraints(cons, last_cons):
            start = dc.replace(start, Bs=Bs, hs=hs, mu_steps=mu_s)
        return start

    def _same_constraints(self, a: StepConstraints, b: StepConstraints) -> bool:
        """`_same_constraints(a, b)`, kept for the update (a window is resumed many times)."""
        key = (id(a), id(b))
        kept = self._same.get(key)
        if kept is None:
            kept = self._same[key] = (a, b, _same_constraints(a, b))
        return kept[2]

    def prepare(self, max_steps: int, num_segments: int, box: bool = False,
                cuts: bool = False) -> None:
        """Build the node programs for 1..max_steps steps ahead of time (not in a solve);
        with `cuts`, also those for the VRP rows, for the first two row capacities, and
        the active-set nodes' (`_CutNode`)."""
        for m in range(1, max_steps + 1):
            for cap in (0, *CUT_CAPACITIES[:2]) if cuts else (0,):
                self._node(m, num_segments, box, cap)
            if cuts:
                self._node(m, num_segments, box, aux=True)

    def _node(self, m: int, L: int, box: bool = False, cap: int = 0,
              aux: bool = False) -> _NodeProgram:
        L = L if m > 1 else 0  # a single step has no sin/cos to approximate
        node = self._nodes.get((m, L, box, cap, aux))
        if node is None:
            node = self._nodes[(m, L, box, cap, aux)] = _NodeProgram(m, L, box, cap, aux)
        return node

    def solve(self, cost: CondensedCost, cons: StepConstraints, *, rel_gap: float = 1e-8,
              time_limit: float = 1.0, x0: np.ndarray | None = None,
              vrp: VrpConstraints | None = None, cutoff: float = np.inf,
              target: float = np.inf) -> SolveResult:
        """Global optimum of the condensed program, or with `vrp` (and the window's DCM
        state x0 (2, 2), rows x, y) of the program with the VRP rows of `feasibility`.

        The paper's program is a relaxation of the one with VRP rows, so its
        optimum is optimal for both when its planned VRP satisfies the rows:
        the unconstrained minimiser is checked against the cones and the rows;
        if it satisfies the rows but not the cones, the paper's program is
        solved and its optimum checked against the rows. Otherwise the branch
        and bound runs on the rows by cutting planes (`_VrpCuts`), starting
        from the rows that the paper's optimum violates.

        With a finite `cutoff`, a program whose optimum is not below it may end
        early with status "cutoff" (e.g. a timing candidate that cannot win); its
        `objective` is then a lower bound of the optimum. `cutoff=-inf` is a probe:
        the optimum if the unconstrained minimiser, the paper's program or the
        relaxation settles it, else status "cutoff" with the relaxation's bound
        (the rows and relaxation are kept for a later solve of the same `cost`).
        A probe's relaxation stops once its bound reaches `target`; a later probe
        (with a higher target) or solve of the same `cost` resumes it.
        """
        t_start = time.perf_counter()
        m = cons.num_steps
        box = cons.swing_box is not None and m > 0
        L = cons.pwl[0].num_segments if cons.pwl else 0
        if m == 0 and vrp is None:
            return SolveResult(MpcStatus.OPTIMAL, np.zeros((0, 3)), cost.c, 0.0, _ms(t_start), 0)
        probe = cutoff == -np.inf
        full_cutoff = np.inf if probe else cutoff
        cuts = prepared = None
        if vrp is not None:
            prepared = self._prepared.get(id(cost))
            if prepared is not None and prepared[0] is cost:
                cuts = prepared[1]
            else:
                prepared = None
                cuts = _VrpCuts(cost, vrp, np.asarray(x0).T)
        paper_bound = -np.inf  # a lower bound from the paper's program (a relaxation)
        if prepared is None:
            # 1. the unconstrained minimiser, if feasible, is optimal
            v_paper = np.linalg.solve(cost.H, -cost.g) if m else np.zeros(0)
            rows_ok = cuts is None or not cuts.add(v_paper)
            if rows_ok and cons.violation(v_paper) <= FEAS_TOL:
                return SolveResult(MpcStatus.OPTIMAL, v_paper.reshape(m, 3),
                                   cost.cost(v_paper), 0.0, _ms(t_start), 0)
            if rows_ok:
                node = self._node(m, L, box)
                node.load(cost, cons)
                res = _branch_and_bound(node, cons, rel_gap, time_limit, t_start,
                                        cutoff=full_cutoff)
                if cuts is None or res.status != MpcStatus.OPTIMAL or not cuts.add(
                        res.steps.reshape(-1)):
                    return res
                paper_bound = res.objective
        return self._solve_rows(cost, cons, vrp, cuts, prepared, rel_gap, time_limit, t_start,
                                cutoff, target, paper_bound)

    def _solve_rows(self, cost: CondensedCost, cons: StepConstraints, vrp: VrpConstraints,
                    cuts: _VrpCuts, prepared: tuple | None, rel_gap: float, time_limit: float,
                    t_start: float, cutoff: float, target: float,
                    paper_bound: float) -> SolveResult:
        """`solve` once the VRP rows bind: the relaxation, then branch and bound on the cuts."""
        m = cons.num_steps
        box = cons.swing_box is not None and m > 0
        L = cons.pwl[0].num_segments if cons.pwl else 0
        probe = cutoff == -np.inf
        nan_steps = np.full((m, 3), np.nan)
        if prepared is None and cutoff == np.inf:
            # a plain solve (no timing search): the relaxation would rarely settle it, so the
            # branch and bound on the cuts starts at once
            relax, rel = None, _Relaxation.none(m, cuts)
        else:
            if prepared is None:
                try:
                    start = self._warm_start(vrp, cons)
                    relax = _CopRelaxation(cost, cuts, cons, rel_gap, start)
                except np.linalg.LinAlgError:  # a singular H (T = 0): the cuts alone
                    relax = None
                if len(self._prepared) >= PREPARED_CACHE:
                    self._prepared.pop(next(iter(self._prepared)))
                self._prepared[id(cost)] = prepared = (cost, cuts, relax, paper_bound)
            elif (prepared[2] is not None and not prepared[2].done and self._last
                  and self._last[-1] is not prepared[2]):
                # resumed (a timing candidate probed again): the relaxation that ran last,
                # another candidate's, may be ahead of this one
                prepared[2].offer(self._warm_start(vrp, cons))
            _, _, relax, paper_bound = prepared
            # a probe runs the relaxation up to its target, a solve up to the cutoff (a
            # relaxation that a probe stopped early resumes)
            rel = (_Relaxation.none(m, cuts) if relax is None
                   else relax.solve(target if probe else cutoff))
            rel.bound = max(rel.bound, paper_bound)
            if vrp.keys is not None and relax is not None and rel.bound >= self._last_bound:
                self._last = (vrp.keys, rel.mu, cons, *relax.step_cuts(), relax)
                self._last_order = None
                self._last_bound = rel.bound
        if rel.bound >= cutoff:  # the optimum is not below the cutoff (or a probe's bound)
            return SolveResult(MpcStatus.CUTOFF, nan_steps, rel.bound, np.inf, _ms(t_start), 1)
        rows_rel = (rel.mu > 0).nonzero()[0]
        if relax is not None:
            rows_rel = ((rel.mu > 0) | (relax.primal(rel.v, rel.e)[1] > -BIND_TOL)).nonzero()[0]
        gap = (rel.value - rel.bound) / max(1.0, abs(rel.value))
        if gap <= rel_gap:  # the relaxation's minimiser keeps the step constraints: optimal
            cuts.include(rows_rel)
            self._seed = cuts.binding_keys(rel.v, rel.e)
            return SolveResult(MpcStatus.OPTIMAL, rel.v.reshape(m, 3), rel.value, max(gap, 0.0),
                               _ms(t_start), 1, cuts.accelerations(rel.v, rel.e))
        # the rows that bound at the last optimum (an earlier timing candidate of the update)
        # and those of the relaxation start in S: any subset of the rows is a valid start,
        # these save cut rounds
        if self._seed.size and vrp.keys is not None:
            cuts.include(np.isin(vrp.keys, self._seed).nonzero()[0])
        cuts.include(rows_rel)
        node = _CutNode(self, m, L if m > 1 else 0, box, cost, cons, cuts, rel.mu)
        try:
            res, x = _branch_and_bound(node, cons, rel_gap, time_limit, t_start, return_x=True,
                                       cutoff=cutoff)
        except _RelaxationError as err:
            return SolveResult(MpcStatus.ERROR, nan_steps, np.inf, np.inf, _ms(t_start), 0,
                               detail=f"node relaxation {err}")
        if res.status != MpcStatus.OPTIMAL:
            return res
        v, e = x[:3 * m], x[3 * m:]
        self._seed = cuts.binding_keys(v, e)
        return dc.replace(res, u=cuts.accelerations(v, e))


def _graph_error(cons: StepConstraints, v: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Distance of each relaxed (theta, c, s) from the piecewise-linear graph, per step."""
    err = np.zeros(len(cons.pwl))
    for j, pwl in enumerate(cons.pwl):
        s, c = pwl.evaluate(v[3 * j + 2])
        err[j] = abs(lam[j] @ pwl.sin_values - s) + abs(lam[j] @ pwl.cos_values - c)
    return err


def _branch_and_bound(node: _NodeProgram, cons: StepConstraints, rel_gap: float,
                      time_limit: float, t_start: float, return_x: bool = False,
                      cutoff: float = np.inf):
    """Best-first branch and bound; the SolveResult, and with `return_x` also the best x.
    Status "cutoff": the optimum is not below `cutoff` (no node could reach below it)."""
    res, x = _branch_and_bound_x(node, cons, rel_gap, time_limit, t_start, cutoff)
    return (res, x) if return_x else res


def _branch_and_bound_x(node: _NodeProgram, cons: StepConstraints, rel_gap: float,
                        time_limit: float, t_start: float,
                        cutoff: float = np.inf) -> tuple[SolveResult, np.ndarray]:
    m, L = node.m, node.L
    root = [(0, L - 1)] * max(m - 1, 0)
    ok, bound, v, lam = node.solve(root)
    solved = 1
    if not ok:
        return SolveResult(MpcStatus.INFEASIBLE, np.full((m, 3), np.nan), np.inf, np.inf,
                           _ms(t_start), solved), v
    best_val, best_v = cutoff, None  # nodes not below the cutoff are pruned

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
        if best_v is None and lower >= cutoff:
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
        if cutoff < np.inf and (not heap or lower >= cutoff):
            # no node below the cutoff: the optimum is at least max(cutoff, lower)
            return (SolveResult(MpcStatus.CUTOFF, np.full((m, 3), np.nan),
                                max(cutoff, lower) if heap else cutoff, np.inf, _ms(t_start),
                                solved), v)
        status = MpcStatus.TIME_LIMIT if heap else MpcStatus.INFEASIBLE
        return (SolveResult(status, np.full((m, 3), np.nan), np.inf, np.inf, _ms(t_start),
                            solved), v)
    lower = min(lower, best_val) if heap else best_val
    gap = max(0.0, (best_val - lower) / max(1.0, abs(best_val)))
    status = MpcStatus.OPTIMAL if gap <= rel_gap else MpcStatus.TIME_LIMIT
    return (SolveResult(status, best_v[:3 * m].reshape(m, 3), best_val, gap, _ms(t_start),
                        solved), best_v)


def _solve_triangular(a: np.ndarray, b: np.ndarray, trans: bool = False,
                      lower: bool = False) -> np.ndarray:
    """x with a x = b (a' x = b with `trans`) for a triangular float64 `a` (upper, or lower
    with `lower`) and finite inputs: the LAPACK call of `scipy.linalg.solve_triangular`
    without its argument checks (the same arithmetic, a tenth of the overhead)."""
    if not b.size:
        return np.empty_like(b)
    if a.flags.f_contiguous:
        x, info = dtrtrs(a, b, lower=lower, trans=trans)
    else:  # (trtrs expects Fortran order: the transposed system, as scipy solves it)
        x, info = dtrtrs(a.T, b, lower=not lower, trans=not trans)
    if info > 0:
        raise np.linalg.LinAlgError(f"singular matrix: resolution failed at diagonal {info - 1}")
    if info < 0:
        raise ValueError(f"illegal value in {-info}-th argument of trtrs")
    return x


_QR_WORK: dict[tuple[int, int], tuple[int, int]] = {}  # LAPACK workspace sizes by shape


def _pivoted_qr(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Q, R, pivots) of `scipy.linalg.qr(a, mode="economic", pivoting=True)` for a finite
    float64 `a`: the same LAPACK calls (geqp3, orgqr, each with its queried workspace, kept
    by shape) without scipy's argument handling."""
    M, N = a.shape
    work = _QR_WORK.get((M, N))
    if work is None:
        lw_qp3 = int(dgeqp3(a, lwork=-1)[-2][0].real)
        qr_a, _, tau, _, _ = dgeqp3(a, lwork=lw_qp3)
        lw_org = int(dorgqr(qr_a[:, :M] if M < N else qr_a, tau, lwork=-1)[-2][0].real)
        work = _QR_WORK[(M, N)] = (lw_qp3, lw_org)
    qr_a, jpvt, tau, _, info = dgeqp3(a, lwork=work[0])
    if info < 0:
        raise ValueError(f"illegal value in {-info}th argument of internal geqp3")
    R = np.triu(qr_a if M < N else qr_a[:N, :])
    Q, _, info = dorgqr(qr_a[:, :M] if M < N else qr_a, tau, lwork=work[1], overwrite_a=1)
    if info < 0:
        raise ValueError(f"illegal value in {-info}th argument of internal orgqr")
    return Q, R, jpvt - 1


def _ms(t_start: float) -> float:
    return 1e3 * (time.perf_counter() - t_start)
