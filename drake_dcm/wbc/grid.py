"""Rows of quantities tabulated on a regular time grid (the control ticks)."""

from __future__ import annotations


def grid_row(t0: float, dt: float, n: int, t: float) -> int | None:
    """The row k of time t on the grid t0 + k dt (k < n), or None off or outside the grid."""
    k = round((t - t0) / dt)
    if 0 <= k < n and abs(t0 + k * dt - t) < 1e-9:
        return k
    return None
