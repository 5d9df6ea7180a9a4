"""The DCM-MPC as a Drake MathematicalProgram with binary variables (eqs. 20-23).

Decision variables: the DCM accelerations u (N per axis; omitted in the
condensed form, see `condense`), and x, y, yaw of the m decision steps. For
the steps 1..m-1 whose yaw rotates the next step's reachability region, s and
c approximate sin and cos piecewise-linearly, one binary per segment, with
big-M implications (eqs. 22-23). Reachability (eq. 21) is two Lorentz cones per
step. Everything is built from matrices.
"""

from __future__ import annotations

import dataclasses as dc
import functools
import math

import numpy as np
import scipy.sparse as sp
from pydrake.solvers import MathematicalProgram

from drake_dcm.geometry import rot2
from drake_dcm.mpc.condense import CondensedCost, full_cost_matrices
from drake_dcm.mpc.config import MpcWeights
from drake_dcm.mpc.feasibility import VrpConstraints
from drake_dcm.mpc.rotation import PiecewiseSinCos
from drake_dcm.mpc.window import MpcWindow
from drake_dcm.reachability import TwoCircleRegion


@dc.dataclass(frozen=True)
class StepConstraints:
    """Geometry of the constraints on the decision steps of one window.

    offsets[j]: (2, 2) circle centres of step j in the frame of step j-1
    (rows = circles). stance_centers: (2, 2) world centres for step 0, whose
    previous foot (the stance foot) is fixed. yaw_lo/yaw_hi: (m,) bounds on
    yaw_j - yaw_{j-1} (yaw_{-1} = stance yaw). yaw_domain: (m, 2) box of each
    yaw, the range of its sin/cos approximation. pwl[j] for j < m-1.
    """

    radius: float
    offsets: tuple[np.ndarray, ...]
    stance_centers: np.ndarray
    stance_yaw: float
    yaw_lo: np.ndarray
    yaw_hi: np.ndarray
    yaw_domain: np.ndarray
    pwl: tuple[PiecewiseSinCos, ...]
    swing_box: np.ndarray | None = None

    @property
    def num_steps(self) -> int:
        return len(self.offsets)

    @functools.cached_property
    def _limits(self) -> tuple[list[float], list[float], list[list[float]]]:
        """yaw_lo, yaw_hi and yaw_domain as Python floats (`violation` compares scalars)."""
        return self.yaw_lo.tolist(), self.yaw_hi.tolist(), self.yaw_domain.tolist()

    def violation(self, steps: np.ndarray) -> float:
        """Largest violation (m or rad) of any constraint by steps (m, 3) = [x, y, yaw]."""
        steps = np.asarray(steps, dtype=float).reshape(-1, 3)
        rows = steps.tolist()
        yaw_lo, yaw_hi, domain = self._limits
        worst = 0.0
        for j in range(self.num_steps):
            if j == 0:
                centers = self.stance_centers
            else:
                s, c = self.pwl[j - 1].evaluate(rows[j - 1][2])
                rot = np.array([[c, -s], [s, c]])
                centers = steps[j - 1, :2] + self.offsets[j] @ rot.T
            x, y, yaw = rows[j]
            # the farther circle centre's distance (as np.linalg.norm of each row)
            dist = max(math.sqrt((x - cx) * (x - cx) + (y - cy) * (y - cy))
                       for cx, cy in centers.tolist())
            dyaw = yaw - (self.stance_yaw if j == 0 else rows[j - 1][2])
            worst = max(worst, dist - self.radius, yaw_lo[j] - dyaw, dyaw - yaw_hi[j],
                        domain[j][0] - yaw, yaw - domain[j][1])
        if self.swing_box is not None and self.num_steps:
            worst = max(worst, float(np.max(self.swing_box[0] - steps[0, :2])),
                        float(np.max(steps[0, :2] - self.swing_box[1])))
        return worst


def step_constraints(window: MpcWindow, region: TwoCircleRegion, yaw_range: float,
                     num_segments: int, swing_box: np.ndarray | None = None) -> StepConstraints:
    """Reachability circles, yaw limits, sin/cos approximations (and the swing box) of a window."""
    m = window.num_steps
    offsets = tuple(region.centers(side) for side in window.sides)
    stance = window.stance
    stance_centers = (stance.xy + offsets[0] @ rot2(stance.yaw).T) if m else np.zeros((2, 2))
    limits = np.array([region.yaw_limits(side) for side in window.sides]).reshape(-1, 2)
    domain = window.nominal[:, 2:3] + np.array([[-yaw_range, yaw_range]])
    pwl = tuple(PiecewiseSinCos.uniform(lo, hi, num_segments) for lo, hi in domain[:-1])
    return StepConstraints(region.radius, offsets, stance_centers, stance.yaw, limits[:, 0],
                           limits[:, 1], domain, pwl, swing_box)


@dc.dataclass(frozen=True)
class MpcProgram:
    """A built program and its variables: steps (m, 3) = [x, y, yaw]; sin/cos (m-1,);
    binaries (m-1, L); u (N, 2) DCM accelerations or None in the condensed form."""

    prog: MathematicalProgram
    steps: np.ndarray
    sin: np.ndarray
    cos: np.ndarray
    binaries: np.ndarray
    u: np.ndarray | None


def _big_m(lo: float, hi: float, v_lo: float, v_hi: float, slope: float, icpt: float) -> float:
    """max |v - slope*theta - icpt| over the box [lo, hi] x [v_lo, v_hi]."""
    return max(abs(v - slope * th - icpt) for th in (lo, hi) for v in (v_lo, v_hi))


def add_step_constraints(prog: MathematicalProgram, cons: StepConstraints,
                         steps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Add eqs. 21-23 and the yaw limits on `steps` (m, 3); returns (sin, cos, binaries)."""
    m = cons.num_steps
    r = cons.radius
    L = cons.pwl[0].num_segments if cons.pwl else 0
    sin = prog.NewContinuousVariables(max(m - 1, 0), "s")
    cos = prog.NewContinuousVariables(max(m - 1, 0), "c")
    z = prog.NewBinaryVariables(max(m - 1, 0), L, "z") if m > 1 else np.zeros((0, 0))
    prog.AddBoundingBoxConstraint(cons.yaw_domain[:, 0], cons.yaw_domain[:, 1], steps[:, 2])
    if cons.swing_box is not None and m:
        prog.AddBoundingBoxConstraint(cons.swing_box[0], cons.swing_box[1], steps[0, :2])
    for j in range(m):
        if j == 0:  # eq. 21 around the fixed stance foot: no rotation variables needed
            A = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
            for center in cons.stance_centers:
                prog.AddLorentzConeConstraint(A, np.array([r, -center[0], -center[1]]),
                                              steps[0, :2])
            prog.AddBoundingBoxConstraint(cons.stance_yaw + cons.yaw_lo[0],
                                          cons.stance_yaw + cons.yaw_hi[0], steps[0, 2])
            continue
        # eq. 21: || p_j - p_{j-1} - R(c, s) o_i || <= r, linear in (p_j, p_{j-1}, c, s)
        x = np.array([steps[j, 0], steps[j, 1], steps[j - 1, 0], steps[j - 1, 1],
                      cos[j - 1], sin[j - 1]])
        for ox, oy in cons.offsets[j]:
            A = np.array([[0, 0, 0, 0, 0, 0],
                          [1, 0, -1, 0, -ox, oy],
                          [0, 1, 0, -1, -oy, -ox]], dtype=float)
            prog.AddLorentzConeConstraint(A, np.array([r, 0.0, 0.0]), x)
        prog.AddLinearConstraint(np.array([[1.0, -1.0]]), [cons.yaw_lo[j]], [cons.yaw_hi[j]],
                                 [steps[j, 2], steps[j - 1, 2]])
    for j, pwl in enumerate(cons.pwl):  # eqs. 22-23 for the yaw of step j
        lo, hi = cons.yaw_domain[j]
        phi = pwl.breakpoints
        g_s, h_s, g_c, h_c = pwl.slopes_intercepts()
        th = steps[j, 2]
        prog.AddLinearEqualityConstraint(np.ones((1, L)), [1.0], z[j])
        s_rng = (pwl.sin_values.min(), pwl.sin_values.max())
        c_rng = (pwl.cos_values.min(), pwl.cos_values.max())
        prog.AddBoundingBoxConstraint(*s_rng, sin[j])
        prog.AddBoundingBoxConstraint(*c_rng, cos[j])
        for seg in range(L):
            zl = z[j, seg]
            # z => phi_l <= theta <= phi_{l+1}
            prog.AddLinearConstraint(np.array([[1.0, -(phi[seg] - lo)]]), [lo], [np.inf], [th, zl])
            prog.AddLinearConstraint(np.array([[1.0, hi - phi[seg + 1]]]), [-np.inf], [hi],
                                     [th, zl])
            # z => s = g theta + h and c = g theta + h
            for var, g, h, rng in ((sin[j], g_s[seg], h_s[seg], s_rng),
                                   (cos[j], g_c[seg], h_c[seg], c_rng)):
                M = _big_m(lo, hi, *rng, g, h)
                prog.AddLinearConstraint(np.array([[1.0, -g, M], [1.0, -g, -M]]),
                                         [-np.inf, h - M], [h + M, np.inf], [var, th, zl])
    return sin, cos, z


def build_program(window: MpcWindow, cost: CondensedCost, cons: StepConstraints,
                  weights: MpcWeights, *, condensed: bool = True,
                  vrp: VrpConstraints | None = None) -> MpcProgram:
    """The mixed-integer program of one update, condensed (steps only) or in full (with u).

    With `vrp`, the program keeps the DCM states as variables, with the VRP
    rows of `feasibility` (`add_dcm_states`); `condensed` is then ignored.
    """
    prog = MathematicalProgram()
    m, N = window.num_steps, window.num_samples
    u = None
    if vrp is not None:
        steps = prog.NewContinuousVariables(m, 3, "step")
        sin, cos, z = add_step_constraints(prog, cons, steps)
        _, _, u = add_dcm_states(prog, window, weights, steps.reshape(-1), vrp)
        return MpcProgram(prog, steps, sin, cos, z, u)
    if not condensed:
        u = prog.NewContinuousVariables(N, 2, "u")
    steps = prog.NewContinuousVariables(m, 3, "step")
    v_f = steps.reshape(-1)
    if condensed:
        prog.AddQuadraticCost(cost.H, cost.g, cost.c, v_f, is_convex=True)
    else:
        Hf, gf, cf = full_cost_matrices(cost, window, weights)
        prog.AddQuadraticCost(Hf, gf, cf, np.concatenate([u[:, 0], u[:, 1], v_f]),
                              is_convex=True)
    sin, cos, z = add_step_constraints(prog, cons, steps)
    return MpcProgram(prog, steps, sin, cos, z, u)


def add_dcm_states(prog: MathematicalProgram, window: MpcWindow, weights: MpcWeights,
                   v_f: np.ndarray, vrp: VrpConstraints
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 20 over DCM states, with the VRP rows of `feasibility`; returns (xi, xidot, u), (N, 2).

    Per axis a the variables are xi, xidot, u (N each; u_k acts over
    [t_k, t_k+1], k = 0..N-1), the VRP residual q = xi - xidot/b - M F_dec p_a
    against eq. 19 (N) and the two final residuals of the F term; the
    dynamics of eq. 8 and the residuals are equality rows. Every cost is then
    diagonal: F on the final residuals (scaled by sqrt(F) into the rows, so
    the Hessian stays well conditioned), R on u, Q on q - M P_fixed, D on
    xidot (the rows of `condense.least_squares_blocks`), T and V on the steps.
    The VRP rows are exact penalties: each row's excess (m) costs `vrp.penalty`.
    """
    N, m, dt = window.num_samples, window.num_steps, window.dt
    w = weights
    ib = 1.0 / window.b
    sF = np.sqrt(w.F)
    xi = prog.NewContinuousVariables(N, 2, "xi")
    xd = prog.NewContinuousVariables(N, 2, "xid")
    u = prog.NewContinuousVariables(N, 2, "u")
    q = prog.NewContinuousVariables(N, 2, "q")
    rf = prog.NewContinuousVariables(2, 2, "rf")
    MF = window.M @ window.F_dec  # (N, m)
    MP = window.M @ window.P_fixed  # (N, 2)
    # rows over [xi, xid, u, q, rf, p_a]: dynamics (2N), q definition (N), final residuals (2)
    I = np.arange(N)
    n = 4 * N + 2 + m
    E = np.zeros((3 * N + 2, n))
    E[I, I] = 1.0  # xi_k+1 - xi_k - dt xid_k - dt²/2 u_k = 0
    E[I[1:], I[:-1]] = -1.0
    E[I[1:], N + I[:-1]] = -dt
    E[I, 2 * N + I] = -0.5 * dt * dt
    E[N + I, N + I] = 1.0  # xid_k+1 - xid_k - dt u_k = 0
    E[N + I[1:], N + I[:-1]] = -1.0
    E[N + I, 2 * N + I] = -dt
    E[2 * N + I, I] = 1.0  # xi - xid/b - MF p - q = 0
    E[2 * N + I, N + I] = -ib
    E[2 * N + I, 3 * N + I] = -1.0
    E[2 * N:3 * N, 4 * N + 2:] = -MF
    E[3 * N, N - 1] = sF  # sqrt(F) xi_N - rf_0 = sqrt(F) xi_f
    E[3 * N, 4 * N] = -1.0
    E[3 * N + 1, 2 * N - 1] = sF * ib[-1]  # sqrt(F)/b_N xid_N - rf_1 = sqrt(F)/b_N xid_f
    E[3 * N + 1, 4 * N + 1] = -1.0
    E_sparse = sp.csc_matrix(E)
    for a in (0, 1):
        x0, v0 = window.x0[a]
        rhs = np.zeros(3 * N + 2)
        rhs[0], rhs[N] = x0 + dt * v0, v0
        rhs[3 * N] = sF * window.xi_f[a]
        rhs[3 * N + 1] = sF * ib[-1] * window.xi_dot_f[a]
        prog.AddLinearEqualityConstraint(E_sparse, rhs, np.concatenate(
            [xi[:, a], xd[:, a], u[:, a], q[:, a], rf[:, a], v_f[a::3]]))
        prog.AddQuadraticCost(w.R * np.eye(N), np.zeros(N), 0.0, u[:, a], is_convex=True)
        prog.AddQuadraticCost(w.D * np.eye(N), np.zeros(N), 0.0, xd[:, a], is_convex=True)
        prog.AddQuadraticCost(w.Q * np.eye(N), -w.Q * MP[:, a],
                              0.5 * w.Q * float(MP[:, a] @ MP[:, a]), q[:, a], is_convex=True)
        prog.AddQuadraticCost(np.eye(2), np.zeros(2), 0.0, rf[:, a], is_convex=True)
        if m:
            prog.AddQuadraticCost(w.T * np.eye(m), -w.T * window.nominal[:, a],
                                  0.5 * w.T * float(window.nominal[:, a] @ window.nominal[:, a]),
                                  v_f[a::3], is_convex=True)
    if m:
        prog.AddQuadraticCost(w.V * np.eye(m), -w.V * window.nominal[:, 2],
                              0.5 * w.V * float(window.nominal[:, 2] @ window.nominal[:, 2]),
                              v_f[2::3], is_convex=True)
    if vrp.num_rows:  # y_a = xi_a - xid_a / b; rows A y + A_p v_f - excess <= ub
        R = vrp.num_rows
        excess = prog.NewContinuousVariables(R, "excess")
        A = sp.hstack([sp.csc_matrix(vrp.A_y[:, :N]), sp.csc_matrix(-vrp.A_y[:, :N] * ib),
                       sp.csc_matrix(vrp.A_y[:, N:]), sp.csc_matrix(-vrp.A_y[:, N:] * ib),
                       sp.csc_matrix(vrp.A_p), -sp.identity(R)], format="csc")
        prog.AddLinearConstraint(A, np.full(R, -np.inf), vrp.ub, np.concatenate(
            [xi[:, 0], xd[:, 0], xi[:, 1], xd[:, 1], v_f, excess]))
        prog.AddBoundingBoxConstraint(np.zeros(R), np.full(R, np.inf), excess)
        prog.AddLinearCost(np.full(R, vrp.penalty), 0.0, excess)
    return xi, xd, u
