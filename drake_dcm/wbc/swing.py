"""Minimum-jerk swing-foot trajectories, replanned when the target step moves.

A minimum-jerk trajectory between two states (position, velocity,
acceleration) is the quintic polynomial that meets all six boundary
conditions. The swing foot moves its sole centre (world frame, m) and yaw
(rad) from the lift-off pose to the target footstep:

* z: up to `lift_height` above the higher of the two ends at mid-swing, then
  down, each half a quintic that ends at rest, then after the planned
  touchdown time it keeps descending at `touchdown_speed` until contact;
* x, y and yaw: one quintic from rest to rest. On level ground it spans the
  whole single support. Between ends more than `LEVEL_TOLERANCE` apart in
  height (a stair, a platform edge) it spans only the part of the swing in
  which the sole is at least `edge_clearance` above the higher end: the foot
  lifts before it moves and stops before it lowers, so neither the toe nor
  the heel meets a tread edge that lies between the two ends.

Replanning (`SwingTrajectory.retarget`) keeps that quintic and adds a
correction quintic (from the current correction state to the moved target,
ending at rest at the planned touchdown, starting no earlier than the x-y
motion does), and replans z from the current desired state, so position,
velocity and acceleration stay continuous. A late correction moves the foot
sideways while it lowers: the MPC's adjustments are small by then.
`SwingTrajectory.retimed` replans to another touchdown time (step timing
adaptation) with a bounded sole acceleration.
`SwingTrajectory.table` samples a trajectory on the control ticks, a tenth
of a second at a time, for the WBC.
"""

from __future__ import annotations

import dataclasses as dc
import math
from typing import ClassVar

import numpy as np

from drake_dcm.footsteps import Footstep
from drake_dcm.geometry import Quintic, min_jerk_inverse, wrap_angle
from drake_dcm.validation import check_range
from drake_dcm.wbc.grid import grid_row, grid_times

_XYZ = [0, 1, 3]  # columns x, y, z of a sample's [x, y, yaw, z]
LEVEL_TOLERANCE = 0.005  # m: swing ends closer in height than this count as level
RELIFT_HEIGHT = 0.03  # m above the target: the apex of a retimed swing that must rise again


@dc.dataclass
class SwingConfig:
    """Swing apex above the higher end (m), the clearance (m) above the higher end during the
    x-y motion between ends of different heights, the descent speed after the planned
    touchdown (m/s), and the largest sole acceleration (m/s^2) of a swing retimed to an
    earlier touchdown (`SwingTrajectory.retimed`)."""

    lift_height: float = 0.08
    edge_clearance: float = 0.02
    touchdown_speed: float = 0.1
    max_acceleration: float = 30.0  # m/s^2: bound of a retimed swing (it lands later if needed)

    def validate(self, name: str = "swing") -> None:
        check_range(f"{name}.lift_height", self.lift_height, 0.0, 0.5, lo_open=True, unit="m")
        check_range(f"{name}.edge_clearance", self.edge_clearance, 0.0, self.lift_height,
                    hi_open=True, unit="m")
        check_range(f"{name}.touchdown_speed", self.touchdown_speed, 0.0, 1.0, unit="m/s")
        check_range(f"{name}.max_acceleration", self.max_acceleration, 0.0, 1e3, lo_open=True,
                    unit="m/s^2")


@dc.dataclass(frozen=True)
class SwingSample:
    """Desired sole centre (m, m/s, m/s^2) and yaw (rad, rad/s, rad/s^2), world frame.

    From `SwingTrajectory.sample_many` the fields are arrays over the times.
    """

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
    planar: Quintic  # x, y, yaw: rest to rest, within the swing (see the module docstring)
    correction: Quintic | None  # x, y, yaw added by `retarget`, ending at t_end
    up: Quintic | None  # z, first half (None once replanned past the apex)
    down: Quintic  # z, second half
    touchdown_speed: float
    planned_touchdown: float | None = None  # the plan's touchdown, if retimed later than t_end
    _tables: dict = dc.field(default_factory=dict, init=False, repr=False, compare=False)

    TABLE_SPAN: ClassVar[float] = 0.1  # s tabulated at a time by `table`

    def __deepcopy__(self, memo) -> SwingTrajectory:
        return self  # immutable: its tables are a pure function of it

    @staticmethod
    def plan(t_start: float, t_end: float, p0: np.ndarray, yaw0: float, target: Footstep,
             config: SwingConfig) -> SwingTrajectory:
        """Swing from rest at (p0, yaw0) to `target`, lifting `lift_height` at mid-swing."""
        yaw1 = yaw0 + wrap_angle(target.yaw - yaw0)
        t_mid = 0.5 * (t_start + t_end)
        z0, z1 = float(p0[2]), target.z
        high = max(z0, z1)
        apex = high + config.lift_height
        up = Quintic.fit(t_start, t_mid - t_start, z0, 0.0, 0.0, apex, 0.0, 0.0)
        down = Quintic.fit(t_mid, t_end - t_mid, apex, 0.0, 0.0, z1, 0.0, 0.0)
        t_a, t_b = t_start, t_end
        if abs(z1 - z0) > LEVEL_TOLERANCE:  # x-y while z >= clear: between the two crossings
            clear = high + config.edge_clearance
            t_a += up.T * min_jerk_inverse((clear - z0) / (apex - z0))
            t_b = t_mid + down.T * min_jerk_inverse((apex - clear) / (apex - z1))
        planar = Quintic.fit(t_a, t_b - t_a, [p0[0], p0[1], yaw0], np.zeros(3), np.zeros(3),
                             [target.x, target.y, yaw1], np.zeros(3), np.zeros(3))
        return SwingTrajectory(t_start, t_end, target, planar, None, up, down,
                               config.touchdown_speed)

    def retarget(self, t: float, target: Footstep) -> SwingTrajectory:
        """Replan from the desired state at t to a moved `target`, same touchdown time."""
        now = self.sample(t)
        t_rest = max(self.t_end - t, 1e-3)
        end = self.planar(self.t_end)[0]  # where the planar quintic ends: x, y, yaw
        goal = np.array([target.x, target.y, now.yaw + wrap_angle(target.yaw - now.yaw)])
        t_c = max(t, self.planar.t0)
        if self.correction is None:
            c0 = np.zeros((3, 3))
        else:
            c0 = np.stack(self.correction(t_c))
        correction = Quintic.fit(t_c, max(self.t_end - t_c, 1e-3), *c0, goal - end, np.zeros(3),
                                 np.zeros(3))
        if self.up is not None and t < self.up.t0 + self.up.T:
            apex = self.up(self.up.t0 + self.up.T)[0][0]
            up = Quintic.fit(t, self.up.t0 + self.up.T - t, now.p[2], now.v[2], now.a[2],
                             apex, 0.0, 0.0)
            down = Quintic.fit(self.down.t0, self.down.T, apex, 0.0, 0.0, target.z, 0.0, 0.0)
        else:
            up = None
            down = Quintic.fit(t, t_rest, now.p[2], now.v[2], now.a[2], target.z, 0.0, 0.0)
        return SwingTrajectory(self.t_start, self.t_end, target, self.planar, correction, up,
                               down, self.touchdown_speed)

    @property
    def touchdown_request(self) -> float:
        """The touchdown time (s) the plan asked for (t_end unless the bound delayed it)."""
        return self.t_end if self.planned_touchdown is None else self.planned_touchdown

    def retimed(self, t: float, target: Footstep, t_end: float,
                max_acceleration: float) -> SwingTrajectory:
        """Replan from the desired state at t to `target`, landing at a new time `t_end`.

        x, y, yaw: one quintic from the current desired state to rest at the target;
        z: up to the apex at the new mid-swing (if still ahead by 0.05 s or more), then
        down to rest at the target height; a descending foot that would dip below the
        target's height on the way (a later touchdown than it was heading for) rises to
        `RELIFT_HEIGHT` above the target (or stays at its height) at half the time left.
        If the sole's acceleration would exceed `max_acceleration` (m/s^2), the
        remaining time is stretched until it does not
        (the foot lands later than asked). Position, velocity and acceleration stay
        continuous. Edge clearance (terrain) is not re-planned.
        """
        now = self.sample(t)
        goal = np.array([target.x, target.y, now.yaw + wrap_angle(target.yaw - now.yaw)])
        start = (np.array([now.p[0], now.p[1], now.yaw]),
                 np.array([now.v[0], now.v[1], now.yaw_rate]),
                 np.array([now.a[0], now.a[1], now.yaw_acc]))
        apex = None if self.up is None else float(self.up(self.up.t0 + self.up.T)[0][0])
        rest = max(t_end - t, 1e-3)
        for _ in range(40):
            end = t + rest
            planar = Quintic.fit(t, rest, *start, goal, np.zeros(3), np.zeros(3))
            mid = 0.5 * (self.t_start + end)
            if apex is not None and mid - t >= 0.05:
                up = Quintic.fit(t, mid - t, now.p[2], now.v[2], now.a[2], apex, 0.0, 0.0)
                down = Quintic.fit(mid, end - mid, apex, 0.0, 0.0, target.z, 0.0, 0.0)
            else:
                up = None
                down = Quintic.fit(t, rest, now.p[2], now.v[2], now.a[2], target.z, 0.0, 0.0)
                if down.evaluate(t + rest * np.linspace(0.0, 1.0, 41))[0].min() < target.z - 1e-4:
                    # a descending foot given more time would dip below the target's height
                    # (and touch down early, short of it): it rises again first
                    high = max(float(now.p[2]), target.z + RELIFT_HEIGHT)
                    up = Quintic.fit(t, 0.5 * rest, now.p[2], now.v[2], now.a[2], high, 0.0, 0.0)
                    down = Quintic.fit(t + 0.5 * rest, 0.5 * rest, high, 0.0, 0.0, target.z, 0.0,
                                       0.0)
            new = SwingTrajectory(self.t_start, end, target, planar, None, up, down,
                                  self.touchdown_speed, None if end <= t_end + 1e-9 else t_end)
            grid = t + rest * np.linspace(0.0, 1.0, 41)
            if float(np.max(np.linalg.norm(new.sample_many(grid).a, axis=1))) <= max_acceleration:
                break
            rest *= 1.05
        return new

    def sample(self, t: float) -> SwingSample:
        """Desired sole state at time t (after `t_end` it descends at the touchdown speed)."""
        s = self.sample_many(np.array([t]))
        return SwingSample(s.p[0], s.v[0], s.a[0], float(s.yaw[0]), float(s.yaw_rate[0]),
                           float(s.yaw_acc[0]))

    def sample_many(self, t: np.ndarray) -> SwingSample:
        """`sample` at every time of t (K,): fields of shape (K, 3) and (K,)."""
        pva = np.empty((3, len(t), 4))  # p, v, a of x, y, yaw, z
        pva[..., :3] = self.planar.evaluate(t)
        if self.correction is not None:
            pva[..., :3] += self.correction.evaluate(t)
        z = self.down.evaluate(t)
        if self.up is not None:
            rising = t < self.up.t0 + self.up.T
            z[:, rising] = self.up.evaluate(t[rising])
        pva[..., 3:] = z
        late = t > self.t_end
        pva[0, late, 3] -= self.touchdown_speed * (t[late] - self.t_end)
        pva[1, late, 3] = -self.touchdown_speed
        xyz = pva[..., _XYZ]
        return SwingSample(xyz[0], xyz[1], xyz[2], pva[0, :, 2], pva[1, :, 2], pva[2, :, 2])

    def table(self, dt: float, t: float) -> tuple[SwingTable, int]:
        """(table, row): a `SwingTable` every dt (s) and the row of time t in it; the last
        table built if it holds t, else `TABLE_SPAN` seconds from t."""
        table = self._tables.get(dt)
        k = None if table is None else table.index(t)
        if k is None:
            grid = grid_times(t, dt, max(math.ceil(self.TABLE_SPAN / dt - 1e-9), 1))
            table, k = SwingTable.of(self.sample_many(grid), float(grid[0]), dt), 0
            self._tables[dt] = table
        return table, k


@dc.dataclass(frozen=True)
class SwingTable:
    """Desired sole poses and rates on the grid t0 + k dt (world frame): position p (K, 3),
    R_WS (K, 3, 3), spatial velocity V and acceleration A (K, 6), [angular; linear]."""

    t0: float
    dt: float
    p: np.ndarray
    R: np.ndarray
    V: np.ndarray
    A: np.ndarray

    @staticmethod
    def of(s: SwingSample, t0: float, dt: float) -> SwingTable:
        """The rows of the samples s (array fields), at t0 + k dt."""
        n = len(s.p)
        c, sn = np.cos(s.yaw), np.sin(s.yaw)
        R = np.zeros((n, 3, 3))
        R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -sn, sn, c, 1.0
        V, A = np.zeros((n, 6)), np.zeros((n, 6))
        V[:, 2], V[:, 3:] = s.yaw_rate, s.v
        A[:, 2], A[:, 3:] = s.yaw_acc, s.a
        return SwingTable(t0, dt, s.p, R, V, A)

    def index(self, t: float) -> int | None:
        """The row at time t, or None if t is not on the grid or outside it."""
        return grid_row(self.t0, self.dt, len(self.p), t)
