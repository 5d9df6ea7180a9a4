"""Minimum-jerk swing-foot trajectories, replanned when the target step moves.

A minimum-jerk trajectory between two states (position, velocity,
acceleration) is the quintic polynomial that meets all six boundary
conditions. The swing foot moves its sole centre (world frame, m) and yaw
(rad) from the lift-off pose to the target footstep:

* x, y and yaw: one quintic over the whole single support, ending at rest;
* z: up to `lift_height` above the higher of the two ends at mid-swing, then
  down, each half a quintic that ends at rest, then after the planned
  touchdown time it keeps descending at `touchdown_speed` until contact.

Replanning (`SwingTrajectory.retarget`) starts new quintics from the current
desired state, so position, velocity and acceleration stay continuous.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np

from drake_dcm.footsteps import Footstep
from drake_dcm.validation import check_range


@dc.dataclass
class SwingConfig:
    """Swing apex above the higher end (m) and descent speed after the planned touchdown (m/s)."""

    lift_height: float = 0.08
    touchdown_speed: float = 0.1

    def validate(self, name: str = "swing") -> None:
        check_range(f"{name}.lift_height", self.lift_height, 0.0, 0.5, lo_open=True, unit="m")
        check_range(f"{name}.touchdown_speed", self.touchdown_speed, 0.0, 1.0, unit="m/s")


@dc.dataclass(frozen=True)
class Quintic:
    """Minimum-jerk polynomial on [t0, t0 + T] for k channels; clamped at both ends."""

    t0: float
    T: float
    coeffs: np.ndarray  # (6, k): p(s) = sum_j c_j s^j, s = t - t0

    @staticmethod
    def fit(t0: float, T: float, p0, v0, a0, p1, v1, a1) -> Quintic:
        """The quintic meeting (p, v, a) at t0 and at t0 + T (each of shape (k,))."""
        p0, v0, a0, p1, v1, a1 = (np.atleast_1d(np.asarray(x, dtype=float))
                                  for x in (p0, v0, a0, p1, v1, a1))
        T = max(float(T), 1e-6)
        c0, c1, c2 = p0, v0, 0.5 * a0
        # Remaining coefficients from the end conditions (standard closed form).
        dp = p1 - (c0 + c1 * T + c2 * T**2)
        dv = v1 - (c1 + 2 * c2 * T)
        da = a1 - 2 * c2
        c3 = (10 * dp - 4 * dv * T + 0.5 * da * T**2) / T**3
        c4 = (-15 * dp + 7 * dv * T - da * T**2) / T**4
        c5 = (6 * dp - 3 * dv * T + 0.5 * da * T**2) / T**5
        return Quintic(float(t0), T, np.stack([c0, c1, c2, c3, c4, c5]))

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p, v, a) at time t, held at the end values outside the interval."""
        s = min(max(t - self.t0, 0.0), self.T)
        s2, s3 = s * s, s * s * s
        if t > self.t0 + self.T or t < self.t0:  # held at the end value, at rest
            basis = np.array([[1.0, s, s2, s3, s3 * s, s3 * s2], [0.0] * 6, [0.0] * 6])
        else:
            basis = np.array([[1.0, s, s2, s3, s3 * s, s3 * s2],
                              [0.0, 1.0, 2 * s, 3 * s2, 4 * s3, 5 * s3 * s],
                              [0.0, 0.0, 2.0, 6 * s, 12 * s2, 20 * s3]])
        p, v, a = basis @ self.coeffs
        return p, v, a


@dc.dataclass(frozen=True)
class SwingSample:
    """Desired sole centre (m, m/s, m/s^2) and yaw (rad, rad/s, rad/s^2), world frame."""

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    yaw: float
    yaw_rate: float
    yaw_acc: float


@dc.dataclass(frozen=True)
class SwingTrajectory:
    """A swing from lift-off (`t_start`) to the planned touchdown (`t_end`) at `target`."""

    t_start: float
    t_end: float
    target: Footstep
    planar: Quintic  # x, y, yaw
    up: Quintic | None  # z, first half (None once replanned past the apex)
    down: Quintic  # z, second half
    touchdown_speed: float

    @staticmethod
    def plan(t_start: float, t_end: float, p0: np.ndarray, yaw0: float, target: Footstep,
             config: SwingConfig) -> SwingTrajectory:
        """Swing from rest at (p0, yaw0) to `target`, lifting `lift_height` at mid-swing."""
        yaw1 = yaw0 + _wrap(target.yaw - yaw0)
        planar = Quintic.fit(t_start, t_end - t_start, [p0[0], p0[1], yaw0], np.zeros(3),
                             np.zeros(3), [target.x, target.y, yaw1], np.zeros(3), np.zeros(3))
        t_mid = 0.5 * (t_start + t_end)
        apex = max(p0[2], target.z) + config.lift_height
        up = Quintic.fit(t_start, t_mid - t_start, p0[2], 0.0, 0.0, apex, 0.0, 0.0)
        down = Quintic.fit(t_mid, t_end - t_mid, apex, 0.0, 0.0, target.z, 0.0, 0.0)
        return SwingTrajectory(t_start, t_end, target, planar, up, down, config.touchdown_speed)

    def retarget(self, t: float, target: Footstep) -> SwingTrajectory:
        """Replan from the desired state at t to a moved `target`, same touchdown time."""
        now = self.sample(t)
        t_rest = max(self.t_end - t, 1e-3)
        yaw1 = now.yaw + _wrap(target.yaw - now.yaw)
        planar = Quintic.fit(t, t_rest, [now.p[0], now.p[1], now.yaw],
                             [now.v[0], now.v[1], now.yaw_rate], [now.a[0], now.a[1], now.yaw_acc],
                             [target.x, target.y, yaw1], np.zeros(3), np.zeros(3))
        if self.up is not None and t < self.up.t0 + self.up.T:
            apex = self.up(self.up.t0 + self.up.T)[0][0]
            up = Quintic.fit(t, self.up.t0 + self.up.T - t, now.p[2], now.v[2], now.a[2],
                             apex, 0.0, 0.0)
            down = Quintic.fit(self.down.t0, self.down.T, apex, 0.0, 0.0, target.z, 0.0, 0.0)
        else:
            up = None
            down = Quintic.fit(t, t_rest, now.p[2], now.v[2], now.a[2], target.z, 0.0, 0.0)
        return SwingTrajectory(self.t_start, self.t_end, target, planar, up, down,
                               self.touchdown_speed)

    def sample(self, t: float) -> SwingSample:
        """Desired sole state at time t (after `t_end` it descends at the touchdown speed)."""
        xy, vxy, axy = self.planar(t)
        if self.up is not None and t < self.up.t0 + self.up.T:
            z, vz, az = self.up(t)
        else:
            z, vz, az = self.down(t)
        z, vz, az = float(z[0]), float(vz[0]), float(az[0])
        if t > self.t_end:
            z -= self.touchdown_speed * (t - self.t_end)
            vz = -self.touchdown_speed
        return SwingSample(np.array([xy[0], xy[1], z]), np.array([vxy[0], vxy[1], vz]),
                           np.array([axy[0], axy[1], az]), float(xy[2]), float(vxy[2]),
                           float(axy[2]))


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))
