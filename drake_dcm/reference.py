"""The reference plan: omega(t), VRP and DCM for a footstep plan, by reverse-time integration.

Pipeline (paper section III.A): CoP segments from the footsteps (eq. 19) ->
CoM height plan -> omega(t) (reverse-time Riccati) -> VRP = CoP + [0, 0,
g/(omega² - omegadot)] (eq. 4) -> DCM by reverse-time Heun (eqs. 7, 10, 11),
starting at rest at the final VRP. World frame, SI units.
"""

from __future__ import annotations

import dataclasses as dc
import math
from typing import ClassVar

import numpy as np

from drake_dcm.cop_reference import CopReference, CopReferenceConfig, build_cop_reference
from drake_dcm.dcm_reverse import reverse_dcm_trajectory
from drake_dcm.footsteps import FootstepPlan
from drake_dcm.geometry import GRAVITY
from drake_dcm.interpolation import hermite_interpolate
from drake_dcm.omega import ComHeightPlan, OmegaTrajectory, plan_omega
from drake_dcm.validation import check_range
from drake_dcm.wbc.grid import grid_row, grid_times


@dc.dataclass
class ReferenceConfig:
    """CoM height (m above the CoP), CoP offsets, and the sample periods (s)."""

    com_height: float = 0.925
    cop: CopReferenceConfig = dc.field(default_factory=CopReferenceConfig)
    dt: float = 0.01
    omega_dt: float = 0.005

    def validate(self, name: str = "reference") -> None:
        check_range(f"{name}.com_height", self.com_height, 0.0, 3.0, lo_open=True, unit="m")
        self.cop.validate(f"{name}.cop")
        check_range(f"{name}.dt", self.dt, 1e-4, 0.1, unit="s")
        check_range(f"{name}.omega_dt", self.omega_dt, 1e-4, 0.1, unit="s")


@dc.dataclass(frozen=True)
class ReferenceSample:
    """Reference at one instant: DCM (m), its rate (m/s), VRP (m), omega (rad/s), omegadot."""

    dcm: np.ndarray
    dcm_dot: np.ndarray
    vrp: np.ndarray
    omega: float
    omega_dot: float

    @property
    def b(self) -> float:
        return self.omega - self.omega_dot / self.omega


@dc.dataclass(frozen=True)
class DcmReference:
    """A sampled 3-D DCM/VRP reference with omega(t); `sample(t)` interpolates.

    The DCM is interpolated with cubic Hermite splines through (dcm, dcm_dot),
    which is exact for the piecewise-quadratic DCM of the MPC; the VRP
    linearly. Outside [t[0], t[-1]] the end values are held at rest.
    `table(dt, t)` tabulates it once per object for every system that reads it.
    """

    TABLE_SPAN: ClassVar[float] = 0.1  # s tabulated at a time by `table`

    t: np.ndarray
    dcm: np.ndarray
    dcm_dot: np.ndarray
    vrp: np.ndarray
    omega: OmegaTrajectory
    _tables: dict = dc.field(default_factory=dict, init=False, repr=False, compare=False)

    def __deepcopy__(self, memo) -> DcmReference:
        return self  # immutable: Drake's copies of abstract values can share it

    def sample_many(self, t: np.ndarray) -> ReferenceSample:
        """`sample` at every time of t (K,): fields of shape (K, 3) and (K,)."""
        t = np.asarray(t, dtype=float)
        dcm, dcm_dot = hermite_interpolate(self.t, self.dcm, self.dcm_dot, t)
        vrp = np.stack([np.interp(t, self.t, self.vrp[:, i]) for i in range(3)], axis=1)
        w = self.omega.sample(t)
        return ReferenceSample(dcm, dcm_dot, vrp, np.asarray(w.omega), np.asarray(w.omega_dot))

    def table(self, dt: float, t: float):
        """(table, row): a `ReferenceTable` every dt (s) and the row of
        time t in it; the last table built if it holds t, else `TABLE_SPAN` seconds from t.

        The reference stays immutable: its tables are a pure function of it,
        shared by the tracker and the estimator.
        """
        table = self._tables.get(dt)
        k = None if table is None else table.index(t)
        if k is None:
            n = max(math.ceil(self.TABLE_SPAN / dt - 1e-9), 1)
            table, k = ReferenceTable.build(self, t, dt, n), 0
            self._tables[dt] = table
        return table, k

    def sample(self, t: float) -> ReferenceSample:
        dcm, dcm_dot = hermite_interpolate(self.t, self.dcm, self.dcm_dot, t)
        vrp = np.array([np.interp(t, self.t, self.vrp[:, i]) for i in range(3)])
        w = self.omega.sample(t)
        return ReferenceSample(dcm[0], dcm_dot[0], vrp, float(w.omega[0]), float(w.omega_dot[0]))



@dc.dataclass(frozen=True)
class ReferenceTable:
    """A DCM reference sampled on a regular time grid, for O(1) lookups at the control rate.

    Rows k hold the reference at t0 + k dt: DCM (m), its rate (m/s), VRP (m),
    omega (rad/s) and omegadot (rad/s^2), as `DcmReference.sample` gives them
    (end values held outside the reference's time span).
    """

    t0: float
    dt: float
    dcm: np.ndarray  # (K, 3)
    dcm_dot: np.ndarray
    vrp: np.ndarray
    omega: np.ndarray  # (K,)
    omega_dot: np.ndarray

    @staticmethod
    def build(reference: DcmReference, t0: float, dt: float, n: int) -> ReferenceTable:
        """Sample a `DcmReference` at t0 + k dt (s), k = 0 .. n - 1
        (`grid_times`)."""
        times = grid_times(t0, dt, n)
        s = reference.sample_many(times)
        return ReferenceTable(float(times[0]), dt, s.dcm, s.dcm_dot, s.vrp, s.omega, s.omega_dot)

    def index(self, t: float) -> int | None:
        """The row at time t, or None if t is not on the grid or outside it."""
        return grid_row(self.t0, self.dt, len(self.omega), t)


@dc.dataclass(frozen=True)
class PlanReference:
    """Everything planned for a footstep plan: CoP operators, omega, and the DCM reference."""

    plan: FootstepPlan
    cop: CopReference
    omega: OmegaTrajectory
    dcm: DcmReference


def plan_reference(plan: FootstepPlan, config: ReferenceConfig | None = None,
                   gravity: float = GRAVITY) -> PlanReference:
    """Plan omega(t), the VRP and the DCM for `plan` (reverse time from the final rest state)
    under gravity g (m/s^2; the plant's, `geometry.plant_gravity`, where there is one)."""
    config = config or ReferenceConfig()
    config.validate()
    cop = build_cop_reference(plan, config.cop)
    omega = plan_omega(ComHeightPlan(cop, config.com_height), dt=config.omega_dt,
                       gravity=gravity)
    n = max(1, math.ceil(cop.duration / config.dt - 1e-9))
    t = np.arange(n + 1) * config.dt
    w = omega.sample(t)
    vrp = cop.sample(t)
    vrp[:, 2] += w.vrp_height(gravity)
    b = w.b
    dcm = reverse_dcm_trajectory(b, vrp, vrp[-1], config.dt)
    dcm_dot = b[:, None] * (dcm - vrp)  # eq. 3
    return PlanReference(plan, cop, omega, DcmReference(t, dcm, dcm_dot, vrp, omega))


def standing_reference(plan: FootstepPlan, com_height: float, duration: float,
                       gravity: float = GRAVITY) -> DcmReference:
    """Constant DCM/VRP above the midpoint of the initial feet (flat ground, constant omega =
    sqrt(g / com_height))."""
    mid = 0.5 * (plan.initial_left.position + plan.initial_right.position)
    dcm = mid + np.array([0.0, 0.0, com_height])
    vrp = np.tile(dcm, (2, 1))
    t = np.array([0.0, duration])
    return DcmReference(t, vrp.copy(), np.zeros((2, 3)), vrp,
                        OmegaTrajectory.constant(math.sqrt(gravity / com_height), duration))


def nominal_reference(plan: FootstepPlan, config: ReferenceConfig, duration: float,
                      gravity: float = GRAVITY) -> DcmReference:
    """The plan's reverse-time DCM reference, or a standing one for `duration` (s) for a plan
    without steps, under gravity g (m/s^2)."""
    if not plan.steps:
        return standing_reference(plan, config.com_height, duration, gravity)
    return plan_reference(plan, config, gravity).dcm
