"""Angular momentum (CMP) strategy as pure math: where the CoP would have to leave the support.

The tracker's desired linear momentum rate ldot_d fixes the contact force F = ldot_d + m g e_z
and, with no angular momentum rate about the CoM, the CoP: the point p0 where the line through
the CoM along F meets the ground (the centroidal moment pivot, CMP). When p0 lies off the
support polygon, the contact force can still be F with its CoP p on the polygon, if the robot
takes the angular momentum rate

    kdot = (p - p0) x F   (about the CoM, world frame; p, p0 at the ground's height),

i.e. the CMP stays at p0 while the CoP stays on the soles (the hip strategy: the upper body and
the limbs spin up instead of the linear momentum failing). `cmp_momentum_rate` returns that rate
for the polygon point p closest to p0, with |p - p0| capped, where no step can catch the CMP, and
until the angular momentum or the torso's tilt it builds reaches a bound; afterwards the angular
momentum is damped back only as fast as the CoP can stay on the polygon.

World frame, SI units.
"""

from __future__ import annotations

import numpy as np

from drake_dcm.geometry import convex_hull, polygon_halfplanes


def closest_in_polygon(p: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The point of the convex polygon A x <= b (unit rows, non-empty) closest to p (2,).

    The closest point is p itself, or its projection onto one edge line, or a vertex where two
    edge lines meet; the nearest of those candidates that lies in the polygon.
    """
    tol = 1e-12
    if (A @ p <= b + tol).all():
        return p.copy()
    candidates = [p - (A[i] @ p - b[i]) * A[i] for i in range(len(A))]
    for i in range(len(A)):
        for j in range(i + 1, len(A)):
            M = np.array([A[i], A[j]])
            if abs(np.linalg.det(M)) > 1e-12:
                candidates.append(np.linalg.solve(M, [b[i], b[j]]))
    inside = [c for c in candidates if (A @ c <= b + 1e-9).all()]
    return min(inside, key=lambda c: float((c - p) @ (c - p)))


def zero_moment_point(com: np.ndarray, force: np.ndarray, ground_z: float) -> np.ndarray:
    """(2,) where the line through `com` along the contact force `force` (F_z > 0) meets the
    plane z = ground_z: the CoP (and CMP) of that force with no angular momentum rate."""
    return com[:2] - (com[2] - ground_z) * force[:2] / force[2]


def cop_offset_rate(offset: np.ndarray, fz: float) -> np.ndarray:
    """(p - p0) x F, x and y (N m): the angular momentum rate of CoP offset `offset` (2,) (m)
    from the CMP under a contact force of vertical component `fz` (N)."""
    return fz * np.array([offset[1], -offset[0]])


def cmp_momentum_rate(com: np.ndarray, ldot_d: np.ndarray, mass: float, gravity: float,
                      support: np.ndarray, k: np.ndarray, damping: float, max_offset: float,
                      max_momentum: float, lean: np.ndarray, max_lean: float,
                      outward: np.ndarray | None) -> tuple[np.ndarray, bool]:
    """Horizontal angular momentum rate (2,) (N m, x and y about the CoM) for the desired linear
    momentum rate `ldot_d` (N), and whether the support polygon of the `support` points (n, 3)
    (m) bounds it.

    With the CMP p0 of `ldot_d` on the polygon, the rate is -`damping` k (k (3,) the robot's
    angular momentum about the CoM, N m s), as without the strategy, unless the CoP it implies
    leaves the polygon: then it is the rate of the polygon point closest to that CoP (the
    angular momentum is brought back only as fast as the sole allows). With p0 off the polygon,
    the CoP is the polygon point p closest to p0, moved back towards p0 so that |p - p0| <=
    `max_offset` (m), and the rate is scaled by 1 - (k . u) / `max_momentum` (at most 1), u its
    unit direction; once k . u reaches `max_momentum` (N m s), or the torso's tilt `lean` (3,)
    (rad, rotation vector from its reference) along u reaches `max_lean` (rad), the strategy is
    spent and the rate is the damping again, unbounded by the polygon (the linear momentum
    gives way). In single support it builds angular momentum only where no step can catch the
    CMP: when p0 - p points within 60 deg of `outward` (2,), the unit vector away from the
    swinging foot (`outward` None: in any direction, for double support).
    """
    force = ldot_d + np.array([0.0, 0.0, mass * gravity])
    damped = -damping * k[:2]
    if force[2] <= 0.0:
        return damped, False
    p0 = zero_moment_point(com, force, float(np.mean(support[:, 2])))
    A, b = polygon_halfplanes(convex_hull(support))
    p = closest_in_polygon(p0, A, b)
    offset = p - p0
    size = float(np.hypot(*offset))
    if size <= 1e-9:  # the CMP is on the polygon: damping, within what the sole allows
        cop = p0 + np.array([-damped[1], damped[0]]) / force[2]
        on = closest_in_polygon(cop, A, b)
        if float(np.hypot(*(on - cop))) <= 1e-9:
            return damped, False
        return cop_offset_rate(on - p0, force[2]), True
    if outward is not None and float(offset @ outward) > -0.5 * size:  # a step can catch it
        return damped, False
    offset *= min(1.0, max_offset / size)
    rate = cop_offset_rate(offset, force[2])
    u = rate / float(np.hypot(*rate))
    scale = 1.0 - float(k[:2] @ u) / max_momentum
    if scale <= 0.0 or float(lean[:2] @ u) >= max_lean:  # spent: as without the strategy
        return damped, False
    return rate * min(1.0, scale), True
