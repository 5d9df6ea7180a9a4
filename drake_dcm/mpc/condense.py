"""Exact elimination of the DCM accelerations from the MPC cost (eq. 20).

The DCM accelerations carry no constraints, so for fixed steps they solve a
linear least-squares problem. Per axis a in (x, y), eq. 20 reads

    1/2 || J u_a + K p_a + k_a ||²  +  1/2 T ||p_a - p̄_a||²      (+ 1/2 V ||θ - θ̄||²)

with the rows of [J | K | k_a] (N samples, m decision steps):

    sqrt(F)     (xi_N - xi_f)                 final DCM position   (eq. 8, S_f)
    sqrt(F)/b_N (xidot_N - xidot_f)           final DCM velocity   (eq. 8, S_f)
    sqrt(R)     u                             DCM accelerations
    sqrt(Q)     (y - M (P_fixed + F_dec p))   VRP of eq. 9 vs eq. 19
    sqrt(D)     xidot                         DCM velocity damping

One Householder QR of the augmented matrix [J | K | k_x | k_y] gives, without
ever forming the normal equations (whose condition number reaches 1e10 with
F = 1e7), the Schur complement in the steps: with R_aug = [[R1, Z, z],
[0, R22, r], [0, 0, rho]], the minimum over u_a is 1/2 ||R22 p_a + r_a||² + c_a,
and u_a = -R1^{-1} (Z p_a + z_a).

J depends only on b, dt and the weights, not on the steps or the timing, so
`condense_reusing` keeps the QR of J itself, J = Q [R1; 0], and reduces the
QR of the augmented matrix to Q' [K | k] (whose first N rows are [Z | z])
and the QR of its remaining rows (R22, r, rho): the same Householder
factorisation in exact arithmetic, for the timing candidates of one update,
which share b.
"""

from __future__ import annotations

import dataclasses as dc
import functools
import math

import numpy as np
from scipy.linalg import qr, solve_triangular
from scipy.linalg.lapack import dormqr

from drake_dcm.dcm_forward import ForwardOperators, forward_dcm_operators
from drake_dcm.mpc.config import MpcWeights
from drake_dcm.mpc.window import MpcWindow

FACTORS_KEPT = 64  # factors of J kept (one per window length and omega; ~0.6 MB at N = 100)


@dc.dataclass(frozen=True)
class LeastSquaresBlocks:
    """Rows of eq. 20 per axis: residual = J u_a + K p_a + k[:, a], with Kk = [K | k]
    (column-major, LAPACK's layout)."""

    J: np.ndarray
    Kk: np.ndarray
    ops: ForwardOperators

    @property
    def K(self) -> np.ndarray:
        return self.Kk[:, :-2]

    @property
    def k(self) -> np.ndarray:
        return self.Kk[:, -2:]


@functools.lru_cache(maxsize=64)
def _forward_operators(b: bytes, dt: float) -> ForwardOperators:
    """`forward_dcm_operators` of b (float64 bytes), read-only and kept: the windows of one
    timing search (and of successive updates) mostly share b (a constant omega)."""
    ops = forward_dcm_operators(np.frombuffer(b), dt)
    for field in dc.fields(ops):
        getattr(ops, field.name).flags.writeable = False
    return ops


@functools.lru_cache(maxsize=16)
def _identity(m: int) -> np.ndarray:
    """The identity (m, m), read-only."""
    eye = np.eye(m)
    eye.flags.writeable = False
    return eye


def _acceleration_rows(ops: ForwardOperators, b_N: float, weights: MpcWeights) -> np.ndarray:
    """J of the module docstring: the rows of eq. 20 in the DCM accelerations."""
    sF, sR, sQ, sD = (np.sqrt(getattr(weights, w)) for w in ("F", "R", "Q", "D"))
    return np.vstack([
        sF * ops.Pu[-1:],
        (sF / b_N) * ops.Vu[-1:],
        sR * np.eye(ops.Pu.shape[0]),
        sQ * ops.Yu,
        sD * ops.Vu,
    ])


class AccelerationFactor:
    """J of `_acceleration_rows` from the forward operators `ops`, its QR J = Q [R1; 0]
    (Householder vectors and their factors, LAPACK's dgeqrf), and what the VRP rows derive
    from it once: `vrp_gain` G = Yu R1^-1 (N, N), the VRP's rate in e = R1 u
    (`solver._VrpCuts`), and its Gram matrix G G'. Read-only, shared by the windows of one b."""

    def __init__(self, ops: ForwardOperators, J: np.ndarray) -> None:
        (self.house, self.tau), _ = qr(J, mode="raw")
        self.R1 = np.triu(self.house[:J.shape[1]])
        self.J, self.ops = J, ops
        self._gain: np.ndarray | None = None
        self._gram: np.ndarray | None = None
        for a in (self.house, self.tau, self.R1, self.J):
            a.flags.writeable = False

    @property
    def vrp_gain(self) -> np.ndarray:
        if self._gain is None:
            self._gain = vrp_gain(self.R1, self.ops)
            self._gain.flags.writeable = False
        return self._gain

    @property
    def vrp_gram(self) -> np.ndarray:
        if self._gram is None:
            self._gram = self.vrp_gain @ self.vrp_gain.T
            self._gram.flags.writeable = False
        return self._gram


def vrp_gain(R1: np.ndarray, ops: ForwardOperators) -> np.ndarray:
    """G = Yu R1^-1 (N, N): the planned VRP of eq. 9 is Y0 x0 + G (e - Z p - z)."""
    return solve_triangular(R1, ops.Yu.T, trans="T", check_finite=False).T


@functools.lru_cache(maxsize=FACTORS_KEPT)
def _acceleration_factor(b: bytes, dt: float, weights: tuple[float, ...]) -> AccelerationFactor:
    """The `AccelerationFactor` of b (float64 bytes), dt and the weights (F, R, Q, D), kept."""
    ops = _forward_operators(b, dt)
    w = MpcWeights(**dict(zip(("F", "R", "Q", "D"), weights, strict=True)))
    return AccelerationFactor(ops, _acceleration_rows(ops, float(np.frombuffer(b)[-1]), w))


def least_squares_blocks(window: MpcWindow, weights: MpcWeights,
                         factor: AccelerationFactor | None = None) -> LeastSquaresBlocks:
    """Assemble [J | K | k] of the module docstring from eqs. 8, 9 and 19 (`factor`: the
    window's, with J and the operators, if known)."""
    if factor is None:
        ops = _forward_operators(np.asarray(window.b, dtype=float).tobytes(), float(window.dt))
    else:
        ops = factor.ops
    N, m = window.num_samples, window.num_steps
    sF, sQ, sD = math.sqrt(weights.F), math.sqrt(weights.Q), math.sqrt(weights.D)
    bN = window.b[-1]
    x0 = window.x0.T  # (2 state, 2 axes)
    J = _acceleration_rows(ops, bN, weights) if factor is None else factor.J
    Kk = np.zeros((3 * N + 2, m + 2), order="F")
    Kk[N + 2:2 * N + 2, :m] = -sQ * (window.M @ window.F_dec)
    Kk[0, m:] = sF * (ops.P0[-1:] @ x0 - window.xi_f)
    Kk[1, m:] = (sF / bN) * (ops.V0[-1:] @ x0 - window.xi_dot_f)
    Kk[N + 2:2 * N + 2, m:] = sQ * (ops.Y0 @ x0 - window.M @ window.P_fixed)
    Kk[2 * N + 2:, m:] = sD * (ops.V0 @ x0)
    return LeastSquaresBlocks(J, Kk, ops)


@dc.dataclass(frozen=True)
class CondensedCost:
    """Eq. 20 minimised over the DCM accelerations: a quadratic in the steps only.

    Over v_f = [x_1, y_1, theta_1, ..., x_m, y_m, theta_m] the cost is
    1/2 v_fᵀ H v_f + gᵀ v_f + c. `accelerations` recovers the eliminated u.
    """

    H: np.ndarray
    g: np.ndarray
    c: float
    R1: np.ndarray
    Z: np.ndarray
    z: np.ndarray
    blocks: LeastSquaresBlocks
    factor: AccelerationFactor | None = None  # the shared QR of J (`condense_reusing`)

    def cost(self, v_f: np.ndarray) -> float:
        v_f = np.asarray(v_f, dtype=float)
        return float(0.5 * v_f @ self.H @ v_f + self.g @ v_f + self.c)

    def accelerations(self, steps_xy: np.ndarray) -> np.ndarray:
        """Optimal DCM accelerations (N, 2) in x and y for decision-step positions (m, 2)."""
        p = np.asarray(steps_xy, dtype=float).reshape(-1, 2)
        rhs = self.z + (self.Z @ p if p.size else 0.0)
        return -np.linalg.solve(self.R1, rhs)


def condense(window: MpcWindow, weights: MpcWeights) -> CondensedCost:
    """Schur complement of eq. 20 in the steps, by QR (see the module docstring)."""
    blocks = least_squares_blocks(window, weights)
    N = window.num_samples
    R_aug = np.linalg.qr(np.hstack([blocks.J, blocks.Kk]), mode="r")
    return _condensed(window, weights, blocks, R_aug[:N, :N], R_aug[:N, N:], R_aug[N:, N:])


def condense_reusing(window: MpcWindow, weights: MpcWeights) -> CondensedCost:
    """`condense` with the QR of J kept across windows of the same b (module docstring):
    equal up to rounding."""
    N = window.num_samples
    factor = _acceleration_factor(np.asarray(window.b, dtype=float).tobytes(), float(window.dt),
                                  (float(weights.F), float(weights.R), float(weights.Q),
                                   float(weights.D)))
    blocks = least_squares_blocks(window, weights, factor)
    W, _, info = dormqr("L", "T", factor.house, factor.tau, blocks.Kk,
                        lwork=max(1, 64 * (window.num_steps + 2)))
    if info != 0:
        raise np.linalg.LinAlgError(f"dormqr: info {info}")
    return _condensed(window, weights, blocks, factor.R1, W[:N],
                      np.linalg.qr(W[N:], mode="r"), factor)


def _condensed(window: MpcWindow, weights: MpcWeights, blocks: LeastSquaresBlocks,
               R1: np.ndarray, Zz: np.ndarray, R_low: np.ndarray,
               factor: AccelerationFactor | None = None) -> CondensedCost:
    """The cost from the QR [[R1, Zz], [0, R_low]] of [J | K | k] (R_low: the triangle of
    the steps' and the constants' columns, [[R22, r], [0, rho]])."""
    m = window.num_steps
    Z, z = Zz[:, :m], Zz[:, m:]
    R22, r, rho = R_low[:m, :m], R_low[:m, m:], R_low[m:m + 2, m:]
    H_axis = R22.T @ R22
    g_axis = R22.T @ r  # (m, 2)
    c = 0.5 * float((r**2).sum() + (rho**2).sum())  # (rho: upper triangular, as R_low)

    T, V = weights.T, weights.V
    H = np.zeros((3 * m, 3 * m))
    H_T = H_axis + T * _identity(m)
    for a in (0, 1):  # (every third row and column: axis a of each step)
        H[a::3, a::3] = H_T
    np.fill_diagonal(H[2::3, 2::3], V)
    g = np.empty((m, 3))  # (step, [x, y, theta])
    g[:, :2] = g_axis - T * window.nominal[:, :2]
    g[:, 2] = -V * window.nominal[:, 2]
    g = g.reshape(-1)
    c += 0.5 * T * float((window.nominal[:, :2] ** 2).sum()) + 0.5 * V * float(
        (window.nominal[:, 2] ** 2).sum())
    return CondensedCost(H, g, c, R1, Z, z, blocks, factor)


def full_cost_matrices(cost: CondensedCost, window: MpcWindow,
                       weights: MpcWeights) -> tuple[np.ndarray, np.ndarray, float]:
    """Eq. 20 uncondensed over [u_x (N), u_y (N), v_f (3m)]: (Hessian, gradient, constant).

    This is the paper's form, ill-conditioned for large F; it is exposed for
    inspection and for handing the whole program to another solver.
    """
    J, K, k = cost.blocks.J, cost.blocks.K, cost.blocks.k
    N, m = window.num_samples, window.num_steps
    n = 2 * N + 3 * m
    Hf = np.zeros((n, n))
    gf = np.zeros(n)
    c = 0.0
    for a in (0, 1):
        u = slice(a * N, (a + 1) * N)
        p = 2 * N + 3 * np.arange(m) + a
        Hf[u, u] = J.T @ J
        Hf[u, p] = J.T @ K
        Hf[p, u] = K.T @ J
        Hf[np.ix_(p, p)] = K.T @ K + weights.T * np.eye(m)
        gf[u] = J.T @ k[:, a]
        gf[p] = K.T @ k[:, a] - weights.T * window.nominal[:, a]
        c += 0.5 * float(k[:, a] @ k[:, a])
    th = 2 * N + 3 * np.arange(m) + 2
    Hf[th, th] = weights.V
    gf[th] = -weights.V * window.nominal[:, 2]
    c += 0.5 * weights.T * float(np.sum(window.nominal[:, :2] ** 2)) + 0.5 * weights.V * float(
        np.sum(window.nominal[:, 2] ** 2))
    return Hf, gf, c
