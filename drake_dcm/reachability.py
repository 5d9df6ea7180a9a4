"""Two-circle reachability region and per-step yaw limits (paper eq. 21, Fig. 3; note section 7).

The box limits give where a left foot may land in the frame of the right foot
it steps from (x forward, y toward the left); a right step mirrors y. Both
circle centres sit on the lateral line x = x_c through the box centre
(x_c, y_c), at y_c -/+ e, with radius r. Choosing

    r - e = b           (lens spans the box's y range at x = x_c)
    r² - e² = a²        (lens spans the box's x range at y = y_c)

with a, b the box half-sizes gives r = (a²/b + b)/2, e = (a²/b - b)/2. The lens
lies inside the box and touches all four sides. x_min defaults to -0.2 m: the
paper's +0.2 m most likely lost a minus sign (it would forbid stepping in place).
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np

from drake_dcm.footsteps import Footstep
from drake_dcm.geometry import Side, rot2, side_sign, wrap_angle
from drake_dcm.validation import ConfigError, check_range


@dc.dataclass
class ReachabilityConfig:
    """Box limits (m) of a left step in the frame of the right stance foot, and yaw limits (rad).

    `yaw_min`/`yaw_max` bound the yaw of a left step relative to the right
    foot it steps from (positive turns the toes outward); right steps mirror
    them. The defaults (+-0.4 rad) are kinematic limits of the hip yaw joint
    with margin for a 0.9 rad turn in six steps (Fig. 8).
    """

    x_min: float = -0.2
    x_max: float = 0.4
    y_min: float = 0.175
    y_max: float = 0.35
    yaw_min: float = -0.4
    yaw_max: float = 0.4

    def validate(self, name: str = "reachability") -> None:
        check_range(f"{name}.x_min", self.x_min, -1.0, 1.0, unit="m")
        check_range(f"{name}.x_max", self.x_max, self.x_min, 1.0, lo_open=True, unit="m")
        check_range(f"{name}.y_min", self.y_min, -1.0, 1.0, unit="m")
        check_range(f"{name}.y_max", self.y_max, self.y_min, 1.0, lo_open=True, unit="m")
        check_range(f"{name}.yaw_min", self.yaw_min, -math.pi / 2, math.pi / 2, unit="rad")
        check_range(f"{name}.yaw_max", self.yaw_max, self.yaw_min, math.pi / 2, unit="rad")


@dc.dataclass(frozen=True)
class TwoCircleRegion:
    """The lens of two circles of radius `radius` (m), centred at `centers_left`.

    `centers_left` (2, 2) are the centres, one per row, in the stance-foot frame
    for a left step; `centers(side)` mirrors them for a right step.
    """

    centers_left: np.ndarray
    radius: float
    yaw_limits_left: tuple[float, float]

    @staticmethod
    def from_config(config: ReachabilityConfig) -> TwoCircleRegion:
        config.validate()
        a = 0.5 * (config.x_max - config.x_min)
        b = 0.5 * (config.y_max - config.y_min)
        if b <= 0 or a <= 0:
            raise ConfigError("reachability box must have positive size")
        x_c = 0.5 * (config.x_max + config.x_min)
        y_c = 0.5 * (config.y_max + config.y_min)
        r = 0.5 * (a * a / b + b)
        e = 0.5 * (a * a / b - b)
        centers = np.array([[x_c, y_c - e], [x_c, y_c + e]])
        return TwoCircleRegion(centers, r, (config.yaw_min, config.yaw_max))

    def centers(self, side: str) -> np.ndarray:
        """Circle centres (2, 2) in the stance-foot frame for a step of foot `side`."""
        return self.centers_left * np.array([1.0, side_sign(side)])

    def yaw_limits(self, side: str) -> tuple[float, float]:
        """Bounds on (step yaw - stance yaw) for a step of foot `side` (rad)."""
        lo, hi = self.yaw_limits_left
        return (lo, hi) if side == Side.LEFT else (-hi, -lo)

    def world_centers(self, stance: Footstep, side: str) -> np.ndarray:
        """Circle centres (2, 2) in the world frame around a stance foot."""
        return stance.xy + self.centers(side) @ rot2(stance.yaw).T

    def margin(self, stance: Footstep, step: Footstep) -> float:
        """r - max_i |p_step - c_i| (m): >= 0 inside the lens."""
        d = np.linalg.norm(step.xy - self.world_centers(stance, step.side), axis=1)
        return float(self.radius - d.max())

    def contains(self, stance: Footstep, step: Footstep, tol: float = 1e-9) -> bool:
        """Whether `step` lies in the lens around `stance` and within the yaw limits."""
        lo, hi = self.yaw_limits(step.side)
        dyaw = wrap_angle(step.yaw - stance.yaw)
        return self.margin(stance, step) >= -tol and lo - tol <= dyaw <= hi + tol


def swing_reach_interval(p0: float, v0: float, time_left: float,
                         max_acc: float) -> tuple[float, float]:
    """Where a foot at p0 (m) moving at v0 (m/s) can stop within `time_left` (s), |acc| <= max_acc.

    The reachable set of a double integrator with a zero final velocity is an
    interval; its ends are bang-bang: accelerate for t1 = (T - v0/a)/2 toward
    the end, then brake to rest. If |v0| > a T the foot cannot stop in time:
    the interval collapses to where braking for all of T brings it.
    """
    T, a = max(float(time_left), 0.0), float(max_acc)
    if abs(v0) >= a * T:
        p = p0 + v0 * T - np.sign(v0) * 0.5 * a * T * T
        return p, p

    def farthest(v: float) -> float:  # largest displacement along +x, ending at rest
        t1 = 0.5 * (T - v / a)
        peak = v + a * t1
        return v * t1 + 0.5 * a * t1 * t1 + 0.5 * peak * peak / a

    return p0 - farthest(-v0), p0 + farthest(v0)
