"""Task-space PD laws that turn pose references into the accelerations the QP tracks.

World frame; spatial accelerations stack [angular; linear].
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
from pydrake.math import RotationMatrix

from drake_dcm.geometry import SIDES, plant_gravity
from drake_dcm.robot.plant import RobotModel
from drake_dcm.wbc.cmp import cmp_momentum_rate
from drake_dcm.wbc.config import WbcConfig
from drake_dcm.wbc.kinematics import WbcKinematics
from drake_dcm.wbc.qp import WbcCommand
from drake_dcm.wbc.swing import SwingTrajectory


@dc.dataclass(slots=True)
class FootTarget:
    """Desired sole pose and its rates, world frame: position p (m), R_WS, spatial velocity V
    and acceleration A, [angular; linear] (rad/s, m/s; rad/s^2, m/s^2)."""

    p: np.ndarray
    R: np.ndarray
    V: np.ndarray = dc.field(default_factory=lambda: np.zeros(6))
    A: np.ndarray = dc.field(default_factory=lambda: np.zeros(6))


@dc.dataclass
class WbcReference:
    """What the controller is asked for at one tick.

    `ldot_d` (N) comes from the DCM tracker; `contact[side]` from the contact
    sequencer, whose swing trajectory gives `swing[side]` for feet in the air.
    Pelvis and torso keep `R_pelvis`/`R_torso`; joints are regularised
    towards `q_joints`, the joint positions q[joint_q] (rad, in velocity order
    v[joint_v], `RobotModel`).
    """

    ldot_d: np.ndarray
    contact: dict[str, bool]
    swing: dict[str, FootTarget]
    R_pelvis: np.ndarray
    R_torso: np.ndarray
    q_joints: np.ndarray


def rotation_error(R_d: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rotation vector (rad, world frame) taking R to R_d: log(R_d R')."""
    return np.array(rotation_vector(R_d, R))


def rotation_vector(R_d: np.ndarray, R: np.ndarray) -> tuple[float, float, float]:
    """`rotation_error` as three floats."""
    E = R_d.dot(R.T)
    (e00, e01, e02), (e10, e11, e12), (e20, e21, e22) = E.tolist()
    x, y, z = 0.5 * (e21 - e12), 0.5 * (e02 - e20), 0.5 * (e10 - e01)  # sin(angle) axis
    s = math.sqrt(x * x + y * y + z * z)
    angle = math.atan2(s, 0.5 * (e00 + e11 + e22 - 1.0))
    if s < 1e-9:
        if angle < 1.0:
            return x, y, z  # small rotation
        aa = RotationMatrix(E).ToAngleAxis()  # a half turn: the axis is not in the skew part
        return tuple((aa.angle() * aa.axis()).tolist())
    k = angle / s
    return k * x, k * y, k * z


def _pd(kp: float, error: tuple[float, float, float], kd: float,
        rate: np.ndarray) -> tuple[float, float, float]:
    """kp error - kd rate of 3-vectors, in floats (cheaper than numpy at this size)."""
    (ex, ey, ez), (rx, ry, rz) = error, rate.tolist()
    return kp * ex - kd * rx, kp * ey - kd * ry, kp * ez - kd * rz


def swing_target(swing: SwingTrajectory, t: float, dt: float) -> FootTarget:
    """The swing trajectory's desired sole pose and rates at time t (s), from its table every
    dt (s) (the control ticks)."""
    table, k = swing.table(dt, t)
    return FootTarget(table.p[k], table.R[k], table.V[k], table.A[k])


def stance_corners(kin: WbcKinematics, contact: dict[str, bool]) -> np.ndarray:
    """(n, 3) world positions (m) of the stance feet's sole corners."""
    per_foot = len(kin.corners) // len(SIDES)
    return np.concatenate([kin.corners[j * per_foot:(j + 1) * per_foot]
                           for j, side in enumerate(SIDES) if contact[side]])


def away_from_swing(kin: WbcKinematics, contact: dict[str, bool]) -> np.ndarray | None:
    """(2,) unit vector along the stance sole's lateral axis, away from the swinging foot (None
    unless exactly one foot is in contact: no foot swings)."""
    stance = [side for side in SIDES if contact[side]]
    if len(stance) != 1:
        return None
    foot = kin.foot(stance[0])
    swing = kin.foot(next(side for side in SIDES if not contact[side]))
    lateral = foot.R[:2, 1] / np.hypot(*foot.R[:2, 1])
    return -lateral if float((swing.p[:2] - foot.p[:2]) @ lateral) > 0.0 else lateral


def make_command(robot: RobotModel, kin: WbcKinematics, ref: WbcReference,
                 config: WbcConfig) -> WbcCommand:
    """PD laws for every task (note section 10) -> the QP's `WbcCommand`."""
    c = config
    foot_acc = {}
    for side, target in ref.swing.items():
        if ref.contact[side]:
            continue
        foot = kin.foot(side)
        acc = target.V - foot.V
        acc *= c.swing_kd
        acc += target.A
        pose = np.array([*rotation_vector(target.R, foot.R), *(target.p - foot.p).tolist()])
        pose *= c.swing_kp
        acc += pose
        foot_acc[side] = acc
    vdot_d = np.zeros(len(kin.v))  # the pelvis angular acceleration is vdot[0:3]
    vdot_d[:3] = _pd(c.pelvis_kp, rotation_vector(ref.R_pelvis, kin.R_pelvis), c.pelvis_kd,
                     kin.v[:3])
    joints = vdot_d[robot.joint_v]
    np.subtract(ref.q_joints, kin.q[robot.joint_q], out=joints)
    joints *= c.posture_kp
    joints -= c.posture_kd * kin.v[robot.joint_v]
    kdot_d = -c.angular_momentum_damping * kin.k_com
    gain = 1.0
    if c.cmp_max_offset > 0.0 and any(ref.contact.values()):
        kdot_d[:2], bound = cmp_momentum_rate(
            kin.com, ref.ldot_d, robot.mass, plant_gravity(robot.plant),
            stance_corners(kin, ref.contact), kin.k_com,
            c.angular_momentum_damping, c.cmp_max_offset, c.cmp_max_momentum,
            -rotation_error(ref.R_torso, kin.R_torso), c.cmp_max_lean,
            away_from_swing(kin, ref.contact))
        if bound:
            gain = c.cmp_momentum_gain
    return WbcCommand(
        ldot_d=ref.ldot_d,
        kdot_d=kdot_d,
        contact=ref.contact,
        foot_acc_d=foot_acc,
        torso_acc_d=np.array(_pd(c.torso_kp, rotation_vector(ref.R_torso, kin.R_torso),
                                 c.torso_kd, kin.w_torso)),
        vdot_d=vdot_d,
        momentum_gain=gain,
    )
