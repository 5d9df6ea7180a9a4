"""DCM rate from the DCM and the centre of pressure, by the DCM dynamics (paper eq. 3)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem

from drake_dcm.omega import OmegaSample, OmegaTrajectory


def dcm_rate_from_cop(dcm: np.ndarray, cop: np.ndarray, w: OmegaSample) -> np.ndarray:
    """xidot = b (xi - r_vrp) with r_vrp = r_cop + [0, 0, g/(omega² - omegadot)] (eqs. 3-4).

    `dcm`, `cop` in m, world frame; `w` omega sampled at one time. Assumes zero
    angular momentum rate, so that the eCMP is the CoP (section IV.C).
    """
    vrp = np.asarray(cop, dtype=float) + np.array([0.0, 0.0, w.vrp_height.item()])
    return w.b.item() * (np.asarray(dcm, dtype=float) - vrp)


class DcmRateFromCop(LeafSystem):
    """Inputs "dcm" (3, m), "cop" (3, m, e.g. of the WBC's contact forces) and "omega"
    (abstract `OmegaTrajectory`); output "dcm_rate" (3, m/s), world frame.

    For the MPC's initial state: unlike differentiating the measured CoM
    motion, it has no spikes at touchdown impacts, and it is the rate that the
    MPC's own model (eq. 3) assigns to the realised CoP.
    """

    def __init__(self) -> None:
        super().__init__()
        self._dcm = self.DeclareVectorInputPort("dcm", 3)
        self._cop = self.DeclareVectorInputPort("cop", 3)
        self._omega = self.DeclareAbstractInputPort(
            "omega", Value[object](OmegaTrajectory.constant(1.0)))
        self.DeclareVectorOutputPort("dcm_rate", 3, self._calc)

    def _calc(self, context, output) -> None:
        w = self._omega.Eval(context).sample(context.get_time())
        output.SetFromVector(dcm_rate_from_cop(self._dcm.Eval(context), self._cop.Eval(context), w))
