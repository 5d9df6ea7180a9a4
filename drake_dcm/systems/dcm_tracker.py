"""PI DCM tracker LeafSystem at the control rate (note section 10): DCM error -> ldot_d."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem, ValueProducer

from drake_dcm.tracker import TrackerConfig, integrate_error, track


class TrackerLaw(NamedTuple):
    """The tracker's cache entry: its three outputs and the DCM error (m), world frame."""

    ldot_d: np.ndarray
    dcm_ref: np.ndarray
    vrp_cmd: np.ndarray
    error: np.ndarray


class DcmTracker(LeafSystem):
    """Inputs "com", "dcm" (3 each) and "dcm_reference" (abstract `DcmReference`).

    Outputs (direct feedthrough) "ldot_d" (N), "dcm_ref" and "vrp_cmd" (m),
    all world frame. The discrete state is the error integral (m s), updated
    every `period` seconds.
    """

    def __init__(self, config: TrackerConfig, mass: float, period: float):
        super().__init__()
        config.validate()
        self._config = config
        self._mass = mass
        self._period = period
        self._com = self.DeclareVectorInputPort("com", 3)
        self._dcm = self.DeclareVectorInputPort("dcm", 3)
        self._reference = self.DeclareAbstractInputPort("dcm_reference", Value[object](None))
        self._integral = self.DeclareDiscreteState(3)
        self._law = self.DeclareCacheEntry(
            "law", ValueProducer(allocate=lambda: Value[object](None), calc=self._calc_law),
            prerequisites_of_calc={self.all_input_ports_ticket(), self.time_ticket(),
                                   self.discrete_state_ticket(self._integral)})
        for name in ("ldot_d", "dcm_ref", "vrp_cmd"):
            self.DeclareVectorOutputPort(
                name, 3, lambda context, out, name=name: out.SetFromVector(
                    getattr(self._law.Eval(context), name)),
                prerequisites_of_calc={self._law.ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _calc_law(self, context, value) -> None:
        t = context.get_time()
        table, k = self._reference.Eval(context).table(self._period, t)
        out = track(self._config, self._mass, self._com.Eval(context), self._dcm.Eval(context),
                    table.dcm[k], table.dcm_dot[k], table.omega[k], table.omega_dot[k],
                    context.get_discrete_state(self._integral).get_value())
        value.set_value(TrackerLaw(out.ldot_d, table.dcm[k], out.vrp_cmd, out.error))

    def _update(self, context, discrete_state) -> None:
        error = self._law.Eval(context).error
        integral = context.get_discrete_state(self._integral).get_value()
        discrete_state.set_value(self._integral, integrate_error(
            self._config, integral, error, self._period))


