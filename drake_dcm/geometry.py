"""Planar geometry of feet and headings, the two feet, convex polygons, the minimum-jerk
quintic, and gravity.

Frames and units: world frame, x forward, y left, z up; metres, radians,
seconds. A yaw is a rotation about +z.
"""

from __future__ import annotations

import dataclasses as dc
import math
from collections.abc import Iterable

import numpy as np

from drake_dcm.validation import Choice

# -- the two feet ---------------------------------------------------------------------------


class Side(Choice):
    """A foot. Its value is the string the configs, logs and outputs use."""

    LEFT = "left"
    RIGHT = "right"


#: both feet, in the order every per-foot array uses (left, then right)
SIDES = (Side.LEFT, Side.RIGHT)


def other_side(side: str) -> Side:
    """The opposite foot."""
    return Side.RIGHT if side == Side.LEFT else Side.LEFT


def side_sign(side: str) -> float:
    """+1 for the left foot, -1 for the right (lateral direction from the body centre)."""
    return 1.0 if side == Side.LEFT else -1.0


# -- rotations about z and yaws -------------------------------------------------------------


def rot2(yaw: float) -> np.ndarray:
    """2x2 rotation matrix of `yaw` (rad) in the x-y plane."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def rot_z(yaw: float) -> np.ndarray:
    """3x3 rotation matrix about +z by `yaw` (rad)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def wrap_angle(a: float) -> float:
    """`a` (rad) wrapped to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def yaw_of(R: np.ndarray) -> float:
    """Yaw (rad) of a rotation matrix (3x3 or 2x2): the heading of its x axis in the x-y
    plane, in (-pi, pi]."""
    return math.atan2(R[1, 0], R[0, 0])


def mean_yaw(yaws: Iterable[float]) -> float:
    """Circular mean (rad, in (-pi, pi]) of yaws: the heading of the sum of their unit
    vectors (undefined, 0, for opposite yaws)."""
    yaws = list(yaws)
    return math.atan2(math.fsum(map(math.sin, yaws)), math.fsum(map(math.cos, yaws)))


# -- the minimum-jerk quintic ---------------------------------------------------------------

_POWERS = np.arange(6.0)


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
        p, v, a = self.evaluate(np.array([t]))[:, 0]
        return p, v, a

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """Rows p, v, a at the times t (K,): (3, K, k), held at the end values, at rest,
        outside the interval."""
        powers = np.ones((len(t), 6))
        powers[:, 1:] = np.minimum(np.maximum(t - self.t0, 0.0), self.T)[:, None]
        np.cumprod(powers, axis=1, out=powers)  # 1, s, ..., s^5
        basis = np.zeros((3, len(t), 6))
        basis[0] = powers
        basis[1, :, 1:] = powers[:, :5] * _POWERS[1:]
        basis[2, :, 2:] = powers[:, :4] * (_POWERS[2:] * _POWERS[1:5])
        basis[1:, (t < self.t0) | (t > self.t0 + self.T)] = 0.0
        return basis @ self.coeffs


def _columns(*cols: np.ndarray) -> np.ndarray:
    """The arrays (of one shape) stacked along a new last axis (`np.stack(cols, axis=-1)`)."""
    out = np.empty((*np.shape(cols[0]), len(cols)))
    for i, col in enumerate(cols):
        out[..., i] = col
    return out


#: the coefficients of s^3, s^4 and s^5 in the columns of `min_jerk_basis` (derivative 0)
_MIN_JERK_S3 = np.array([-10.0, -6.0, 10.0, -4.0])
_MIN_JERK_S4 = np.array([15.0, 8.0, -15.0, 7.0])
_MIN_JERK_S5 = np.array([-6.0, -3.0, 6.0, -3.0])


def min_jerk_basis(s: np.ndarray, duration: float | np.ndarray, derivative: int = 0) -> np.ndarray:
    """The quintic of `Quintic.fit` with zero end accelerations, as a linear map of its end
    values: shape (len(s), 4), columns multiplying (p0, p0dot, pf, pfdot).

    `s` in [0, 1] is normalised time over a segment of `duration` seconds (a scalar, or one
    per entry of `s`). `derivative` (0, 1, 2) differentiates with respect to time. The
    columns are the quintic Hermite basis (`10 s^3 - 15 s^4 + 6 s^5` moves p0 to pf).
    """
    s = np.asarray(s, dtype=float)
    T = np.asarray(duration, dtype=float)
    if derivative == 0:
        # all four columns at once, term by term in the order of the polynomials:
        # h0 = 1 - 10 s^3 + 15 s^4 - 6 s^5, h1 = s - 6 s^3 + 8 s^4 - 3 s^5,
        # h2 = 10 s^3 - 15 s^4 + 6 s^5, h3 = -4 s^3 + 7 s^4 - 3 s^5; columns (h0, T h1, h2, T h3)
        basis = (s**3)[..., None] * _MIN_JERK_S3
        basis[..., 0] += 1.0
        basis[..., 1] += s
        basis += (s**4)[..., None] * _MIN_JERK_S4
        basis += (s**5)[..., None] * _MIN_JERK_S5
        basis[..., 1::2] *= T[..., None]
        return basis
    if derivative == 1:
        d0 = (-30 * s**2 + 60 * s**3 - 30 * s**4) / T
        d1 = 1 - 18 * s**2 + 32 * s**3 - 15 * s**4
        d3 = -12 * s**2 + 28 * s**3 - 15 * s**4
        return _columns(d0, d1, -d0, d3)
    if derivative == 2:
        a0 = (-60 * s + 180 * s**2 - 120 * s**3) / T**2
        a1 = (-36 * s + 96 * s**2 - 60 * s**3) / T
        a3 = (-24 * s + 84 * s**2 - 60 * s**3) / T
        return _columns(a0, a1, -a0, a3)
    raise ValueError(f"derivative = {derivative}: must be 0, 1 or 2")


def min_jerk_inverse(y: float) -> float:
    """The s in [0, 1] with 10 s^3 - 15 s^4 + 6 s^5 = y (clamped to [0, 1]), by bisection:
    when a rest-to-rest quintic has covered the fraction y of its way."""
    lo, hi = 0.0, 1.0
    if y <= 0.0 or y >= 1.0:
        return lo if y <= 0.0 else hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mid**3 * (10.0 - 15.0 * mid + 6.0 * mid * mid) < y else (lo, mid)
    return 0.5 * (lo + hi)


# -- convex polygons ------------------------------------------------------------------------


def sole_polygon(corners: np.ndarray, foot: np.ndarray) -> np.ndarray:
    """World corners (k, 2) of a sole with corners (k, 2+) in its own frame at foot =
    [x, y, yaw] (or [x, y, z, yaw])."""
    foot = np.asarray(foot, dtype=float)
    return foot[:2] + np.asarray(corners)[:, :2] @ rot2(foot[-1]).T


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (k, 2) of the x, y of `points` (n, 2+) (Andrew's monotone
    chain), coordinates rounded to 1e-12 m; collinear points are left out."""
    p = np.unique(np.round(np.asarray(points, dtype=float)[:, :2], 12), axis=0)  # x, then y
    if len(p) < 3:
        return p

    def chain(pts: np.ndarray) -> list[np.ndarray]:  # one half, without its last point
        out: list[np.ndarray] = []
        for q in pts:
            while len(out) >= 2:
                (ux, uy), (vx, vy) = out[-1] - out[-2], q - out[-2]
                if ux * vy - uy * vx > 1e-15:  # a left turn: keep
                    break
                out.pop()
            out.append(q)
        return out[:-1]

    return np.array(chain(p) + chain(p[::-1]))


def polygon_halfplanes(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals (k, 2) and offsets (k,) of the counter-clockwise convex polygon
    `vertices` (k, 2): the polygon is {x : normals @ x <= offsets}."""
    d = np.roll(vertices, -1, axis=0) - vertices
    normals = np.c_[d[:, 1], -d[:, 0]] / np.linalg.norm(d, axis=1)[:, None]
    return normals, np.einsum("ij,ij->i", normals, vertices)


# -- gravity --------------------------------------------------------------------------------

#: m/s^2, along -z: the planners' gravity when no plant is at hand (Drake's default field)
GRAVITY = 9.81


def plant_gravity(plant) -> float:
    """The magnitude (m/s^2) of a `MultibodyPlant`'s uniform gravity, which points along -z."""
    return float(-plant.gravity_field().gravity_vector()[2])
