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
  * torque limits           |M_j vdot + h_j - J_c,j' f| <= tau_max (one row per joint)
Cost: 1/2 sum_i w_i |A_i x - b_i|^2 over the tasks of `WbcCommand`.

The cost has no force-acceleration cross terms, so the accelerations are
eliminated exactly (`WbcQp.reduce`: for given forces the best vdot under the
equality constraints is affine in the forces, and so are the torques) and
DAQP solves a 24-variable QP in the forces. The friction and torque rows are
screened: when nothing was active on the previous tick the unconstrained
minimiser is tried first (on most ticks it is feasible, hence optimal);
otherwise the QP is solved with the rows that were active on the previous
tick, then any violated row is added and the QP solved again, until none is
violated (after a few rounds, every row at once). While no torque row is
active, the result is the exact optimum of the full problem. A torque row in
the reduced problem binds the forces alone (the accelerations stay the best
ones for the forces), so there it is a restriction of the full problem; when
it leaves no feasible force, DAQP solves the full problem (`WbcQp.dense`, the
accelerations free) instead. DAQP (a dual
active-set solver for small dense QPs) is warm-started with the previous
active set, which the caller carries from tick to tick (`WbcSolution.active`;
the WBC system keeps it in its discrete state). `drake-dcm bench wbc
--compare-solvers` measures the alternatives on the same problems (OSQP used
directly with a fixed sparsity pattern and warm start, and Drake's OSQP and
Clarabel on a program built once and updated in place); `WbcQp.dense` gives
the full problem for them and for the tests.

Every joint is actuated (the floating base is the only unactuated joint), so
the torque rows are the joint rows 6.. of the dynamics in velocity order;
`tau` is reordered to actuator order at the end.

The products of one tick use `ndarray.dot`: on these operands it gives what
`@` gives, bit for bit, without the generalized-ufunc dispatch, which costs
more than the arithmetic at these sizes (likewise in the task laws and the
kinematics). Rows of Drake's column-major M keep `@`: `.dot` sums them in
another order.
"""

from __future__ import annotations

import dataclasses as dc
import math

import daqp
import numpy as np
from scipy.linalg import lapack

from drake_dcm.geometry import SIDES, plant_gravity
from drake_dcm.robot.plant import RobotModel
from drake_dcm.validation import ConfigError
from drake_dcm.wbc.config import WbcConfig
from drake_dcm.wbc.kinematics import WbcKinematics

DAQP_INF = 1e30  # DAQP's infinite bound
_EQUALITY = 5  # DAQP sense: active and immutable
_ACTIVE = 1  # DAQP sense: active inequality (warm start)
_MAX_SCREENING_ROUNDS = 6


@dc.dataclass(slots=True)
class WbcCommand:
    """Task references for one tick (world frame).

    `contact[side]` says whether that foot is a stance foot. Accelerations
    are spatial [angular; linear] for swinging feet, angular for the torso.
    `vdot_d` holds the targets of the tasks on single coordinates: the pelvis
    angular acceleration (vdot[0:3]), nothing on vdot[3:6], and the posture
    task's joint accelerations (vdot[joint_v]).
    """

    ldot_d: np.ndarray  # (3,) desired linear momentum rate (N)
    kdot_d: np.ndarray  # (3,) desired angular momentum rate about the CoM (N m)
    contact: dict[str, bool]
    foot_acc_d: dict[str, np.ndarray]  # side -> (6,) for swinging feet
    torso_acc_d: np.ndarray  # (3,)
    vdot_d: np.ndarray  # (nv,)
    momentum_gain: float = 1.0  # scales both momentum tasks' errors (weights x gain^2)


@dc.dataclass(slots=True)
class WbcSolution:
    """QP result: torques (nu,) N m, accelerations (nv,), corner forces (nc, 3) N in W, and
    the rows active at the optimum (indices into the friction rows, then the joints' torque
    rows: the next tick's warm start)."""

    tau: np.ndarray
    vdot: np.ndarray
    forces: np.ndarray
    success: bool
    iterations: int
    active: np.ndarray


@dc.dataclass(slots=True)
class QpTerms:
    """One tick's QP, in the blocks the reduction uses.

    Cost 1/2 x'Px + q'x without force-acceleration terms: the force block is
    `P_ff`, `q_f`; the acceleration block is 1/2 vdot' diag(d) vdot +
    `q_d`' vdot + 1/2 |U vdot - b_U|^2_W (d constant, U the torso and
    swing-foot task rows, W = diag(1 / `W_inv`)). Equalities E_f f~ + E_v
    vdot = e with E_v the floating-base rows of M, then the stance feet's
    Jacobians (m rows), and E_f zero except its first 6 rows, -JcT[base_v]. `E`
    stacks [E_v; U] and `eb` [e; b_U]. `JcT` is J_c' (nv, 3 nc) in f~ units.
    The contact `mode` has m, W_inv and the bounds x_lo <= f~ <= x_hi.
    """

    P_ff: np.ndarray
    q_f: np.ndarray
    E: np.ndarray  # (m + k, nv)
    eb: np.ndarray  # (m + k,)
    q_d: np.ndarray  # (nv,)
    JcT: np.ndarray
    M: np.ndarray
    h: np.ndarray
    mode: ContactMode


@dc.dataclass(slots=True)
class ReducedQp:
    """The QP in the forces alone: min 1/2 f'Hf + g'f, x_lo <= f <= x_hi (+ screened rows).

    For given forces the best accelerations under the equalities are
    vdot(f) = D^-1 (E' lambda - q_d) with lambda = `SEw[:, -1] - SEw[:, :-1] f`
    (see `WbcQp.reduce`); `ED` = E D^-1 and `zd` = D^-1 q_d. The torques
    follow from the joint rows `joints` (`RobotModel.joint_v`) of the dynamics.
    """

    H: np.ndarray
    g: np.ndarray
    ED: np.ndarray
    zd: np.ndarray
    SEw: np.ndarray
    terms: QpTerms
    joints: slice

    def vdot(self, f: np.ndarray) -> np.ndarray:
        vdot = (self.SEw[:, -1] - self.SEw[:, :-1].dot(f)).dot(self.ED)
        vdot -= self.zd
        return vdot

    def joint_torques(self, f: np.ndarray, vdot: np.ndarray) -> np.ndarray:
        """tau (nv - 6,) N m of the joints, velocity order: M_j vdot + h_j - J_c,j' f."""
        t, j = self.terms, self.joints
        tau = t.M[j] @ vdot  # not `.dot` (see the module docstring)
        tau += t.h[j]
        tau -= t.JcT[j].dot(f)
        return tau

    def torque_rows(self, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T, t0) with tau_joints = t0 - T f for the joint rows `joints` (indices into
        `self.joints`)."""
        t = self.terms
        rows = joints + self.joints.start
        M = t.M[rows]
        MD = M.dot(self.ED.T)
        T = MD.dot(self.SEw[:, :-1]) + t.JcT[rows]
        t0 = MD.dot(self.SEw[:, -1]) - M.dot(self.zd) + t.h[rows]
        return T, t0


@dc.dataclass(frozen=True)
class ContactMode:
    """A contact mode's force bounds (f~) and DAQP sense, stance rows of J_feet, swinging
    feet, number m of equality rows and task-row weights."""

    x_lo: np.ndarray
    x_hi: np.ndarray
    sense: np.ndarray
    stance: slice
    free: slice  # the f~ of the stance feet (the others are fixed at 0)
    swing: tuple[str, ...]
    swing_rows: tuple[slice, ...]  # rows of J_feet of each swinging foot
    m: int
    W_inv: np.ndarray  # 1 / weight of each task row
    S_reg: np.ndarray  # (m + k, m + k): W_inv on the task rows' diagonal, zero elsewhere
    d: np.ndarray  # (nv,) diagonal of the acceleration block (the swinging legs' posture)
    d_inv: np.ndarray
    neg_w_coordinates: np.ndarray  # minus the weights of the targets `WbcCommand.vdot_d`
    lo_tol: np.ndarray  # x_lo and x_hi widened by the screening tolerance
    hi_tol: np.ndarray


@dc.dataclass
class QpData:
    """The full QP, dense: min 1/2 x'Px + q'x s.t. A_eq x = b_eq, x_lo <= x[:nf] <= x_hi,
    l_in <= A_in x <= u_in (friction rows, then torque rows in actuator order)."""

    P: np.ndarray
    q: np.ndarray
    A_eq: np.ndarray
    b_eq: np.ndarray
    x_lo: np.ndarray
    x_hi: np.ndarray
    A_in: np.ndarray
    l_in: np.ndarray
    u_in: np.ndarray


class WbcQp:
    """Builds the inverse-dynamics QP from matrices and solves it with screened rows."""

    def __init__(self, robot: RobotModel, config: WbcConfig):
        config.validate()
        nv = robot.nv
        joints_v = range(robot.joint_v.start, robot.joint_v.stop)
        if (sorted(robot.actuated_v) != list(joints_v) or robot.nq != nv + 1
                or not np.array_equal(robot.actuated_q, robot.actuated_v + 1)):
            raise ConfigError("WbcQp: needs a quaternion floating base and one actuated "
                              "1-DoF joint per other velocity (joint_q <-> joint_v)")
        self.robot = robot
        self.config = config
        self.nv = nv
        self.corner_counts = [len(robot.corners[side]) for side in SIDES]
        self.nc = sum(self.corner_counts)
        self.nf = 3 * self.nc
        self.n = self.nf + nv
        self.gravity = plant_gravity(robot.plant)  # m/s^2
        self.f_scale = robot.mass * self.gravity / self.nc
        self._act = robot.actuated_v
        self._to_actuators = robot.actuated_v - robot.joint_v.start  # joint row of actuator k
        self._A_friction = self._friction_rows()
        nfr = len(self._A_friction)
        self._nfr = nfr
        self._all_rows = np.arange(nfr + nv - 6)  # friction rows, then the joints' torque rows
        self._modes: dict[tuple[bool, ...], ContactMode] = {}
        self._no_rows = np.zeros((0, self.nf))
        self._no_active = np.zeros(0, dtype=int)
        self.num_rows = len(self._all_rows)  # screened rows: friction, then joint torques
        limits = np.empty(nv - 6)
        limits[self._to_actuators] = robot.effort_limits
        self._limits = limits  # joint order
        self._tol = 10.0 * config.primal_tol  # violation that adds a row
        self._limits_tol = limits + self._tol
        self._neg_limits = -robot.effort_limits
        self._max_iter = int(config.max_iter)
        self._force_reg = config.w_force * np.eye(self.nf)
        self._warm_flags = [np.full(k, _ACTIVE, dtype=np.int32) for k in range(nfr + nv - 5)]
        # Diagonal of the acceleration block: regularisation, pelvis orientation, posture.
        self._w_posture = np.where(robot.leg_joints, config.w_posture_legs, config.w_posture)
        d = np.full(nv, config.w_vdot)
        d[:3] += config.w_pelvis  # the pelvis angular acceleration is vdot[0:3]
        d[self._act] += self._w_posture
        self._d = d  # a swinging leg's joints: `_mode`
        # velocity indices of the joints that move each foot (a swinging leg's posture weight)
        self._leg_v = {side: robot.actuated_v[robot.foot_joints[side]] for side in SIDES}
        # Row weights of the stacked task Jacobians: torso (3), then each swinging foot (6).
        self._task_weights = {1 + k: np.concatenate([np.full(3, config.w_torso),
                                                     np.full(6 * k, config.w_swing_foot)])
                              for k in range(len(SIDES) + 1)}
        self._wrench_maps()

    def _friction_rows(self) -> np.ndarray:
        """Inner friction pyramid on f~, (4 nc, nf): +-f_x - mu' f_z <= 0, +-f_y - mu' f_z <= 0."""
        mu = self.config.mu / math.sqrt(2.0)
        A = np.zeros((4 * self.nc, self.nf))
        for i in range(self.nc):
            for k, (axis, sign) in enumerate(((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))):
                A[4 * i + k, 3 * i + axis] = sign
                A[4 * i + k, 3 * i + 2] = -mu
        return A

    def _wrench_maps(self) -> None:
        """Template of B = [G; A_lk] (6 per foot + 6 rows, nf) and where the lever arms go.

        G = blockdiag over feet of [[r_1]x ... [r_k]x; I ... I] f_scale maps the
        corner forces to the feet's wrenches (r_i: corner offsets from the sole
        centre), so J_c' = J_feet' G. A_lk = [sqrt(w_k) A_k; sqrt(w_l) A_l] maps
        them to the weighted momentum rates: A_l f~ = sum f / m and A_k f~ =
        sum (c_i - com) x f_i / (m rho^2), rho the robot's `gyration_radius`. Each
        tick writes the lever arms `WbcKinematics.arms` = [r (nc, 3); c - com (nc, 3)]
        into the cross-product entries:
        B.flat[_B_dest] = arms.flat[_B_src] * _B_sign.
        """
        c, nf, nc = self.config, self.nf, self.nc
        m = self.robot.mass
        r2 = self.robot.config.gyration_radius**2  # rho^2: angular momentum rates / (m rho^2)
        nfeet = len(SIDES)
        B = np.zeros((6 * nfeet + 6, nf))
        lin = math.sqrt(c.w_linear_momentum) * self.f_scale / m
        ang = math.sqrt(c.w_angular_momentum) * self.f_scale / (m * r2)
        # [a]x rows as (row, column-of-f, component of a, sign): x: (-a2, a1), y: (a2, -a0), ...
        cross = ((0, 1, 2, -1.0), (0, 2, 1, 1.0), (1, 0, 2, 1.0), (1, 2, 0, -1.0),
                 (2, 0, 1, -1.0), (2, 1, 0, 1.0))
        dest, src, sign = [], [], []
        corner = 0
        for j, k in enumerate(self.corner_counts):
            for i in range(corner, corner + k):
                B[6 * j + 3:6 * j + 6, 3 * i:3 * i + 3] = self.f_scale * np.eye(3)
                B[6 * nfeet + 3:, 3 * i:3 * i + 3] = lin * np.eye(3)
                for row, col, comp, s in cross:
                    dest += [(6 * j + row) * nf + 3 * i + col, (6 * nfeet + row) * nf + 3 * i + col]
                    src += [3 * i + comp, 3 * (nc + i) + comp]
                    sign += [s * self.f_scale, s * ang]
            corner += k
        self._B, self._nG = B, 6 * nfeet
        self._B_dest, self._B_src = np.array(dest), np.array(src)
        self._B_sign = np.array(sign)
        # The momentum task's targets b_lk = [kdot_d / (m rho^2); ldot_d / m + g] weighted, so
        # that q_f = -A_lk' b_lk = ([kdot_d; ldot_d] * _b_scale + _b_offset) @ A_lk.
        self._b_scale = -np.array([math.sqrt(c.w_angular_momentum) / (m * r2)] * 3
                                  + [math.sqrt(c.w_linear_momentum) / m] * 3)
        self._b_offset = np.zeros(6)
        self._b_offset[5] = -math.sqrt(c.w_linear_momentum) * self.gravity

    # -- the QP of one tick -----------------------------------------------------------------

    def terms(self, kin: WbcKinematics, cmd: WbcCommand) -> QpTerms:
        """The QP's blocks for one tick (see `QpTerms`)."""
        mode = self._mode(tuple(map(cmd.contact.__getitem__, SIDES)))
        # Wrench maps: contact Jacobian and momentum rows from the lever arms.
        B = self._B.copy()
        B.put(self._B_dest, kin.arms.take(self._B_src) * self._B_sign)
        nG = self._nG
        JcT = kin.J_feet.T.dot(B[:nG])
        A_lk = B[nG:]
        gain = cmd.momentum_gain
        if gain != 1.0:
            A_lk *= gain
        P_ff = A_lk.T.dot(A_lk)
        P_ff += self._force_reg
        b_lk = np.concatenate([cmd.kdot_d, cmd.ldot_d])
        b_lk *= self._b_scale
        b_lk += self._b_offset
        q_f = b_lk.dot(A_lk)
        if gain != 1.0:
            q_f *= gain
        # Equality rows (floating-base rows of the dynamics, stance feet at -d V), then the
        # task rows (torso, swinging feet): E = [E_v; U], eb = [e; b_U].
        stance = mode.stance
        stance_acc = kin.V_feet[stance] * self.config.stance_foot_damping
        stance_acc += kin.Jdot_v_feet[stance]
        base = self.robot.base_v
        rows = [kin.M[base], kin.J_feet[stance], kin.J_torso]
        targets = [kin.h[base], stance_acc, kin.Jdot_v_torso - cmd.torso_acc_d]
        for side, feet_rows in zip(mode.swing, mode.swing_rows, strict=True):
            rows.append(kin.J_feet[feet_rows])
            targets.append(kin.Jdot_v_feet[feet_rows] - cmd.foot_acc_d[side])
        E = np.concatenate(rows)
        eb = np.concatenate(targets)
        np.negative(eb, out=eb)
        return QpTerms(P_ff, q_f, E, eb, mode.neg_w_coordinates * cmd.vdot_d, JcT, kin.M,
                       kin.h, mode)

    def _mode(self, contact: tuple[bool, ...]) -> ContactMode:
        """What a contact mode fixes (`ContactMode`); built once per mode.

        In contact: f_min <= f_z <= f_max and free tangential forces; off: all zero.
        """
        mode = self._modes.get(contact)
        if mode is None:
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
            sense = np.where(x_lo == x_hi, _EQUALITY, 0).astype(np.int32)
            on = [j for j, in_contact in enumerate(contact) if in_contact]
            # Rows of J_feet and forces of the stance feet: with two feet they are contiguous.
            stance = slice(6 * on[0], 6 * on[-1] + 6) if on else slice(0, 0)
            starts = np.cumsum([0] + [3 * k for k in self.corner_counts])
            free = slice(int(starts[on[0]]), int(starts[on[-1] + 1])) if on else slice(0, 0)
            swing = tuple(side for side, in_contact in zip(SIDES, contact, strict=True)
                          if not in_contact)
            swing_rows = tuple(slice(6 * j, 6 * j + 6) for j, in_contact in enumerate(contact)
                               if not in_contact)
            W_inv = 1.0 / self._task_weights[1 + len(swing)]
            m = 6 + (stance.stop - stance.start)
            S_reg = np.zeros((m + len(W_inv), m + len(W_inv)))
            S_reg[m:, m:] = np.diag(W_inv)
            d = self._d
            if c.w_posture_swing_leg > 0.0 and swing:
                d = d.copy()
                for side in swing:
                    d[self._leg_v[side]] += c.w_posture_swing_leg - c.w_posture_legs
            mode = self._modes[contact] = ContactMode(
                x_lo, x_hi, sense, stance, free, swing, swing_rows, m, W_inv, S_reg,
                d, 1.0 / d, -(d - c.w_vdot), x_lo - self._tol, x_hi + self._tol)
        return mode

    def reduce(self, t: QpTerms) -> ReducedQp:
        """Eliminate vdot (see `ReducedQp`); the cost has no force-acceleration terms.

        The task rows become variables s = U vdot with cost 1/2 |s - b_U|^2_W,
        so the acceleration block is diagonal, diag(d, W), and the equalities
        [E_v 0; U -I] [vdot; s] = [e - E_f f; 0] have the Schur complement
        S = E D^-1 E' + blockdiag(0, W^-1) = L L'. With w = eb + E D^-1 q_d,
        lambda = S^-1 (w - [E_f; 0] f) and the reduced cost has H = P_ff + K'K
        and g = q_f - K' L^-1 w with K = L^-1 [E_f; 0]. Cholesky factorisation
        and triangular solves through LAPACK directly (cheaper than numpy's
        wrappers at this size).
        """
        nf, E = self.nf, t.E
        ED = E * t.mode.d_inv
        # S' = E (E D^-1)' is (E D^-1) E' transposed, bit for bit; LAPACK reads S = S'' in
        # column-major order, in place (S_reg is diagonal).
        S = E.dot(ED.T)
        S += t.mode.S_reg
        L, info = lapack.dpotrf(S.T, lower=1, overwrite_a=1, clean=0)  # reads the lower half
        if info != 0:
            raise np.linalg.LinAlgError(f"WBC constraints rank deficient (dpotrf {info})")
        rhs = np.zeros((len(E), nf + 1), order="F")
        np.negative(t.JcT[self.robot.base_v], out=rhs[:6, :nf])
        w = rhs[:, nf]
        ED.dot(t.q_d, out=w)
        w += t.eb
        K, _ = lapack.dtrtrs(L, rhs, lower=1, overwrite_b=1)  # L^-1 [E_f; 0 | w]
        KK = K.T.dot(K)  # [K_f' K_f, K_f' K_w; ., .]
        H = KK[:nf, :nf] + t.P_ff
        g = t.q_f - KK[nf, :nf]
        SEw, _ = lapack.dtrtrs(L, K, lower=1, trans=1, overwrite_b=1)  # S^-1 [E_f; 0 | w]
        return ReducedQp(H, g, ED, t.q_d * t.mode.d_inv, SEw, t, self.robot.joint_v)

    # -- solve ------------------------------------------------------------------------------

    def solve(self, kin: WbcKinematics, cmd: WbcCommand,
              active: np.ndarray | None = None) -> WbcSolution:
        """Solve one tick, warm-started with the rows `active` at the previous one (none if
        None); on failure `success` is False and `tau` is gravity compensation."""
        terms = self.terms(kin, cmd)
        return self.solution(terms, *self._solve(terms, active))

    def solve_terms(self, terms: QpTerms) -> tuple[np.ndarray | None, int]:
        """x = [f~; vdot] of the full problem (None on failure) and the DAQP iterations,
        from no active rows."""
        f, vdot, _, iterations, _ = self._solve(terms, None)
        return (None if f is None else np.concatenate([f, vdot])), iterations

    def _solve(self, terms: QpTerms, active: np.ndarray | None):
        """(f~, vdot, joint torques (velocity order), DAQP iterations, active rows); Nones on
        failure."""
        try:
            red = self.reduce(terms)
        except np.linalg.LinAlgError:
            return None, None, None, 0, self._no_active if active is None else active
        return self.solve_reduced(red, active)

    def solve_reduced(self, red: ReducedQp, active: np.ndarray | None = None):
        """Screened solve: (f~, vdot, joint torques, DAQP iterations, active rows), Nones on
        failure.

        If nothing was active on the previous tick (`active` empty or None),
        the unconstrained minimiser is tried first: when it satisfies every
        bound and row it is the optimum (most ticks). Otherwise DAQP solves
        with the rows that were active on the previous tick (warm-started); any
        other violated row is added and the QP solved again. If that has not
        settled after `_MAX_SCREENING_ROUNDS`, DAQP solves once with every row.
        """
        rows = warm = self._no_active if active is None else active
        if self.config.force_failure:
            return None, None, None, 0, rows
        if not len(rows):
            f = self._unconstrained(red)
            if f is not None:
                vdot = red.vdot(f)
                tau_j = red.joint_torques(f, vdot)
                if self._feasible(f, tau_j):
                    return f, vdot, tau_j, 0, rows
        iterations = 0
        for _ in range(_MAX_SCREENING_ROUNDS):
            f, lam, iters = self._daqp(red, rows, warm)
            iterations += iters
            if f is None:
                break
            vdot = red.vdot(f)
            tau_j = red.joint_torques(f, vdot)
            if self._feasible(f, tau_j):
                return f, vdot, tau_j, iterations, rows[lam != 0.0] if len(rows) else rows
            rows = np.union1d(rows, np.flatnonzero(np.concatenate(
                [self._A_friction.dot(f) > self._tol, np.abs(tau_j) > self._limits_tol])))
        else:  # the screening did not settle: every row at once gives the exact optimum
            f, lam, iters = self._daqp(red, self._all_rows, warm)
            iterations += iters
            if f is not None:
                vdot = red.vdot(f)
                return (f, vdot, red.joint_torques(f, vdot), iterations,
                        self._all_rows[lam != 0.0])
        return self._solve_full(red, iterations)

    def _solve_full(self, red: ReducedQp, iterations: int = 0):
        """DAQP on the full problem (`dense`: the accelerations free under the torque rows),
        as `solve_reduced` returns it. In the reduced problem the accelerations are the best
        ones for the forces without the torque rows, so the torque limits bind the forces
        alone; a joint whose torque hardly depends on them (an arm, under a momentum task
        that asks it for more than its limit) then leaves no feasible force, while the full
        problem lowers that joint's acceleration."""
        data = self.dense(red.terms)
        m = len(data.b_eq)
        A = np.vstack([data.A_eq, data.A_in])
        upper = np.concatenate([data.x_hi, data.b_eq, data.u_in])
        lower = np.concatenate([data.x_lo, data.b_eq, data.l_in])
        sense = np.concatenate([red.terms.mode.sense, np.full(m, _EQUALITY, dtype=np.int32),
                                np.zeros(len(data.u_in), dtype=np.int32)])
        x, _, flag, info = daqp.solve(data.P, data.q, A, upper, lower, sense,
                                      iter_limit=self._max_iter,
                                      primal_tol=self.config.primal_tol)
        iterations += int(info["iterations"])
        if flag != 1 or not math.isfinite(x @ x):
            return None, None, None, iterations, self._no_active
        f, vdot = x[:self.nf].copy(), x[self.nf:].copy()
        return f, vdot, red.joint_torques(f, vdot), iterations, self._no_active

    def _unconstrained(self, red: ReducedQp) -> np.ndarray | None:
        """The minimiser of the reduced cost with the swing foot's forces at 0, if it is
        within the force bounds (else None)."""
        mode = red.terms.mode
        free = mode.free
        _, f_free, info = lapack.dposv(red.H[free, free], red.g[free])
        if info != 0:
            return None
        f = np.zeros(self.nf)
        np.negative(f_free, out=f[free])
        if np.logical_or.reduce(f < mode.lo_tol) or np.logical_or.reduce(f > mode.hi_tol):
            return None  # (`any` through its ufunc: no Python frame per call)
        return f

    def _feasible(self, f: np.ndarray, tau_j: np.ndarray) -> bool:
        """Whether the friction rows and the torque limits hold (within the tolerance)."""
        return (np.maximum.reduce(self._A_friction.dot(f)) <= self._tol
                and np.maximum.reduce(np.abs(tau_j) - self._limits) <= self._tol)

    def _daqp(self, red: ReducedQp, rows: np.ndarray, warm: np.ndarray):
        """DAQP on the bounds and the rows `rows`, those in `warm` starting active:
        (f~, multipliers of the rows, iterations), f~ None on failure."""
        mode = red.terms.mode
        nb = len(mode.x_lo)
        if len(rows):
            friction, joints = rows[rows < self._nfr], rows[rows >= self._nfr] - self._nfr
            T, t0 = red.torque_rows(joints)
            limits = self._limits[joints]
            A = np.vstack([self._A_friction[friction], T])
            upper = np.concatenate([mode.x_hi, np.zeros(len(friction)), t0 + limits])
            lower = np.concatenate([mode.x_lo, np.full(len(friction), -DAQP_INF), t0 - limits])
            warm_rows = self._warm_flags[rows.size] if rows is warm else np.where(
                np.isin(rows, warm), _ACTIVE, 0).astype(np.int32)
            sense = np.concatenate([mode.sense, warm_rows])
        else:
            A, upper, lower, sense = self._no_rows, mode.x_hi, mode.x_lo, mode.sense
        f, _, flag, info = daqp.solve(red.H, red.g, A, upper, lower, sense,
                                      iter_limit=self._max_iter,
                                      primal_tol=self.config.primal_tol)
        if flag != 1 or not math.isfinite(f.dot(f)):
            return None, None, int(info["iterations"])
        return f, info["lam"][nb:], int(info["iterations"])

    def solution(self, terms: QpTerms, f: np.ndarray | None, vdot: np.ndarray | None,
                 tau_j: np.ndarray | None, iterations: int,
                 active: np.ndarray | None = None) -> WbcSolution:
        """Torques of a solve, or gravity compensation when it failed (f None)."""
        success = f is not None
        if not success:
            f, vdot, tau_j = np.zeros(self.nf), np.zeros(self.nv), terms.h[self.robot.joint_v]
        tau = tau_j.take(self._to_actuators)
        np.maximum(tau, self._neg_limits, out=tau)
        np.minimum(tau, self.robot.effort_limits, out=tau)
        return WbcSolution(tau, vdot, (f * self.f_scale).reshape(-1, 3), success, iterations,
                           self._no_active if active is None else active)

    # -- the full problem, for tests and solver comparisons --------------------------------

    def dense(self, t: QpTerms) -> QpData:
        """The full QP (dense, n = nf + nv variables) with every friction and torque row."""
        nf, n, nv, mode = self.nf, self.n, self.nv, t.mode
        m = mode.m
        U, b_U, W = t.E[m:], t.eb[m:], 1.0 / mode.W_inv
        P = np.zeros((n, n))
        P[:nf, :nf] = t.P_ff
        P[nf:, nf:] = np.diag(mode.d) + U.T @ (W[:, None] * U)
        q = np.concatenate([t.q_f, t.q_d - (W * b_U) @ U])
        A_eq = np.zeros((m, n))
        j = self.robot.joint_v
        A_eq[:6, :nf] = -t.JcT[self.robot.base_v]
        A_eq[:, nf:] = t.E[:m]
        A_tau = np.hstack([-t.JcT[j], t.M[j]])[self._to_actuators]
        A_in = np.vstack([np.hstack([self._A_friction, np.zeros((self._nfr, nv))]), A_tau])
        h_a = t.h[j][self._to_actuators]
        limits = self.robot.effort_limits
        l_in = np.concatenate([np.full(self._nfr, -DAQP_INF), -limits - h_a])
        u_in = np.concatenate([np.zeros(self._nfr), limits - h_a])
        return QpData(P, q, A_eq, t.eb[:m].copy(), mode.x_lo, mode.x_hi, A_in, l_in, u_in)
