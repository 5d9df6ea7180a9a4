"""Metrics of a closed-loop run, as plain numpy functions over its log arrays.

Frames: world (x forward, y left), m and rad. Every metric here means the same
for the MPC and for fixed footsteps, except the DCM error against the
tracker's reference, which the MPC re-plans from the measured DCM at every
update (so it stays small by construction).

- Step adjustment: a taken step's touchdown target minus its nominal pose, in
  the world frame and in the frame of its stance foot (the foot it steps from,
  at that foot's nominal pose): +forward along the stance foot's x axis,
  +outward away from the stance foot (toward the swing side: +y of the stance
  frame for a left step, -y for a right step).
- Support polygon: the convex hull of the sole corners of the feet in
  contact (commanded contact flags; a foot stands where it last touched
  down, or at its initial pose).
- DCM outside the support: horizontal distance (m) of the DCM from the
  support polygon, 0 inside. The DCM leaves the stance foot in every
  single support of a walk; a push drives it further out, and a step
  adjustment puts the next support under it.
- CoP margin: distance (m) of the CoP inside the support polygon's edge
  (negative outside); 0 means the ankles have no torque left.
- Capture margin at touchdown: the DCM's distance inside the double-support
  polygon a step lands in (negative outside). The DCM inside the support
  means the robot can stop on these feet without another step (capture point
  theory); the larger the margin, the larger a further push it could absorb.
- DCM error against the nominal reference: how far the DCM is from the
  pre-push plan's; an MPC that moves steps departs from it by design.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np

from drake_dcm.footsteps import Footstep
from drake_dcm.geometry import SIDES, convex_hull, rot2, side_sign, sole_polygon, wrap_angle

#: m: a CoP closer than this to the support polygon's edge counts as at the edge
EDGE_TOLERANCE = 0.005


@dc.dataclass(frozen=True)
class ErrorStats:
    """RMS and maximum of a non-negative error over a window of samples (m); None when the
    window has no samples."""

    rms: float | None
    max: float | None


def error_stats(error: np.ndarray, mask: np.ndarray | None = None) -> ErrorStats:
    """RMS and max of `error` (N,) over the samples where `mask` is true (all by default)."""
    e = np.asarray(error, dtype=float)
    if mask is not None:
        e = e[np.asarray(mask, dtype=bool)]
    if not len(e):
        return ErrorStats(None, None)
    return ErrorStats(float(np.sqrt(np.mean(e**2))), float(np.max(e)))


@dc.dataclass(frozen=True)
class StepAdjustment:
    """One taken step's adjustment: target minus nominal.

    `step` counts from 1, `side` is the stepping foot. World frame: `dx`, `dy`
    (m) and `dyaw` (rad, +counter-clockwise, the same in every horizontal
    frame). Stance-foot frame (the foot it steps from, at its nominal pose):
    `forward` (m, + along the stance foot's x axis) and `outward` (m, + away
    from the stance foot, toward the swing side; negative is inward).
    """

    step: int
    side: str
    dx: float
    dy: float
    dyaw: float
    forward: float
    outward: float


def step_adjustment(step: int, nominal: Footstep, stance: Footstep,
                    target: np.ndarray) -> StepAdjustment:
    """The adjustment of step `step` (from 1) to `target` = [x, y, yaw] (world), given its
    `nominal` pose and the nominal pose of its `stance` foot."""
    d_world = np.asarray(target[:2], dtype=float) - nominal.xy
    d_stance = rot2(stance.yaw).T @ d_world
    return StepAdjustment(step, nominal.side, float(d_world[0]), float(d_world[1]),
                          wrap_angle(float(target[2]) - nominal.yaw), float(d_stance[0]),
                          float(side_sign(nominal.side) * d_stance[1]) + 0.0)  # no -0.0


@dc.dataclass(frozen=True)
class AdjustmentExtremes:
    """Largest adjustment of the taken steps in each direction of their stance-foot frame (m,
    all >= 0; 0 when no taken step moved that way) and the largest |dyaw| (rad)."""

    outward: float
    inward: float
    forward: float
    backward: float
    yaw: float


def adjustment_extremes(adjustments: list[StepAdjustment]) -> AdjustmentExtremes:
    def largest(values) -> float:
        return float(max([0.0, *values]))

    return AdjustmentExtremes(largest(a.outward for a in adjustments),
                              largest(-a.outward for a in adjustments),
                              largest(a.forward for a in adjustments),
                              largest(-a.forward for a in adjustments),
                              largest(abs(a.dyaw) for a in adjustments))


# -- support polygon ------------------------------------------------------------------------


def signed_distance(point: np.ndarray, polygon: np.ndarray) -> float:
    """Signed distance (m) of a point (2,) to a convex counter-clockwise polygon (k, 2):
    positive outside (distance to the polygon), negative inside (minus the distance to the
    nearest edge)."""
    p = np.asarray(point, dtype=float)
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    normal = np.c_[edge[:, 1], -edge[:, 0]] / length[:, None]  # outward for CCW
    s = np.einsum("ij,ij->i", p - a, normal)
    if np.all(s <= 0.0):
        return float(s.max())
    u = np.clip(np.einsum("ij,ij->i", p - a, edge) / length**2, 0.0, 1.0)
    return float(np.min(np.linalg.norm(p - (a + u[:, None] * edge), axis=1)))


def support_polygons(t: np.ndarray, contact: np.ndarray, initial_feet: np.ndarray,
                     touchdown_time: np.ndarray, touchdown_side: np.ndarray,
                     touchdown_feet: np.ndarray,
                     corners: dict[str, np.ndarray]) -> list[np.ndarray | None]:
    """Support polygon at each sample time t (N,), None with no foot in contact.

    `contact` (N, 2) are the left/right contact flags, `initial_feet` (2, 4) the
    left and right initial [x, y, z, yaw], and the touchdowns (time, side,
    [x, y, z, yaw]) say where each foot stands from then on.
    """
    polygons: list[np.ndarray | None] = []
    cache: dict = {}
    for k, tk in enumerate(t):
        key = []
        for j, side in enumerate(SIDES):
            if contact[k, j] <= 0.5:
                continue
            down = [i for i, (td, s) in enumerate(zip(touchdown_time, touchdown_side,
                                                      strict=True)) if s == side and td <= tk]
            key.append((side, down[-1] if down else -1 - j))
        key = tuple(key)
        if key not in cache:
            feet = [(side, touchdown_feet[i] if i >= 0 else initial_feet[-1 - i])
                    for side, i in key]
            cache[key] = convex_hull(np.vstack([sole_polygon(corners[s], f) for s, f in feet])) \
                if feet else None
        polygons.append(cache[key])
    return polygons


def distance_outside(points: np.ndarray, polygons: list[np.ndarray | None]) -> np.ndarray:
    """Per sample, the distance (m) of points (N, 2+) outside their polygon: 0 inside, nan
    where there is no polygon."""
    return np.array([math.nan if poly is None else max(0.0, signed_distance(p[:2], poly))
                     for p, poly in zip(points, polygons, strict=True)])


def margin_inside(points: np.ndarray, polygons: list[np.ndarray | None]) -> np.ndarray:
    """Per sample, the distance (m) of points (N, 2+) inside their polygon's edge, negative
    outside, nan where there is no polygon."""
    return np.array([math.nan if poly is None else -signed_distance(p[:2], poly)
                     for p, poly in zip(points, polygons, strict=True)])


# -- MPC update count -----------------------------------------------------------------------


def expected_updates(t_end: float, period: float) -> int:
    """Periodic updates at 0, period, 2 period, ... strictly before t_end: the ones that act
    on the simulated interval [0, t_end]."""
    return max(0, math.ceil(t_end / period - 1e-9))


def close_update_log(mpc_t: np.ndarray, stats: np.ndarray, t_end: float,
                     final: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The logged MPC records (times (K,), rows (K, S)) closed with the state at t_end.

    A logger publishes at t before the updates at t run, so a sample logged at
    t_end already holds every update before t_end. The `final` state read from
    the context after the run also holds an update at t_end when the run
    stopped on an event at t_end (a fall), one that never acted on the run:
    it is appended only when no sample was logged at t_end.
    """
    if len(mpc_t) and abs(mpc_t[-1] - t_end) < 1e-9:
        return mpc_t, stats
    return np.append(mpc_t, t_end), np.vstack([stats.reshape(-1, len(final)), final])


# -- capture margin at touchdown ------------------------------------------------------------


def capture_margins(t: np.ndarray, dcm: np.ndarray, initial_feet: np.ndarray,
                    touchdown_time: np.ndarray, touchdown_side: np.ndarray,
                    touchdown_feet: np.ndarray, corners: dict[str, np.ndarray]) -> np.ndarray:
    """Per touchdown, the DCM's margin (m) inside the double-support polygon it lands in.

    The polygon is the convex hull of both soles (the new foot at its
    touched-down pose, the other where it last touched down); the DCM is
    interpolated at the touchdown time. Positive: the DCM is inside by that
    distance (the robot could stop without another step, capture point
    theory); negative: outside by that much, so more steps are needed.
    """
    feet = dict(zip(SIDES, initial_feet, strict=True))
    margins = []
    for td, side, foot in zip(touchdown_time, touchdown_side, touchdown_feet, strict=True):
        feet[str(side)] = foot
        poly = convex_hull(np.vstack([sole_polygon(corners[s], f) for s, f in feet.items()]))
        point = np.array([np.interp(td, t, dcm[:, j]) for j in range(2)])
        margins.append(-signed_distance(point, poly))
    return np.array(margins)
