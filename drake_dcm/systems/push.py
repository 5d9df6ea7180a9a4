"""Push source: an `ExternallyAppliedSpatialForce` on the torso (paper section V, Figs. 9-10)."""

from __future__ import annotations

import dataclasses as dc
import numbers

import numpy as np
from pydrake.common.value import Value
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_dcm.footsteps import FootstepPlan
from drake_dcm.validation import ConfigError, check_range

MAX_PUSH_FORCE = 5000.0  #: N: the largest push magnitude (25 times the paper's 200 N)
MAX_PUSH_OFFSET = 2.0  #: m: the farthest point of application from the body's origin


@dc.dataclass
class PushConfig:
    """A constant force (N, world frame) on a body for `duration` seconds.

    The start is either `start_time` (s) or a step phase: `step` counts steps
    from 1 (the paper's "third step" is 3) and `phase` is the fraction of that
    step's single support (0.5 = midway through the swing). `point` is where
    the force acts, in the body frame (m).
    """

    force: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    start_time: float | None = None
    step: int | None = None
    phase: float = 0.5
    duration: float = 0.1
    body: str = "torso"
    point: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])

    def validate(self, name: str = "push") -> None:
        for field, limit, unit in (("force", MAX_PUSH_FORCE, "N"), ("point", MAX_PUSH_OFFSET, "m")):
            value = getattr(self, field)
            if len(value) != 3:
                raise ConfigError(f"{name}.{field} has {len(value)} entries: must have 3")
            for i, v in enumerate(value):
                check_range(f"{name}.{field}[{i}]", v, -limit, limit, unit=unit)
            norm = float(np.linalg.norm(value))
            if norm > limit:
                raise ConfigError(f"{name}.{field} = {list(value)}: its magnitude {norm:g} "
                                  f"{unit} must be at most {limit:g} {unit}")
        check_range(f"{name}.duration", self.duration, 0.0, 10.0, lo_open=True, unit="s")
        check_range(f"{name}.phase", self.phase, 0.0, 1.0)
        if (self.start_time is None) == (self.step is None):
            raise ConfigError(f"{name}: give exactly one of 'start_time' or 'step'")
        if self.start_time is not None:
            check_range(f"{name}.start_time", self.start_time, 0.0, 1e4, unit="s")
        if self.step is not None and (isinstance(self.step, bool)
                                      or not isinstance(self.step, numbers.Integral)):
            raise ConfigError(f"{name}.step = {self.step!r}: must be an integer (a step of the "
                              "plan, counted from 1)")
        if not self.body:
            raise ConfigError(f"{name}.body: must be a non-empty body name")

    def start(self, plan: FootstepPlan) -> float:
        """Start time (s) of the push along `plan`."""
        self.validate()
        if self.start_time is not None:
            return float(self.start_time)
        if int(self.step) != self.step or not 1 <= self.step <= plan.num_steps:
            raise ConfigError(f"push.step = {self.step}: must be an integer in "
                              f"[1, {plan.num_steps}] (the plan's steps)")
        i = int(self.step) - 1
        return plan.liftoff_time(i) + self.phase * plan.single_support_duration(i)

    @property
    def impulse(self) -> float:
        """Magnitude of the horizontal impulse (N s)."""
        return float(np.linalg.norm(self.force[:2]) * self.duration)


class PushSource(LeafSystem):
    """Outputs "spatial_forces" (abstract list of `ExternallyAppliedSpatialForce`) for the
    plant's applied-spatial-force input, and "push_force" (3, N, world frame) for logging.
    The force acts on `body_index` during [t_start, t_start + duration)."""

    def __init__(self, body_index, force: np.ndarray, t_start: float, duration: float,
                 point: np.ndarray | None = None):
        super().__init__()
        self._force = np.asarray(force, dtype=float)
        self._t0, self._t1 = float(t_start), float(t_start) + float(duration)
        self._push = ExternallyAppliedSpatialForce_[float]()
        self._push.body_index = body_index
        self._push.p_BoBq_B = np.zeros(3) if point is None else np.asarray(point, dtype=float)
        self._push.F_Bq_W = SpatialForce(np.zeros(3), self._force)
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: Value([ExternallyAppliedSpatialForce_[float]()]),
            self._calc_forces)
        self.DeclareVectorOutputPort("push_force", BasicVector(3), self._calc_force)

    def active(self, t: float) -> bool:
        return self._t0 <= t < self._t1

    def _calc_forces(self, context, output) -> None:
        output.set_value([self._push] if self.active(context.get_time()) else [])

    def _calc_force(self, context, output) -> None:
        output.SetFromVector(self._force if self.active(context.get_time()) else np.zeros(3))
