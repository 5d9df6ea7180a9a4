"""CoP feasibility and swing reach of the DCM-MPC (beyond the paper's eqs. 21-23).

**The VRP in the support polygon.** The planned VRP of eq. 9 is affine in the
DCM accelerations u and the state x0; with a zero angular momentum rate it is
the CoP (section IV.C). Constraints on it make u no longer free, so the exact
elimination of `condense` alone no longer gives the optimum. Our solver keeps
the condensed variables (e = R1 u + Z p + z, in which eq. 20 is 1/2 ||e||^2
plus the condensed cost) and adds the VRP rows as cutting planes, only those
that the solutions violate (`solver._VrpCuts`). `program.add_dcm_states`
writes the same program over DCM states (xi, xidot and u per axis and
sample, eq. 8 as sparse equality rows), for the reference solvers. Every
sample is constrained: no move blocking, no subset (constraining a fixed
subset just moved the excursions to the free samples).

The rows are exact L1 penalties (`mpc.feasibility.cop_penalty` per metre of
excess per row) rather than hard: when no steps within reach can capture the
DCM with the CoP on the soles, hard rows leave only plans whose DCM diverges
exponentially over the window (costs of 1e8 and more, which the solver reports
as infeasible); the penalty then lets the plan leave the polygon by as little
as it must. When the rows can be met and the penalty exceeds their
multipliers, the optimum is that of the hard constraints (the tests check
the VRP stays inside for the pushes of the fig9 gait).

At sample k the reference CoP of eq. 19 without its offsets is a convex
combination sum_f w_kf f of the feet in support (`MpcWindow.feet_weights`: 1
for the stance foot in single support, the minimum-jerk fraction in double
support). We require d_k = vrp_k - sum_f w_kf f to lie in the sole rectangle
(shrunk by a margin) of every foot with w_kf > 0, in that foot's frame. Then
vrp_k = sum_f w_kf (f + d_k) with every f + d_k on sole f: the VRP lies on
the stance sole in single support and in the convex hull of both soles in
double support. The polygons move with the decision steps, linearly.

**Double support on placed feet: the hull.** That region is a sole-sized
rectangle about the reference CoP, so it also prescribes how fast the weight
shifts: right after a touchdown it keeps the CoP near the trailing foot. A push
toward the new stance foot then has to be caught against rows that the robot
does not have, the penalty dominates the objective, and with double-support
retiming the MPC shortens the double support only to leave those rows sooner
(the earlier the next foot lifts, the sooner the rectangle reaches the new
stance foot), lifting a foot while the DCM sits at the stance sole's edge.
With `double_support_hull`, a double-support sample whose feet are all fixed
(placed, or fixed in the window) instead gets the convex hull of their soles
(`geometry.convex_hull`, margin-shrunk, exact yaw), the real support region. Its rows do
not depend on the decision steps. Samples with a decision step in support keep
the rectangle: the hull of a moving sole would be bilinear in the step and the
CoP's split between the feet.

**Yaw: a conservative, yaw-independent inner region.** A decision step's yaw
is free within nominal +- yaw_range; its rectangle, in the frame of its
nominal yaw, is the largest centred one that lies inside the sole for every
yaw in that range: half sizes
(a', b') with a' + b' sin(D) <= a and b' + a' sin(D) <= b. Fixed feet (the
stance foot and executed steps) use their exact yaw and the full (margin-
shrunk) sole. We chose this over the exact piecewise-linear rotation because
the current stance foot, where the CoP matters most, is exact anyway, and an
exact rotated polygon would make every VRP row depend on the step's (s, c)
and so on the binaries: more rows per node and weaker relaxations, for a
region that differs only on future supports.

**Swing reach.** The step that is swinging at t0 may only land where the
swing foot can stop in the time left to its touchdown (`reachability.
swing_reach_interval`, per world axis, a box), or at the target it is already
heading to (the current adjusted step), so the program stays feasible.
"""

from __future__ import annotations

import dataclasses as dc
import functools

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from drake_dcm.geometry import convex_hull, polygon_halfplanes, sole_polygon
from drake_dcm.mpc.window import MpcWindow
from drake_dcm.reachability import swing_reach_interval
from drake_dcm.robot.config import RobotConfig
from drake_dcm.robot.plant import PlantConfig, add_robot_plant
from drake_dcm.validation import ConfigError

WEIGHT_TOL = 1e-9  # a foot with a smaller CoP weight at a sample is not in support
HULLS_KEPT = 64  # double-support hulls (feet and sole sizes) kept


@dc.dataclass(frozen=True)
class SoleRectangle:
    """Half length and half width (m) of the sole rectangle, centred on the sole frame."""

    half_length: float
    half_width: float

    @staticmethod
    def from_size(size: list[float] | tuple[float, float]) -> SoleRectangle:
        return SoleRectangle(0.5 * float(size[0]), 0.5 * float(size[1]))

    @staticmethod
    def from_corners(corners: dict[str, np.ndarray]) -> SoleRectangle:
        """The largest centred rectangle inside both feet's contact points (sole frame, m)."""
        hl = min(min(c[:, 0].max(), -c[:, 0].min()) for c in corners.values())
        hw = min(min(c[:, 1].max(), -c[:, 1].min()) for c in corners.values())
        if hl <= 0 or hw <= 0:
            raise ConfigError("robot sole contact points do not surround the sole frame: "
                              "set mpc.feasibility.sole_size")
        return SoleRectangle(float(hl), float(hw))

    def inner(self, margin: float, yaw_range: float = 0.0) -> tuple[float, float]:
        """Half sizes shrunk by `margin` and then made valid for any yaw within +-yaw_range."""
        a, b = self.half_length - margin, self.half_width - margin
        s = np.sin(min(abs(yaw_range), np.pi / 2 - 1e-6))
        den = 1.0 - s * s
        return max((a - b * s) / den, 0.0), max((b - a * s) / den, 0.0)


def default_sole() -> SoleRectangle:
    """The sole of the default robot (`models/humanoid.sdf`), read from its contact points."""
    return SoleRectangle.from_corners(
        add_robot_plant(DiagramBuilder(), RobotConfig(), PlantConfig()).robot.corners)


@dc.dataclass(frozen=True)
class VrpConstraints:
    """Rows A_y y + A_p v_f <= ub of the VRP-in-polygon constraints of one window.

    y = [y_x (N), y_y (N)] is the planned VRP at t_1..t_N (eq. 9); v_f = [x, y,
    yaw] per decision step (yaw columns zero); `sample[r]` is row r's sample and
    `normals[r]` its unit edge normal (nx, ny), so that row r of A_y is nx at
    column sample[r] and ny at N + sample[r] (N = `num_samples`).
    `penalty`: cost per metre of a row's excess (the rows are exact penalties).
    `keys[r]`: row r's sample time (in dt) and edge normal direction as one
    integer, the same for the same row in another window on the same time grid.
    """

    normals: np.ndarray
    A_p: np.ndarray
    ub: np.ndarray
    sample: np.ndarray
    num_samples: int
    penalty: float = 1e3
    keys: np.ndarray | None = None

    @functools.cached_property
    def A_y(self) -> np.ndarray:
        """(R, 2N): the rows in y (built when asked for)."""
        R, N = self.num_rows, self.num_samples
        A_y = np.zeros((R, 2 * N))
        A_y[np.arange(R), self.sample] = self.normals[:, 0]
        A_y[np.arange(R), N + self.sample] = self.normals[:, 1]
        return A_y

    @property
    def num_rows(self) -> int:
        return len(self.ub)

    def residual(self, v_f: np.ndarray, vrp: np.ndarray) -> np.ndarray:
        """A_y y + A_p v_f - ub per row for the VRP `vrp` (N, 2) (> 0 is a violation, m)."""
        y = np.asarray(vrp, dtype=float).T.reshape(-1)
        return self.A_y @ y + self.A_p @ np.asarray(v_f, dtype=float) - self.ub


def sole_corners(foot: np.ndarray, half_length: float, half_width: float) -> np.ndarray:
    """World corners (4, 2) of the rectangle of half sizes (m) on `foot` [x, y, yaw]."""
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * [half_length, half_width]
    return sole_polygon(local, foot)


@functools.lru_cache(maxsize=HULLS_KEPT)
def _hull_halfplanes(feet: bytes, half_length: float, half_width: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Outward normals (k, 2) and offsets (k,) (m) of the convex hull of the rectangles of half
    sizes (m) on the feet (float64 bytes of rows [x, y, yaw]), read-only and kept: the placed
    feet of a double support are those of every timing candidate and of the next updates."""
    corners = np.vstack([sole_corners(f, half_length, half_width)
                         for f in np.frombuffer(feet).reshape(-1, 3)])
    normals, offsets = polygon_halfplanes(convex_hull(corners))
    normals.flags.writeable = offsets.flags.writeable = False
    return normals, offsets


def vrp_constraints(window: MpcWindow, sole: SoleRectangle, margin: float,
                    yaw_range: float, penalty: float = 1e3,
                    double_support_hull: bool = False,
                    step_margin: float | None = None) -> VrpConstraints:
    """The polygon rows of the module docstring for one window; with `double_support_hull`,
    a double-support sample whose feet are all fixed gets the hull of their soles.
    `step_margin` (m): the decision steps' margin (None: `margin`)."""
    N, m = window.num_samples, window.num_steps
    dec = list(window.decision_cols)
    fixed = [f for f in range(len(window.feet)) if f not in dec]
    wts = window.feet_weights
    support_fixed = wts[:, fixed] @ window.feet[fixed, :2]  # (N, 2)
    W_dec = wts[:, dec]  # (N, m)
    # every (sample, edge normal, bound) of the feet in support, in blocks of samples with one
    # normal (the hulls' first, then the soles'); equal normals keep the tightest
    ks_all, n_all, h_hulls, h_soles = [], [], [], []
    support = wts > WEIGHT_TOL
    hull = np.zeros(N, dtype=bool)
    if double_support_hull:
        hull = (support.sum(axis=1) > 1) & ~support[:, dec].any(axis=1)
        a, b = sole.inner(margin)
        groups: dict[tuple[int, ...], list[int]] = {}
        for k in hull.nonzero()[0]:
            groups.setdefault(tuple(support[k].nonzero()[0]), []).append(int(k))
        for feet, ks_list in groups.items():
            ks = np.array(ks_list)
            n, h = _hull_halfplanes(window.feet[list(feet)].tobytes(), a, b)
            ks_all += [ks] * len(h)
            n_all.extend(n)
            # rows are stored relative to the fixed feet's weighted centre (see ub below)
            h_hulls.extend(h[:, None] - n[:, :1] * support_fixed[ks, 0]
                           - n[:, 1:] * support_fixed[ks, 1])
    in_support = support & ~hull[:, None]
    inner_fixed = sole.inner(margin)
    inner_dec = sole.inner(margin if step_margin is None else step_margin, yaw_range)
    for f in in_support.any(axis=0).nonzero()[0]:
        yaw = float(window.feet[f, 2])
        a, b = inner_dec if f in dec else inner_fixed
        c, s = np.cos(yaw), np.sin(yaw)
        ks_all += [in_support[:, f].nonzero()[0]] * 4
        n_all += [(c, s), (-c, -s), (-s, c), (s, -c)]
        h_soles += [a, a, b, b]
    if not ks_all:
        return VrpConstraints(np.zeros((0, 2)), np.zeros((0, 3 * m)), np.zeros(0),
                              np.zeros(0, int), N, penalty)
    counts = [len(ks) for ks in ks_all]
    k = np.concatenate(ks_all)
    h = np.concatenate([*h_hulls, np.repeat(np.array(h_soles, dtype=float),
                                            counts[len(h_hulls):])])
    normals = np.repeat(np.array(n_all, dtype=float), counts, axis=0)
    order = np.lexsort((h, np.round(normals[:, 1], 12), np.round(normals[:, 0], 12), k))
    k, normals, h = k[order], normals[order], h[order]
    nx, ny = normals[:, 0], normals[:, 1]
    first = np.ones(len(k), dtype=bool)  # the tightest of each (sample, normal) comes first
    first[1:] = ((k[1:] != k[:-1]) | (np.abs(nx[1:] - nx[:-1]) > 1e-12)
                 | (np.abs(ny[1:] - ny[:-1]) > 1e-12))
    k, normals, h = k[first], normals[first], h[first]
    nx, ny = normals[:, 0], normals[:, 1]
    A_p = np.zeros((len(k), 3 * m))
    A_p[:, 0::3] = -nx[:, None] * W_dec[k]
    A_p[:, 1::3] = -ny[:, None] * W_dec[k]
    ub = h + nx * support_fixed[k, 0] + ny * support_fixed[k, 1]
    tick = np.round(window.t / window.dt).astype(np.int64)[k]
    angle = np.round(np.arctan2(ny, nx) * 1e5).astype(np.int64) + 400_000
    return VrpConstraints(normals, A_p, ub, k, N, penalty, tick * 1_000_000 + angle)


def swing_box(window: MpcWindow, foot: np.ndarray | None, max_acc: float,
              time_left: float | None = None) -> np.ndarray | None:
    """World box (2, 2) [[x_lo, y_lo], [x_hi, y_hi]] for the first decision step, or None.

    None unless that step is swinging at t0 and the swing foot's state `foot`
    (2, 2) (rows x, y; columns position m, velocity m/s) is known. `time_left`
    (s) overrides the window's time to touchdown (e.g. a candidate timing).
    """
    T = window.swing_time_left if time_left is None else time_left
    if T is None or foot is None or not window.num_steps:
        return None
    foot = np.asarray(foot, dtype=float).reshape(2, 2)
    box = np.array([swing_reach_interval(foot[a, 0], foot[a, 1], T, max_acc)
                    for a in (0, 1)]).T
    target = window.current[0, :2]  # the target it is already heading to stays allowed
    return np.vstack([np.minimum(box[0], target), np.maximum(box[1], target)])
