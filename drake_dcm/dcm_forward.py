"""Forward DCM and VRP operators over a preview window (paper eqs. 8, 9; note section 4).

Per axis the state is [xi_k, xidot_k] and the input is the DCM acceleration
u_k = xiddot_k, held constant over each dt (a double integrator):

    xi_{k+1}    = xi_k + dt xidot_k + dt²/2 u_k
    xidot_{k+1} = xidot_k + dt u_k

The VRP follows from the DCM dynamics (eq. 3): y_k = xi_k - xidot_k / b_k.
For k = 1..N,

    v_xi = Phi_0^xi xi_0 + Phi_u^xi v_u     (eq. 8; v_xi interleaves [xi_k, xidot_k])
    v_y  = Phi_0^y  xi_0 + Phi_u^y  v_u     (eq. 9)

with xi_0 = [xi_0, xidot_0] the current DCM position (m) and velocity (m/s).
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_dcm.validation import ConfigError, check_positive


@dc.dataclass(frozen=True)
class ForwardOperators:
    """Positions P, velocities V and VRP Y at samples 1..N as x0-part (N, 2) and u-part (N, N)."""

    P0: np.ndarray
    Pu: np.ndarray
    V0: np.ndarray
    Vu: np.ndarray
    Y0: np.ndarray
    Yu: np.ndarray

    @property
    def num_samples(self) -> int:
        return self.Pu.shape[0]

    @property
    def Phi0_xi(self) -> np.ndarray:
        """Phi_0^xi (2N, 2) of eq. 8, rows interleaved [xi_1, xidot_1, xi_2, ...]."""
        out = np.empty((2 * self.num_samples, 2))
        out[0::2], out[1::2] = self.P0, self.V0
        return out

    @property
    def Phiu_xi(self) -> np.ndarray:
        """Phi_u^xi (2N, N) of eq. 8, rows interleaved like `Phi0_xi`."""
        out = np.empty((2 * self.num_samples, self.num_samples))
        out[0::2], out[1::2] = self.Pu, self.Vu
        return out


def forward_dcm_operators(b: np.ndarray, dt: float) -> ForwardOperators:
    """Operators of eqs. 8 and 9 for N = len(b) steps; `b[k-1]` = b(t_k), k = 1..N."""
    check_positive("dt", dt, "s")
    b = np.asarray(b, dtype=float)
    if b.ndim != 1 or len(b) < 1 or not np.all(np.isfinite(b)) or np.any(b <= 0):
        raise ConfigError("b must be a non-empty 1-D array of finite values > 0 (1/s)")
    n = len(b)
    k = np.arange(1, n + 1)
    P0 = np.stack([np.ones(n), k * dt], axis=1)
    V0 = np.stack([np.zeros(n), np.ones(n)], axis=1)
    # input j (0-based, applied over [t_j, t_{j+1}]) reaches sample k >= j+1
    lag = k[:, None] - np.arange(n)[None, :]  # k - j
    active = lag >= 1
    Pu = np.where(active, (lag - 0.5) * dt**2, 0.0)
    Vu = np.where(active, dt, 0.0)
    Y0 = P0 - V0 / b[:, None]
    Yu = Pu - Vu / b[:, None]
    return ForwardOperators(P0, Pu, V0, Vu, Y0, Yu)
