"""Rows of quantities tabulated on a regular time grid (the control ticks)."""

from __future__ import annotations

import numpy as np


def grid_row(t0: float, dt: float, n: int, t: float) -> int | None:
    """The row k of time t on the grid t0 + k dt (k < n), or None off or outside the grid."""
    k = round((t - t0) / dt)
    if 0 <= k < n and abs(t0 + k * dt - t) < 1e-9:
        return k
    return None


def grid_times(t: float, dt: float, n: int) -> np.ndarray:
    """n times (s) every dt from t. When t is a multiple of dt (within 1e-9 s) they are the
    multiples k dt themselves, so a tick's samples do not depend on where a table starts
    (contexts that share a tabulated object get the same numbers)."""
    k = round(t / dt)
    if abs(k * dt - t) < 1e-9:
        return (k + np.arange(n)) * dt
    return t + dt * np.arange(n)
