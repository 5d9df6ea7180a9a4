"""Task-space PD laws that turn pose references into the accelerations the QP tracks.

World frame; spatial accelerations stack [angular; linear].
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
from pydrake.math import RotationMatrix

from drake_dcm.robot.plant import SIDES
from drake_dcm.wbc.config import WbcConfig
from drake_dcm.wbc.kinematics import WbcKinematics
from drake_dcm.wbc.qp import WbcCommand


@dc.dataclass
class FootTarget:
    """Desired sole pose and its rates, world frame (m, m/s, m/s^2; R_WS, rad/s, rad/s^2)."""

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    R: np.ndarray
    w: np.ndarray = dc.field(default_factory=lambda: np.zeros(3))
    alpha: np.ndarray = dc.field(default_factory=lambda: np.zeros(3))


@dc.dataclass
class WbcReference:
    """What the controller is asked for at one tick.

    `ldot_d` (N) comes from the DCM tracker; `contact[side]` from the contact
    sequencer, which also gives `swing[side]` for feet in the air. Pelvis and
    torso keep `R_pelvis`/`R_torso`; joints are regularised towards `q_joints`
    (nu,) in actuator order.
    """

    ldot_d: np.ndarray
    contact: dict[str, bool]
    swing: dict[str, FootTarget]
    R_pelvis: np.ndarray
    R_torso: np.ndarray
    q_joints: np.ndarray


def rotation_error(R_d: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rotation vector (rad, world frame) taking R to R_d: log(R_d R')."""
    E = R_d @ R.T
    v = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])  # sin(a) axis
    s = math.sqrt(v @ v)
    angle = math.atan2(s, 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0))
    if s < 1e-9:
        if angle < 1.0:
            return v  # small rotation
        aa = RotationMatrix(E).ToAngleAxis()  # a half turn: the axis is not in the skew part
        return aa.angle() * aa.axis()
    return (angle / s) * v


def make_command(kin: WbcKinematics, ref: WbcReference, config: WbcConfig,
                 actuated_q: np.ndarray, actuated_v: np.ndarray) -> WbcCommand:
    """PD laws for every task (note section 10) -> the QP's `WbcCommand`."""
    c = config
    foot_acc = {}
    for side in SIDES:
        if ref.contact[side]:
            foot_acc[side] = np.zeros(6)
            continue
        target, foot = ref.swing[side], kin.feet[side]
        acc = np.empty(6)
        acc[:3] = (target.alpha + c.swing_kp * rotation_error(target.R, foot.R)
                   + c.swing_kd * (target.w - foot.V[:3]))
        acc[3:] = target.a + c.swing_kp * (target.p - foot.p) + c.swing_kd * (target.v - foot.V[3:])
        foot_acc[side] = acc
    pelvis = c.pelvis_kp * rotation_error(ref.R_pelvis, kin.R_pelvis) - c.pelvis_kd * kin.v[:3]
    torso = c.torso_kp * rotation_error(ref.R_torso, kin.R_torso) - c.torso_kd * kin.w_torso
    joints = (c.posture_kp * (ref.q_joints - kin.q[actuated_q])
              - c.posture_kd * kin.v[actuated_v])
    return WbcCommand(
        ldot_d=ref.ldot_d,
        kdot_d=-c.angular_momentum_damping * kin.k_com,
        contact=ref.contact,
        foot_acc_d=foot_acc,
        pelvis_acc_d=pelvis,
        torso_acc_d=torso,
        joint_acc_d=joints,
    )
