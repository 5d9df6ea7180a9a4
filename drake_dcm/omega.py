"""The omega(t) planner: time-varying natural frequency from a CoM height plan (note section 2).

The vertical row of the CoM dynamics, zddot + g = (omega² - omegadot)(z - z_ecmp),
gives the Riccati-type equation

    omegadot = omega² - kappa(t),   kappa = (zddot + g) / (z - z_ecmp),

which diverges forward in time and converges in reverse time. We integrate it
backwards (classical RK4) from the rest value omega_f = sqrt(g / (z_f - z_ecmp,f)).
Units: s, m, rad/s.
"""

from __future__ import annotations

import dataclasses as dc
import itertools
import math

import numpy as np

from drake_dcm.cop_reference import CopReference
from drake_dcm.geometry import GRAVITY
from drake_dcm.interpolation import hermite_interpolate
from drake_dcm.validation import ConfigError, check_positive


@dc.dataclass(frozen=True)
class HeightSample:
    """CoM height z, its derivatives, and the eCMP (CoP) height, all in m, m/s, m/s²."""

    z: np.ndarray
    zdot: np.ndarray
    zddot: np.ndarray
    z_ecmp: np.ndarray


@dc.dataclass(frozen=True)
class ComHeightPlan:
    """CoM height `height` (m) above the reference CoP height (note section 2).

    The CoP height follows the stance foot and moves on minimum-jerk segments
    in double support (see `cop_reference`), so z(t) = z_cop(t) + height is C2.
    Flat ground gives a constant height above the ground.
    """

    cop: CopReference
    height: float

    def __post_init__(self) -> None:
        check_positive("com_height", self.height, "m")

    @property
    def t_end(self) -> float:
        return self.cop.duration

    @property
    def knots(self) -> np.ndarray:
        """Segment boundaries (s), where the height plan's third derivative jumps."""
        return np.append(self.cop.t_start, self.cop.t_end[-1])

    def sample(self, t: np.ndarray) -> HeightSample:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        z_ecmp = self.cop.sample(t, 0)[:, 2]
        return HeightSample(
            z=z_ecmp + self.height,
            zdot=self.cop.sample(t, 1)[:, 2],
            zddot=self.cop.sample(t, 2)[:, 2],
            z_ecmp=z_ecmp,
        )


@dc.dataclass(frozen=True)
class OmegaSample:
    """omega (rad/s), omegadot (rad/s²) and b = omega - omegadot/omega (1/s)."""

    omega: np.ndarray
    omega_dot: np.ndarray

    @property
    def b(self) -> np.ndarray:
        """Rate of the DCM dynamics, xidot = b (xi - r_vrp) (eq. 3)."""
        return self.omega - self.omega_dot / self.omega

    def vrp_height(self, gravity: float = GRAVITY) -> np.ndarray:
        """g / (omega² - omegadot): height of the VRP above the eCMP (eq. 4), m, for gravity
        g (m/s^2)."""
        return gravity / (self.omega**2 - self.omega_dot)


@dc.dataclass(frozen=True)
class OmegaTrajectory:
    """omega(t) on a grid; `sample` interpolates (cubic Hermite) at any time.

    Before the grid and after its end the end values are held (omegadot = 0).
    """

    t: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray

    def __deepcopy__(self, memo) -> OmegaTrajectory:
        return self  # immutable: Drake's copies of abstract values can share it

    @property
    def t_end(self) -> float:
        return float(self.t[-1])

    def sample(self, t: np.ndarray | float) -> OmegaSample:
        omega, omega_dot = hermite_interpolate(self.t, self.omega, self.omega_dot, t)
        return OmegaSample(omega, omega_dot)

    @staticmethod
    def constant(omega: float, t_end: float = 1.0) -> OmegaTrajectory:
        """A constant omega (flat ground, constant height), e.g. sqrt(g / 0.925)."""
        check_positive("omega", omega, "rad/s")
        t = np.array([0.0, max(t_end, 1e-9)])
        return OmegaTrajectory(t, np.full(2, float(omega)), np.zeros(2))


def omega_key(plan) -> tuple:
    """What omega(t) of a `FootstepPlan` depends on: the foot heights, and the timing unless
    every foot stands at one height (flat ground: omega is constant whatever the timing)."""
    heights = (plan.initial_left.z, plan.initial_right.z, *(s.z for s in plan.steps))
    if max(heights) - min(heights) <= 1e-12:
        return ("flat", heights[0])
    return (heights, plan.initial_double_support_duration, tuple(plan.step_durations),
            tuple(plan.double_support_durations))


def plan_omega(height_plan, dt: float = 0.005, gravity: float = GRAVITY) -> OmegaTrajectory:
    """Integrate omegadot = omega² - kappa(t) backwards in time (RK4, steps <= `dt` s),
    kappa = (zddot + g) / (z - z_ecmp) with gravity g (m/s^2).

    `height_plan` is any object with `knots` (breakpoints of its
    smoothness, first = start time) and `sample(t) -> HeightSample`, e.g.
    `ComHeightPlan`. Each interval between knots gets uniform RK4 steps, so the
    method keeps its fourth order across the kinks.
    """
    check_positive("omega.dt", dt, "s")
    knots = np.asarray(height_plan.knots, dtype=float)
    if len(knots) < 2 or np.any(np.diff(knots) <= 0.0):
        raise ConfigError("height plan knots: must be at least two increasing times (s)")
    pieces = [np.linspace(a, b, max(1, math.ceil((b - a) / dt - 1e-9)) + 1)[:-1]
              for a, b in itertools.pairwise(knots)]
    t = np.append(np.concatenate(pieces), knots[-1])
    n = len(t) - 1
    h = np.diff(t)
    # kappa at the grid points and the RK4 midpoints, vectorised
    t_all = np.empty(2 * n + 1)
    t_all[0::2] = t
    t_all[1::2] = t[:-1] + 0.5 * h
    hs = height_plan.sample(t_all)
    dz = hs.z - hs.z_ecmp
    if np.any(~np.isfinite(dz)) or np.any(dz <= 0.0):
        k = int(np.argmax(~(dz > 0.0)))
        raise ConfigError(
            f"com height above the eCMP at t = {t_all[k]:.3f} s is {dz[k]:.4f} m: must be > 0"
        )
    kappa = (hs.zddot + gravity) / dz
    if np.any(kappa <= 0.0):
        k = int(np.argmax(kappa <= 0.0))
        raise ConfigError(
            f"com height plan: zddot = {hs.zddot[k]:.3f} m/s² at t = {t_all[k]:.3f} s: "
            f"must be > -g = {-gravity} m/s² (the feet cannot pull)"
        )
    omega = np.empty(n + 1)
    omega[n] = math.sqrt(kappa[-1])  # rest value at the end of the plan

    def f(w: float, kap: float) -> float:  # d omega / d tau, tau = -t (reverse time)
        return kap - w * w

    for k in range(n, 0, -1):
        w, hk = omega[k], h[k - 1]
        k_end, k_mid, k_start = kappa[2 * k], kappa[2 * k - 1], kappa[2 * k - 2]
        f1 = f(w, k_end)
        f2 = f(w + 0.5 * hk * f1, k_mid)
        f3 = f(w + 0.5 * hk * f2, k_mid)
        f4 = f(w + hk * f3, k_start)
        omega[k - 1] = w + hk / 6.0 * (f1 + 2 * f2 + 2 * f3 + f4)
    omega_dot = omega**2 - kappa[::2]
    return OmegaTrajectory(t, omega, omega_dot)
