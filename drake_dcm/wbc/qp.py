"""Momentum-based inverse-dynamics QP (note section 10; the paper's [14]), solved with DAQP.

Variables x = [f~ (3 nc); vdot (nv)]: the world-frame forces at the sole
corners, f = f_scale f~ with f_scale = m g / nc, and the generalized
accelerations.

Constraints:
  * floating-base dynamics  M_b vdot + h_b = J_c,b' f              (6 rows)
  * stance-foot contact     J_F vdot + Jdot_F v = -d V_F           (6 rows per stance foot)
  * unilateral normals      f_min <= f_z <= f_max; a swinging foot's corner forces are 0
                            (simple bounds on f~)
  * friction pyramid        |f_x|, |f_y| <= mu/sqrt(2) f_z         (4 rows per corner)
  * torque limits           |M_a vdot + h_a - J_c,a' f| <= tau_max (nu rows)
Cost: 1/2 sum_i w_i |A_i x - b_i|^2 over the tasks of `WbcCommand`.

The cost has no force-acceleration cross terms, so the accelerations are
eliminated exactly (`WbcQp.reduce`: for given forces the best vdot under the
equality constraints is affine in the forces) and DAQP solves a 24-variable
QP in the forces. The friction and torque rows are screened: the QP is solved with the rows
that were active on the previous tick, then any violated row is added and
the QP solved again, until none is violated. The result is the exact optimum
of the full problem, and most ticks need one small solve. DAQP (a dual
active-set solver for small dense QPs) is warm-started with the previous
active set. `drake-dcm bench wbc --compare-solvers` measures the
alternatives on the same problems (OSQP used directly with a fixed sparsity
pattern and warm start, and Drake's OSQP and Clarabel on a program built once
and updated in place).
"""

from __future__ import annotations

import dataclasses as dc
import math

import daqp
import numpy as np
from scipy.linalg import lapack

from drake_dcm.robot.plant import SIDES, RobotModel
from drake_dcm.wbc.config import WbcConfig
from drake_dcm.wbc.kinematics import WbcKinematics

GYRATION_RADIUS = 0.3  # m: angular momentum rates are normalised by m (0.3 m)^2
DAQP_INF = 1e30  # DAQP's infinite bound
_EQUALITY = 5  # DAQP sense: active and immutable
_ACTIVE = 1  # DAQP sense: active inequality (warm start)
_MAX_SCREENING_ROUNDS = 6


@dc.dataclass
class WbcCommand:
    """Task references for one tick (world frame).

    `contact[side]` says whether that foot is a stance foot. Accelerations
    are spatial [angular; linear] for feet; angular for pelvis and torso.
    """

    ldot_d: np.ndarray  # (3,) desired linear momentum rate (N)
    kdot_d: np.ndarray  # (3,) desired angular momentum rate about the CoM (N m)
    contact: dict[str, bool]
    foot_acc_d: dict[str, np.ndarray]  # side -> (6,) for swinging feet
    pelvis_acc_d: np.ndarray  # (3,)
    torso_acc_d: np.ndarray  # (3,)
    joint_acc_d: np.ndarray  # (nu,) posture regularisation target


@dc.dataclass
class WbcSolution:
    """QP result: torques (nu,) N m, accelerations (nv,), corner forces (nc, 3) N in W."""

    tau: np.ndarray
    vdot: np.ndarray
    forces: np.ndarray
    success: bool
    iterations: int


@dc.dataclass
class QpData:
    """min 1/2 x'Px + q'x s.t. A_eq x = b_eq, x_lo <= x[:nf] <= x_hi, and the screened rows.

    `JcT` is J_c' (nv, 3 nc) scaled to the force variables: the generalized
    force of the corner forces is JcT @ x[:3 nc]. The torque rows are
    tau = M_a vdot + h_a - JcT_a f~ within the effort limits. `P` is the full
    Hessian (the reduced solve uses its force block and the factored form of
    its acceleration block; tests and the solver benchmark use all of it).
    """

    P: np.ndarray
    q: np.ndarray
    A_eq: np.ndarray
    b_eq: np.ndarray
    x_lo: np.ndarray
    x_hi: np.ndarray
    JcT: np.ndarray
    M_a: np.ndarray
    h_a: np.ndarray
    JcT_a: np.ndarray  # the actuated rows of JcT
    U: np.ndarray  # task Jacobians of the acceleration block: P_vv = diag(d) + U' diag(U_w) U
    U_w: np.ndarray


@dc.dataclass
class ReducedQp:
    """The QP in the forces alone: min 1/2 f'Hf + g'f, x_lo <= f <= x_hi (+ screened rows).

    For given forces the best accelerations under the equality constraints
    E_f f + E_v vdot = e are vdot(f) = Y lambda - z with Y = P^-1 E_v',
    z = P^-1 q_v, lambda = S^-1 (w - E_f f), S = E_v Y and w = e + E_v z
    (P, q_v: the acceleration block of the cost). `SE` = S^-1 E_f, `Sw` = S^-1 w.
    """

    H: np.ndarray
    g: np.ndarray
    x_lo: np.ndarray
    x_hi: np.ndarray
    sense: np.ndarray  # DAQP sense of the force bounds (equality where x_lo == x_hi)
    Y: np.ndarray
    z: np.ndarray
    SE: np.ndarray
    Sw: np.ndarray

    def vdot(self, f: np.ndarray) -> np.ndarray:
        return self.Y @ (self.Sw - self.SE @ f) - self.z


class WbcQp:
    """Assembles the inverse-dynamics QP from matrices and solves it with screened rows."""

    def __init__(self, robot: RobotModel, config: WbcConfig):
        config.validate()
        self.robot = robot
        self.config = config
        self.nv = robot.nv
        self.corner_counts = [len(robot.corners[side]) for side in SIDES]
        self.nc = sum(self.corner_counts)
        self.nf = 3 * self.nc
        self.n = self.nf + self.nv
        self.f_scale = robot.mass * 9.81 / self.nc
        self._act = robot.actuated_v
        self._A_friction = self._friction_rows()
        self._no_bound = np.full(len(self._A_friction), -DAQP_INF)
        self._bounds: dict[tuple[bool, ...], tuple[np.ndarray, np.ndarray]] = {}
        self._zeros = np.zeros(len(self._A_friction))
        self._active = np.zeros(len(self._A_friction) + robot.nu, dtype=bool)
        self._A_l = np.tile(np.eye(3), self.nc) * (self.f_scale / robot.mass)  # sum f / m
        self._w_posture = np.where(robot.leg_joints, config.w_posture_legs, config.w_posture)
        # Constant parts of the cost: linear-momentum Hessian and force regularisation, and
        # the diagonal (regularisation, pelvis orientation, posture) of the acceleration block.
        self._P_ff_const = (config.w_linear_momentum * (self._A_l.T @ self._A_l)
                            + config.w_force * np.eye(self.nf))
        diag = np.full(self.nv, config.w_vdot)
        diag[:3] += config.w_pelvis  # the pelvis angular acceleration is vdot[0:3]
        diag[self._act] += self._w_posture
        self._P_vv_diag = np.diag(diag)
        # Row weights of the stacked task Jacobians: torso (3), then each swinging foot (6).
        self._task_weights = {1 + k: np.concatenate([np.full(3, config.w_torso),
                                                     np.full(6 * k, config.w_swing_foot)])
                              for k in range(len(SIDES) + 1)}
        self._d = diag
        # Wrench map of the corner forces, blockdiag over feet of [[r_i]x ...; I ...], scaled
        # to f~; the identity blocks are constant, the cross-product blocks change each tick.
        self._G = np.zeros((6 * len(SIDES), self.nf))
        col = 0
        for j, k in enumerate(self.corner_counts):
            self._G[6 * j + 3:6 * j + 6, col:col + 3 * k] = np.tile(np.eye(3), k)
            col += 3 * k
        self._G *= self.f_scale

    def _friction_rows(self) -> np.ndarray:
        """Inner friction pyramid, (4 nc, n): +-f_x - mu' f_z <= 0, +-f_y - mu' f_z <= 0."""
        mu = self.config.mu / math.sqrt(2.0)
        A = np.zeros((4 * self.nc, self.n))
        for i in range(self.nc):
            for k, (axis, sign) in enumerate(((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))):
                A[4 * i + k, 3 * i + axis] = sign
                A[4 * i + k, 3 * i + 2] = -mu
        return A

    # -- assembly ---------------------------------------------------------------------------

    def _contact_jacobian_T(self, kin: WbcKinematics) -> np.ndarray:
        """J_c' (nv, 3 nc) in f~ units: J_i' f = Jv' f + Jw' (r_i x f) for corner offset r_i,
        i.e. [J_L' J_R'] blockdiag(G_L, G_R) with G = [[r_1]x ... [r_k]x; I ... I] per foot."""
        G = self._G
        row, col = 0, 0
        for side in SIDES:
            r = kin.feet[side].r_corners
            k = 3 * len(r)
            Gw = G[row:row + 3, col:col + k]  # the [r_i]x blocks
            r = r * self.f_scale
            Gw[0, 1::3], Gw[0, 2::3] = -r[:, 2], r[:, 1]
            Gw[1, 0::3], Gw[1, 2::3] = r[:, 2], -r[:, 0]
            Gw[2, 0::3], Gw[2, 1::3] = -r[:, 1], r[:, 0]
            row, col = row + 6, col + k
        J = np.concatenate([kin.feet[side].J for side in SIDES])
        return J.T @ G

    def _cost(self, kin: WbcKinematics, cmd: WbcCommand):
        """P (n, n) and q (n,) of 1/2 x'Px + q'x = 1/2 sum w |A x - b|^2 (+ const).

        Also returns the stacked task Jacobian U and its row weights w: the
        acceleration block of P is diag(d) + U' diag(w) U, d constant.
        """
        c, nf, n = self.config, self.nf, self.n
        P = np.zeros((n, n))
        q = np.zeros(n)
        m = self.robot.mass
        # Centroidal momentum rates from the corner forces (Newton-Euler about the CoM):
        # ldot = sum f + m g and kdot = sum (p_i - c) x f_i.
        r = np.concatenate([kin.feet[side].corners for side in SIDES]) - kin.com
        A_k = np.zeros((3, nf))
        A_k[0, 1::3], A_k[0, 2::3] = -r[:, 2], r[:, 1]
        A_k[1, 0::3], A_k[1, 2::3] = r[:, 2], -r[:, 0]
        A_k[2, 0::3], A_k[2, 1::3] = -r[:, 1], r[:, 0]
        inertia = m * GYRATION_RADIUS**2
        A_k *= self.f_scale / inertia
        b_l = cmd.ldot_d / m + np.array([0.0, 0.0, 9.81])
        b_k = cmd.kdot_d / inertia
        P[:nf, :nf] = self._P_ff_const + c.w_angular_momentum * (A_k.T @ A_k)
        q[:nf] = -(c.w_linear_momentum * (self._A_l.T @ b_l)
                   + c.w_angular_momentum * (A_k.T @ b_k))
        # Task-space terms of the acceleration block, stacked: sum_i w_i |J_i vdot - b_i|^2.
        Js = [kin.J_torso]
        bs = [cmd.torso_acc_d - kin.Jdot_v_torso]
        ws = [c.w_torso]  # only the count matters below: the weights are precomputed
        for side in SIDES:
            if not cmd.contact[side]:
                foot = kin.feet[side]
                Js.append(foot.J)
                bs.append(cmd.foot_acc_d[side] - foot.Jdot_v)
                ws.append(c.w_swing_foot)
        J = np.concatenate(Js)
        weights = self._task_weights[len(ws)]
        WJ = weights[:, None] * J
        P[nf:, nf:] = self._P_vv_diag + J.T @ WJ
        qv = q[nf:]
        qv -= WJ.T @ np.concatenate(bs)
        qv[:3] -= c.w_pelvis * cmd.pelvis_acc_d
        qv[self._act] -= self._w_posture * cmd.joint_acc_d
        return P, q, J, weights

    def assemble(self, kin: WbcKinematics, cmd: WbcCommand) -> QpData:
        """The QP's matrices (dense) and bounds for one tick."""
        c, nf = self.config, self.nf
        P, q, U, U_w = self._cost(kin, cmd)
        JcT = self._contact_jacobian_T(kin)
        stance = [side for side in SIDES if cmd.contact[side]]
        A_eq = np.zeros((6 + 6 * len(stance), self.n))
        b_eq = np.empty(len(A_eq))
        A_eq[:6, :nf] = -JcT[:6]
        A_eq[:6, nf:] = kin.M[:6]
        b_eq[:6] = -kin.h[:6]
        for j, side in enumerate(stance):
            foot = kin.feet[side]
            A_eq[6 + 6 * j:12 + 6 * j, nf:] = foot.J
            b_eq[6 + 6 * j:12 + 6 * j] = -foot.Jdot_v - c.stance_foot_damping * foot.V
        x_lo, x_hi = self._force_bounds(tuple(cmd.contact[side] for side in SIDES))
        return QpData(P, q, A_eq, b_eq, x_lo, x_hi, JcT, kin.M[self._act], kin.h[self._act],
                      JcT[self._act], U, U_w)

    def _force_bounds(self, contact: tuple[bool, ...]):
        """(x_lo, x_hi) of the forces for a contact mode; built once per mode.

        In contact: f_min <= f_z <= f_max and free tangential forces; off: all zero.
        """
        if contact not in self._bounds:
            c, nf = self.config, self.nf
            x_lo, x_hi = np.zeros(nf), np.zeros(nf)
            start = 0
            for j, in_contact in enumerate(contact):
                k = 3 * self.corner_counts[j]
                if in_contact:
                    x_lo[start:start + k] = -DAQP_INF
                    x_hi[start:start + k] = DAQP_INF
                    x_lo[start + 2:start + k:3] = c.min_normal_force / self.f_scale
                    x_hi[start + 2:start + k:3] = c.max_normal_force / self.f_scale
                start += k
            self._bounds[contact] = (x_lo, x_hi)
        return self._bounds[contact]

    def inequality_rows(self, data: QpData, rows: np.ndarray):
        """(A, l, u) of the screened rows: friction rows first (4 nc), then torque rows (nu)."""
        nfr = len(self._A_friction)
        fr = rows[rows < nfr]
        tr = rows[rows >= nfr] - nfr
        A_tau = np.empty((len(tr), self.n))
        A_tau[:, :self.nf] = -data.JcT_a[tr]
        A_tau[:, self.nf:] = data.M_a[tr]
        limits = self.robot.effort_limits[tr]
        A = np.vstack([self._A_friction[fr], A_tau])
        lo = np.concatenate([np.full(len(fr), -DAQP_INF), -limits - data.h_a[tr]])
        hi = np.concatenate([np.zeros(len(fr)), limits - data.h_a[tr]])
        return A, lo, hi

    # -- solve ------------------------------------------------------------------------------

    def solve(self, kin: WbcKinematics, cmd: WbcCommand) -> WbcSolution:
        """Solve one tick; on failure `success` is False and `tau` is gravity compensation."""
        data = self.assemble(kin, cmd)
        x, iterations = self.solve_data(data)
        return self.solution(kin, data, x, iterations)

    def reduce(self, data: QpData) -> ReducedQp:
        """Eliminate vdot (see `ReducedQp`); the cost has no force-acceleration terms.

        Then H = P_ff + E_f' S^-1 E_f and g = q_f - E_f' S^-1 w. P^-1 comes from
        the Woodbury identity (a constant diagonal plus a few task rows), S^-1
        from a Cholesky factorisation through LAPACK directly (cheaper than
        numpy's wrappers at this size).
        """
        nf, nv = self.nf, self.nv
        q_v = data.q[nf:]
        E_f, E_v = data.A_eq[:, :nf], data.A_eq[:, nf:]
        m = len(E_v)
        # Woodbury: P^-1 = D^-1 - D^-1 U' C^-1 U D^-1 with C = diag(1/U_w) + U D^-1 U'
        # (D = diag(d) constant, U the 3 to 15 task rows), applied to [E_v', q_v].
        X = np.empty((nv, m + 1))
        X[:, :m] = E_v.T
        X[:, m] = q_v
        d = self._d[:, None]
        DX = X / d
        UD = data.U / self._d
        C = UD @ data.U.T
        C[np.diag_indices(len(C))] += 1.0 / data.U_w
        _, sol, info = lapack.dposv(C, data.U @ DX)
        if info != 0:
            raise np.linalg.LinAlgError(f"WBC task system singular (dposv {info})")
        X = DX - UD.T @ sol
        Y, z = X[:, :m], X[:, m]
        w = data.b_eq + E_v @ z
        chol_S, info = lapack.dpotrf(E_v @ Y, lower=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"WBC constraints rank deficient (dpotrf {info})")
        rhs_S = np.empty((m, nf + 1), order="F")
        rhs_S[:, :nf] = E_f
        rhs_S[:, nf] = w
        X_S, _ = lapack.dpotrs(chol_S, rhs_S, lower=1)
        SE, Sw = X_S[:, :nf], X_S[:, nf]
        H = data.P[:nf, :nf] + E_f.T @ SE
        g = data.q[:nf] - E_f.T @ Sw
        sense = np.where(data.x_lo == data.x_hi, _EQUALITY, 0).astype(np.int32)
        return ReducedQp(0.5 * (H + H.T), g, data.x_lo, data.x_hi, sense, Y, z, SE, Sw)

    def _torque_rows(self, data: QpData, red: ReducedQp, idx: np.ndarray):
        """tau_idx = T f + t0 for the joints `idx` (actuator indices), in the reduced QP."""
        MY = data.M_a[idx] @ red.Y
        T = -MY @ red.SE - data.JcT_a[idx]
        t0 = MY @ red.Sw - data.M_a[idx] @ red.z + data.h_a[idx]
        return T, t0

    def solve_data(self, data: QpData) -> tuple[np.ndarray | None, int]:
        """Screened DAQP solve of the reduced QP: (x = [f~; vdot], iterations), x None on failure.

        The friction and torque rows that were active on the previous tick are
        included; any other violated row is added and the QP solved again.
        """
        if self.config.force_failure:
            return None, 0
        try:
            red = self.reduce(data)
        except np.linalg.LinAlgError:
            return None, 0
        nfr, limits = len(self._A_friction), self.robot.effort_limits
        A_friction = self._A_friction[:, :self.nf]
        tol = 10.0 * self.config.primal_tol
        working = self._active.copy()
        iterations = 0
        for _ in range(_MAX_SCREENING_ROUNDS):
            rows = np.flatnonzero(working)
            fr, tr = rows[rows < nfr], rows[rows >= nfr] - nfr
            A, lo, hi = A_friction[fr], self._no_bound[:len(fr)], self._zeros[:len(fr)]
            if len(tr):
                T, t0 = self._torque_rows(data, red, tr)
                A = np.vstack([A, T])
                lo = np.concatenate([lo, -limits[tr] - t0])
                hi = np.concatenate([hi, limits[tr] - t0])
            f, lam, iters = self._daqp(red, A, lo, hi, self._active[rows])
            iterations += iters
            if f is None:
                break
            vdot = red.vdot(f)
            tau = data.M_a @ vdot + data.h_a - data.JcT_a @ f
            violated = np.concatenate([A_friction @ f > tol, np.abs(tau) > limits + tol])
            if not violated.any():
                active = np.zeros_like(working)
                active[rows[lam != 0.0]] = True
                self._active = active
                return np.concatenate([f, vdot]), iterations
            working |= violated
        self._active[:] = False
        return None, iterations

    def _daqp(self, red: ReducedQp, A: np.ndarray, lo: np.ndarray, hi: np.ndarray,
              active: np.ndarray):
        nb = len(red.x_lo)
        sense = np.concatenate([red.sense, np.where(active, _ACTIVE, 0).astype(np.int32)])
        f, _, flag, info = daqp.solve(red.H, red.g, A, np.concatenate([red.x_hi, hi]),
                                      np.concatenate([red.x_lo, lo]), sense,
                                      iter_limit=int(self.config.max_iter),
                                      primal_tol=self.config.primal_tol)
        f = np.asarray(f)
        if flag != 1 or not math.isfinite(float(f.sum())):
            return None, None, int(info["iterations"])
        return f, np.asarray(info["lam"])[nb:], int(info["iterations"])

    def solution(self, kin: WbcKinematics, data: QpData, x: np.ndarray | None,
                 iterations: int) -> WbcSolution:
        """Torques from a QP solution x, or gravity compensation when x is None (failure)."""
        robot, nf = self.robot, self.nf
        if x is not None:
            f, vdot = x[:nf], x[nf:]
            tau = data.M_a @ vdot + data.h_a - data.JcT_a @ f
        else:
            f, vdot = np.zeros(nf), np.zeros(self.nv)
            tau = data.h_a
        tau = np.clip(tau, -robot.effort_limits, robot.effort_limits)
        return WbcSolution(tau, vdot, (f * self.f_scale).reshape(-1, 3), x is not None,
                           iterations)


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
