"""Reverse-time DCM integration with Heun's method (paper eqs. 7, 10, 11; note section 3).

In reverse time the VRP attracts the DCM: dxi/dtau = -b (xi - y), tau = -t,
with b = omega - omegadot/omega and xi(t_N) = xi_f. One Heun step from t_k back
to t_{k-1} = t_k - dt, with D_k = b(t_k) (the printed eq. 10 lost its dt's):

    predictor  xi~      = xi_k - dt D_k (xi_k - y_k)
    corrector  xi_{k-1} = xi_k - dt/2 [D_k (xi_k - y_k) + D_{k-1} (xi~ - y_{k-1})]

Expanded, xi_{k-1} = a_k xi_k + beta_k y_k + gamma_k y_{k-1}, which is linear in
xi_f and the VRP samples: the operators of eq. 11,

    v_xi,s = Phi_0^v xi_f + Phi_u^v v_y,s.

Samples are indexed k = 0..N on a uniform grid, with xi_N = xi_f.
"""

from __future__ import annotations

import numpy as np

from drake_dcm.validation import ConfigError, check_positive


def heun_coefficients(b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(a, beta, gamma), each of length N, for the steps k = 1..N (index k-1).

    xi_{k-1} = a[k-1] xi_k + beta[k-1] y_k + gamma[k-1] y_{k-1}.
    """
    check_positive("dt", dt, "s")
    b = np.asarray(b, dtype=float)
    if b.ndim != 1 or len(b) < 2:
        raise ConfigError(f"b has shape {b.shape}: must be 1-D with at least 2 samples")
    if not np.all(np.isfinite(b)):
        raise ConfigError("b contains NaN or inf: must be finite")
    Dk, Dkm1 = b[1:], b[:-1]
    a = 1.0 - 0.5 * dt * Dk - 0.5 * dt * Dkm1 * (1.0 - dt * Dk)
    beta = 0.5 * dt * Dk - 0.5 * dt**2 * Dkm1 * Dk
    gamma = 0.5 * dt * Dkm1
    return a, beta, gamma


def reverse_dcm_operators(b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Phi_0^v (N+1,) and Phi_u^v (N+1, N+1) of eq. 11 for samples k = 0..N.

    `b` holds b(t_k) for k = 0..N. Column j of Phi_u^v multiplies the VRP
    sample y_j; row N is xi_f itself.
    """
    a, beta, gamma = heun_coefficients(b, dt)
    n = len(a)
    Phi0 = np.zeros(n + 1)
    Phiu = np.zeros((n + 1, n + 1))
    Phi0[n] = 1.0
    for k in range(n, 0, -1):  # row k-1 from row k
        Phi0[k - 1] = a[k - 1] * Phi0[k]
        Phiu[k - 1] = a[k - 1] * Phiu[k]
        Phiu[k - 1, k] += beta[k - 1]
        Phiu[k - 1, k - 1] += gamma[k - 1]
    return Phi0, Phiu


def reverse_dcm_trajectory(
    b: np.ndarray, vrp: np.ndarray, xi_f: np.ndarray, dt: float
) -> np.ndarray:
    """The same recursion as a direct O(N) sweep, for plotting and long plans.

    `vrp` has shape (N+1,) or (N+1, d) and `xi_f` shape () or (d,); returns
    the DCM samples with the shape of `vrp`.
    """
    a, beta, gamma = heun_coefficients(b, dt)
    vrp = np.asarray(vrp, dtype=float)
    if vrp.shape[0] != len(a) + 1:
        raise ConfigError(f"vrp has {vrp.shape[0]} samples: must match b ({len(a) + 1})")
    xi = np.empty_like(vrp)
    xi[-1] = xi_f
    for k in range(len(a), 0, -1):
        xi[k - 1] = a[k - 1] * xi[k] + beta[k - 1] * vrp[k] + gamma[k - 1] * vrp[k - 1]
    return xi


def reverse_dcm_initial_value(
    b: np.ndarray, vrp: np.ndarray, xi_f: np.ndarray, dt: float
) -> np.ndarray:
    """xi_0 of the same recursion, vectorised (row 0 of eq. 11) without the O(N) sweep.

    xi_0 = (prod_k a_k) xi_N + sum_k (prod_{i<k} a_i) (beta_k y_k + gamma_k y_{k-1}).
    """
    a, beta, gamma = heun_coefficients(b, dt)
    vrp = np.asarray(vrp, dtype=float)
    if vrp.shape[0] != len(a) + 1:
        raise ConfigError(f"vrp has {vrp.shape[0]} samples: must match b ({len(a) + 1})")
    prefix = np.concatenate([[1.0], np.cumprod(a)[:-1]])
    w_next, w_prev = prefix * beta, prefix * gamma
    shape = (-1,) + (1,) * (vrp.ndim - 1)
    return (np.prod(a) * np.asarray(xi_f, dtype=float)
            + np.sum(w_next.reshape(shape) * vrp[1:], axis=0)
            + np.sum(w_prev.reshape(shape) * vrp[:-1], axis=0))
