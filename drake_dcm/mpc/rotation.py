"""Piecewise-linear sin/cos of a step's yaw (paper eqs. 22-23; note section 8).

Over [lo, hi] with L equal segments and breakpoints phi_0 < ... < phi_L, the
approximation interpolates sin and cos at the breakpoints; on segment l,
s = g_l theta + h_l (and likewise c). One binary per segment selects it; the
paper's S and C matrices pick the same segment (both require
phi_l <= theta <= phi_{l+1}), so one set of binaries serves both.

The chord of a function with |f''| <= 1 over a segment of width w is within
w²/8 of it, the error bound tested for sin and cos.
"""

from __future__ import annotations

import dataclasses as dc
import functools

import numpy as np

from drake_dcm.validation import ConfigError


@dc.dataclass(frozen=True)
class PiecewiseSinCos:
    """Breakpoints (rad) and per-segment slope/intercept of sin and cos."""

    breakpoints: np.ndarray

    @staticmethod
    def uniform(lo: float, hi: float, num_segments: int) -> PiecewiseSinCos:
        """L = `num_segments` equal segments over [lo, hi] (rad) (kept: the windows of one
        update and of the next ones share their yaw ranges)."""
        if not hi > lo or num_segments < 1:
            raise ConfigError(f"yaw interval [{lo}, {hi}] with {num_segments} segments: "
                              "must have hi > lo and at least one segment")
        if lo == 0.0 or hi == 0.0:  # (the cache would not tell -0.0 from 0.0)
            return PiecewiseSinCos(np.linspace(lo, hi, num_segments + 1))
        return _uniform(float(lo), float(hi), int(num_segments))

    @property
    def num_segments(self) -> int:
        return len(self.breakpoints) - 1

    @functools.cached_property
    def sin_values(self) -> np.ndarray:
        """sin at the breakpoints (read-only, computed once)."""
        out = np.sin(self.breakpoints)
        out.flags.writeable = False
        return out

    @functools.cached_property
    def cos_values(self) -> np.ndarray:
        """cos at the breakpoints (read-only, computed once)."""
        out = np.cos(self.breakpoints)
        out.flags.writeable = False
        return out

    def slopes_intercepts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(g_sin, h_sin, g_cos, h_cos), each (L,): on segment l, s = g_sin[l] theta + h_sin[l]."""
        phi = self.breakpoints
        dphi = np.diff(phi)
        g_s = np.diff(np.sin(phi)) / dphi
        g_c = np.diff(np.cos(phi)) / dphi
        return g_s, np.sin(phi[:-1]) - g_s * phi[:-1], g_c, np.cos(phi[:-1]) - g_c * phi[:-1]

    def segment(self, theta: float) -> int:
        """Index of the segment that contains theta (clamped to the ends)."""
        idx = int(np.searchsorted(self.breakpoints, theta, side="right")) - 1
        return min(max(idx, 0), self.num_segments - 1)

    def evaluate(self, theta: float) -> tuple[float, float]:
        """(s, c): the piecewise-linear sin and cos at theta."""
        return (float(np.interp(theta, self.breakpoints, self.sin_values)),
                float(np.interp(theta, self.breakpoints, self.cos_values)))

    @property
    def error_bound(self) -> float:
        """max |chord - f| for f = sin or cos: w²/8 with w the widest segment."""
        return float(np.max(np.diff(self.breakpoints)) ** 2 / 8.0)


@functools.lru_cache(maxsize=256)
def _uniform(lo: float, hi: float, num_segments: int) -> PiecewiseSinCos:
    """`PiecewiseSinCos.uniform` of nonzero ends, read-only and kept."""
    breakpoints = np.linspace(lo, hi, num_segments + 1)
    breakpoints.flags.writeable = False
    return PiecewiseSinCos(breakpoints)
