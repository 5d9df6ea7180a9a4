"""Cubic Hermite interpolation of sampled trajectories (value and first derivative)."""

from __future__ import annotations

import numpy as np


def hermite_interpolate(
    t_grid: np.ndarray, y: np.ndarray, ydot: np.ndarray, t: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray]:
    """Value and derivative at `t` of the C1 cubic through (t_grid, y, ydot).

    `y` and `ydot` have shape (K,) or (K, d). Outside the grid the end values
    are held with zero derivative. Exact for polynomials up to degree 3.
    """
    t_grid = np.asarray(t_grid, dtype=float)
    y = np.asarray(y, dtype=float)
    ydot = np.asarray(ydot, dtype=float)
    tq = np.atleast_1d(np.asarray(t, dtype=float))
    k = np.clip(np.searchsorted(t_grid, tq, side="right") - 1, 0, len(t_grid) - 2)
    h = t_grid[k + 1] - t_grid[k]
    s = np.clip((tq - t_grid[k]) / h, 0.0, 1.0)
    if y.ndim == 2:
        s, h = s[:, None], h[:, None]
    s2, s3 = s**2, s**3
    h00 = 2 * s3 - 3 * s2 + 1
    h10 = s3 - 2 * s2 + s
    h01 = -2 * s3 + 3 * s2
    h11 = s3 - s2
    value = h00 * y[k] + h10 * h * ydot[k] + h01 * y[k + 1] + h11 * h * ydot[k + 1]
    d00 = (6 * s2 - 6 * s) / h
    d10 = 3 * s2 - 4 * s + 1
    d01 = -d00
    d11 = 3 * s2 - 2 * s
    deriv = d00 * y[k] + d10 * ydot[k] + d01 * y[k + 1] + d11 * ydot[k + 1]
    outside = (tq < t_grid[0]) | (tq > t_grid[-1])
    deriv[outside] = 0.0
    return value, deriv
