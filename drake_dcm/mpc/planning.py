"""`drake-dcm plan`: one MPC solve from standing, with and without step adjustment (Figs. 4-6)."""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_dcm.footsteps import FootstepPlan
from drake_dcm.mpc.condense import condense
from drake_dcm.mpc.config import MpcConfig
from drake_dcm.mpc.dcm_mpc import DcmMpcSolver, MpcSolution
from drake_dcm.reference import PlanReference, ReferenceConfig, plan_reference


@dc.dataclass(frozen=True)
class PlanComparison:
    """The MPC at t0 from rest, adjusting steps (`adjusted`) and with them fixed (`fixed`)."""

    reference: PlanReference
    adjusted: MpcSolution
    fixed_dcm: np.ndarray
    fixed_vrp: np.ndarray

    def adjusted_steps(self) -> np.ndarray:
        """(n, 3) [x, y, yaw] of every step of the plan after adjustment."""
        steps = np.array([[s.x, s.y, s.yaw] for s in self.reference.plan.steps])
        if self.adjusted.ok:
            steps[list(self.adjusted.window.step_indices)] = self.adjusted.steps
        return steps


def plan_from_rest(plan: FootstepPlan, reference: ReferenceConfig, mpc: MpcConfig,
                   t0: float = 0.0) -> PlanComparison:
    """Solve the MPC at t0 (s) on the plan's reverse-time reference, with the DCM at rest
    over the midpoint of the initial feet."""
    ref = plan_reference(plan, reference)
    solver = DcmMpcSolver(mpc, reference.cop)
    mid = 0.5 * (plan.initial_left.xy + plan.initial_right.xy)
    x0 = np.c_[mid, np.zeros(2)]
    sol = solver.solve(plan, plan, t0, x0, ref.omega)
    # the same window with the steps held at the plan's
    cost = condense(sol.window, solver.weights)
    ops = cost.blocks.ops
    u = cost.accelerations(sol.window.nominal[:, :2])
    fixed_dcm = np.vstack([x0[:, 0], ops.P0 @ x0.T + ops.Pu @ u])
    fixed_vrp = sol.window.vrp_from_steps(sol.window.nominal[:, :2])
    return PlanComparison(ref, sol, fixed_dcm, fixed_vrp)
