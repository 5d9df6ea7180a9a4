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

import numpy as np
from pydrake.solvers import MathematicalProgram

from drake_dcm.footsteps import rot2
from drake_dcm.mpc.condense import CondensedCost, full_cost_matrices
from drake_dcm.mpc.config import MpcWeights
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

    @property
    def num_steps(self) -> int:
        return len(self.offsets)

    def violation(self, steps: np.ndarray) -> float:
        """Largest violation (m or rad) of any constraint by steps (m, 3) = [x, y, yaw]."""
        steps = np.asarray(steps, dtype=float).reshape(-1, 3)
        worst = 0.0
        for j in range(self.num_steps):
            if j == 0:
                centers = self.stance_centers
            else:
                s, c = self.pwl[j - 1].evaluate(steps[j - 1, 2])
                rot = np.array([[c, -s], [s, c]])
                centers = steps[j - 1, :2] + self.offsets[j] @ rot.T
            dist = np.linalg.norm(steps[j, :2] - centers, axis=1)
            worst = max(worst, float(np.max(dist)) - self.radius)
            dyaw = steps[j, 2] - (self.stance_yaw if j == 0 else steps[j - 1, 2])
            worst = max(worst, self.yaw_lo[j] - dyaw, dyaw - self.yaw_hi[j],
                        self.yaw_domain[j, 0] - steps[j, 2], steps[j, 2] - self.yaw_domain[j, 1])
        return worst


def step_constraints(window: MpcWindow, region: TwoCircleRegion, yaw_range: float,
                     num_segments: int) -> StepConstraints:
    """Reachability circles, yaw limits and sin/cos approximations for a window."""
    m = window.num_steps
    offsets = tuple(region.centers(side) for side in window.sides)
    stance = window.stance
    stance_centers = (stance.xy + offsets[0] @ rot2(stance.yaw).T) if m else np.zeros((2, 2))
    limits = np.array([region.yaw_limits(side) for side in window.sides]).reshape(-1, 2)
    domain = window.nominal[:, 2:3] + np.array([[-yaw_range, yaw_range]])
    pwl = tuple(PiecewiseSinCos.uniform(lo, hi, num_segments) for lo, hi in domain[:-1])
    return StepConstraints(region.radius, offsets, stance_centers, stance.yaw, limits[:, 0],
                           limits[:, 1], domain, pwl)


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
                  weights: MpcWeights, *, condensed: bool = True) -> MpcProgram:
    """The mixed-integer program of one update, condensed (steps only) or in full (with u)."""
    prog = MathematicalProgram()
    m, N = window.num_steps, window.num_samples
    u = None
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
