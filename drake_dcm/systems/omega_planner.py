"""OmegaPlanner LeafSystem: omega(t) from the footstep plan's CoM height plan (note section 2)."""

from __future__ import annotations

from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem

from drake_dcm.cop_reference import CopReferenceConfig, build_cop_reference
from drake_dcm.footsteps import FootstepPlan
from drake_dcm.geometry import GRAVITY
from drake_dcm.omega import ComHeightPlan, OmegaTrajectory, omega_key, plan_omega
from drake_dcm.validation import check_positive


class OmegaPlanner(LeafSystem):
    """Input "footstep_plan" (abstract `FootstepPlan`); output "omega" (abstract `OmegaTrajectory`).

    Every `period` seconds (0.05 s in the paper's setup) it replans omega(t) by
    reverse-time integration if the plan's foot heights changed, or its timing
    where omega depends on it (not on flat ground: `omega_key`).
    """

    def __init__(self, initial_plan: FootstepPlan, com_height: float, *, period: float = 0.05,
                 omega_dt: float = 0.005, cop_config: CopReferenceConfig | None = None,
                 gravity: float = GRAVITY):
        super().__init__()
        check_positive("omega_planner.period", period, "s")
        self._com_height = com_height
        self._omega_dt = omega_dt
        self._gravity = gravity  # m/s^2
        self._cop_config = cop_config or CopReferenceConfig()
        self._plan = self.DeclareAbstractInputPort("footstep_plan", Value[object](initial_plan))
        initial = (omega_key(initial_plan), self.plan(initial_plan))
        self._state = self.DeclareAbstractState(Value[object](initial))
        self.DeclareAbstractOutputPort(
            "omega", lambda: Value[object](initial[1]), self._calc_omega,
            prerequisites_of_calc={self.abstract_state_ticket(self._state)})
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)

    def plan(self, plan: FootstepPlan) -> OmegaTrajectory:
        cop = build_cop_reference(plan, self._cop_config)
        return plan_omega(ComHeightPlan(cop, self._com_height), dt=self._omega_dt,
                          gravity=self._gravity)

    def _update(self, context, state) -> None:
        plan = self._plan.Eval(context)
        key = omega_key(plan)
        if key != context.get_abstract_state(self._state).get_value()[0]:
            state.get_mutable_abstract_state(self._state).set_value((key, self.plan(plan)))

    def _calc_omega(self, context, output) -> None:
        output.set_value(context.get_abstract_state(self._state).get_value()[1])
