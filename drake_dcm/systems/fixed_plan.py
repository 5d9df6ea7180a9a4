"""Fixed-footstep reference source: the nominal plan and its reverse-time DCM reference."""

from __future__ import annotations

from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem

from drake_dcm.footsteps import FootstepPlan
from drake_dcm.reference import DcmReference


class FixedPlanSource(LeafSystem):
    """Outputs a constant `FootstepPlan` ("footstep_plan") and `DcmReference` ("dcm_reference").

    Same ports as the DCM-MPC, which replaces this source with adjusted steps.
    """

    def __init__(self, plan: FootstepPlan, reference: DcmReference):
        super().__init__()
        self._plan = plan
        self._reference = reference
        self.DeclareAbstractOutputPort("footstep_plan", lambda: Value(plan), self._calc_plan)
        self.DeclareAbstractOutputPort("dcm_reference", lambda: Value(reference),
                                       self._calc_reference)

    def _calc_plan(self, context, output) -> None:
        output.set_value(self._plan)

    def _calc_reference(self, context, output) -> None:
        output.set_value(self._reference)
