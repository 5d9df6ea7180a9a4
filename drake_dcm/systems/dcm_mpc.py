"""DcmMpc LeafSystem: the DCM-MPC solved synchronously in a periodic update (paper section IV).

A thin adapter over `drake_dcm.mpc.dcm_mpc.DcmMpcSolver`. It never raises
inside a simulation: on a solver failure or infeasibility it keeps the last
good steps (or the nominal plan), counts the failure, and carries on.
"""

from __future__ import annotations

import dataclasses as dc
import logging
from collections.abc import Callable

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_dcm.cop_reference import CopReferenceConfig
from drake_dcm.footsteps import FootstepPlan, PhaseKind
from drake_dcm.mpc.config import MpcConfig
from drake_dcm.mpc.dcm_mpc import DcmMpcSolver, MpcSolution
from drake_dcm.mpc.feasibility import SoleRectangle
from drake_dcm.mpc.stats import STATS, STATUS_CODES, MpcStats, MpcStatus
from drake_dcm.mpc.timing import OmegaForTiming, search_timing, trailing_reach_deadline
from drake_dcm.omega import OmegaTrajectory
from drake_dcm.reference import DcmReference, PlanReference

LOG = logging.getLogger("drake_dcm.mpc")


@dc.dataclass(frozen=True)
class MpcState:
    """Abstract state: the adjusted plan, the DCM reference, and the counters."""

    plan: FootstepPlan
    reference: DcmReference
    stats: np.ndarray

    def __deepcopy__(self, memo) -> MpcState:
        return self  # immutable: Drake's copies of abstract values can share it


def status_code(status: str) -> int:
    return STATUS_CODES.get(status, STATUS_CODES[MpcStatus.ERROR])


class DcmMpc(LeafSystem):
    """The DCM-MPC as a Drake system.

    Inputs: "dcm", "dcm_dot" (3 each, world frame, m and m/s), "footstep_plan"
    (abstract nominal `FootstepPlan`), "omega" (abstract `OmegaTrajectory`),
    and "kinematics" (abstract `WbcKinematics`, optional): the swing foot's
    sole position and velocity for `mpc.feasibility.swing_reach` (without it
    the swing reach is not applied).
    Outputs: "adjusted_plan" (abstract `FootstepPlan`), "dcm_reference"
    (abstract 3-D `DcmReference` for the tracker), "steps" (3n: x, y, yaw of
    every step as currently adjusted) and "mpc_stats" (see `STATS`).
    The update runs every `config.update_period` seconds.

    With `config.timing.enabled` the update also chooses the current swing's
    touchdown time (`drake_dcm.mpc.timing`): "adjusted_plan" is then retimed,
    and the reference comes from the chosen candidate with omega(t) planned by
    `omega_of(plan)` (e.g. `OmegaPlanner.plan`; None: the "omega" input for
    every timing, exact on flat ground only).
    """

    def __init__(self, config: MpcConfig, nominal: PlanReference,
                 cop_config: CopReferenceConfig | None = None,
                 sole: SoleRectangle | None = None,
                 omega_of: Callable[[FootstepPlan], OmegaTrajectory] | None = None):
        super().__init__()
        self._solver = DcmMpcSolver(config, cop_config, sole)
        self._config = self._solver.config
        self._omega_of = None if omega_of is None else OmegaForTiming(omega_of)
        self._nominal = nominal
        n = nominal.plan.num_steps
        self._dcm = self.DeclareVectorInputPort("dcm", 3)
        self._dcm_dot = self.DeclareVectorInputPort("dcm_dot", 3)
        self._plan = self.DeclareAbstractInputPort("footstep_plan", Value[object](nominal.plan))
        self._omega = self.DeclareAbstractInputPort("omega", Value[object](nominal.omega))
        self._kinematics = self.DeclareAbstractInputPort("kinematics", Value[object](None))
        stats = MpcStats(np.zeros(len(STATS)))
        stats.status, stats.objective, stats.gap = STATUS_CODES[MpcStatus.NONE], np.nan, np.nan
        initial = MpcState(nominal.plan, nominal.dcm, stats[:])
        self._state = self.DeclareAbstractState(Value[object](initial))
        deps = {self.abstract_state_ticket(self._state)}
        self.DeclareAbstractOutputPort("adjusted_plan", lambda: Value[object](nominal.plan),
                                       lambda c, o: o.set_value(self._get(c).plan),
                                       prerequisites_of_calc=deps)
        self.DeclareAbstractOutputPort("dcm_reference", lambda: Value[object](nominal.dcm),
                                       lambda c, o: o.set_value(self._get(c).reference),
                                       prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("steps", BasicVector(3 * n), self._calc_steps,
                                     prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("mpc_stats", BasicVector(len(STATS)),
                                     lambda c, o: o.SetFromVector(self._get(c).stats),
                                     prerequisites_of_calc=deps)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._config.update_period, 0.0,
                                                    self._update)

    @property
    def solver(self) -> DcmMpcSolver:
        return self._solver

    def _get(self, context) -> MpcState:
        return context.get_abstract_state(self._state).get_value()

    def _calc_steps(self, context, output) -> None:
        plan = self._get(context).plan
        output.SetFromVector(np.array([[s.x, s.y, s.yaw] for s in plan.steps]).reshape(-1))

    def _update(self, context, state) -> None:
        old = self._get(context)
        t = context.get_time()
        stats = MpcStats(old.stats.copy())
        stats.updates += 1
        plan, reference = old.plan, old.reference
        try:
            if self._config.force_failure:
                raise RuntimeError("forced failure (mpc.force_failure, a test option)")
            nominal = self._plan.Eval(context)
            if plan.num_steps != nominal.num_steps:
                plan = nominal  # a new plan from the planner: start from it
            dcm, dcm_dot = self._dcm.Eval(context), self._dcm_dot.Eval(context)
            x0 = np.array([[dcm[0], dcm_dot[0]], [dcm[1], dcm_dot[1]]])
            omega = self._omega.Eval(context)
            swing_foot = self._swing_foot(context, plan, t)
            if self._config.timing.enabled:
                found = search_timing(self._solver, nominal, plan, t, x0,
                                      self._omega_of or (lambda _: omega),
                                      latest_liftoff=self._latest_liftoff(context, plan, t),
                                      swing_foot=swing_foot)
                sol, plan, omega = found.solution, found.plan, found.omega
                solve_ms = found.search_ms
            else:
                sol = self._solver.solve(nominal, plan, t, x0, omega, swing_foot=swing_foot)
                solve_ms = sol.solve_ms
            plan = _with_steps(plan, sol)
            reference = self._reference(sol, omega)
            status = sol.status
            stats.solve_ms, stats.objective, stats.gap = solve_ms, sol.objective, sol.gap
            stats.nodes = sol.nodes
        except Exception as err:  # never let a solver problem stop the simulation
            status = MpcStatus.ERROR
            stats.solve_ms = np.nan
            if stats.failures == 0 or stats.failures % 100 == 0:
                LOG.warning("MPC update at t = %.3f s failed (%s); keeping the last plan", t, err)
        if status != MpcStatus.OPTIMAL:
            stats.failures += 1
        stats.status = status_code(status)
        state.get_mutable_abstract_state(self._state).set_value(MpcState(plan, reference, stats[:]))

    def _swing_foot(self, context, plan: FootstepPlan, t: float) -> np.ndarray | None:
        """(2, 2) horizontal position and velocity of the swinging sole, or None."""
        if not self._config.feasibility.swing_reach or not self._kinematics.HasValue(context):
            return None
        phase = plan.phase_at(t)
        kin = self._kinematics.Eval(context)
        if phase.kind != PhaseKind.SINGLE or kin is None:
            return None
        foot = kin.foot(phase.swing_side)
        return np.c_[foot.p[:2], foot.V[3:5]]

    def _latest_liftoff(self, context, plan: FootstepPlan, t: float) -> float:
        """In a double support, the latest time (s) the next foot may lift off while the CoM
        stays within `timing.trailing_reach` of it (`trailing_reach_deadline`); inf when
        that is off, outside a double support, or without the kinematics input."""
        reach = self._config.timing.trailing_reach
        if reach <= 0.0 or not self._kinematics.HasValue(context):
            return np.inf
        phase = plan.phase_at(t)
        kin = self._kinematics.Eval(context)
        nxt = phase.step_index + 1
        if phase.kind != PhaseKind.DOUBLE or kin is None or not 0 <= nxt < plan.num_steps:
            return np.inf
        sole = kin.foot(plan.steps[nxt].side).p
        return t + trailing_reach_deadline(kin.com, kin.com_vel, sole, reach)

    def _reference(self, sol: MpcSolution, omega: OmegaTrajectory) -> DcmReference:
        """3-D reference: x-y from the MPC window, z from the nominal height plan."""
        nominal = self._nominal.dcm
        z = nominal.dcm[:, 2]
        t = sol.t
        dcm = np.c_[sol.dcm, np.interp(t, nominal.t, z)]
        dcm_dot = np.c_[sol.dcm_dot, np.interp(t, nominal.t, nominal.dcm_dot[:, 2])]
        b0 = float(omega.sample(t[0]).b[0])
        vrp_xy = np.vstack([sol.dcm[0] - sol.dcm_dot[0] / b0, sol.vrp])
        vrp = np.c_[vrp_xy, np.interp(t, nominal.t, nominal.vrp[:, 2])]
        return DcmReference(t, dcm, dcm_dot, vrp, omega)


def _with_steps(plan: FootstepPlan, sol: MpcSolution) -> FootstepPlan:
    """`plan` with the solution's steps (unchanged when the solve failed)."""
    if not sol.ok:
        return plan
    steps = list(plan.steps)
    for row, j in zip(sol.steps, sol.window.step_indices, strict=True):
        steps[j] = steps[j].moved(row[0], row[1], row[2])
    return plan.with_steps(steps)
