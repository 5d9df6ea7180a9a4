"""The angular momentum (CMP) strategy: hull, closest polygon point, momentum rate, QP gain."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.systems.framework import DiagramBuilder

from drake_dcm.geometry import convex_hull, polygon_halfplanes
from drake_dcm.robot import PlantConfig, RobotConfig, add_robot_plant, nominal_posture
from drake_dcm.validation import ConfigError
from drake_dcm.wbc.cmp import closest_in_polygon, cmp_momentum_rate, zero_moment_point
from drake_dcm.wbc.config import WbcConfig
from drake_dcm.wbc.controller import WholeBodyControl
from drake_dcm.wbc.tasks import FootTarget, WbcReference, make_command

SOLE = np.array([[0.525, -0.05, 0.0], [0.525, -0.19, 0.0], [0.275, -0.05, 0.0],
                 [0.275, -0.19, 0.0]])  # a 0.25 x 0.14 m sole centred at (0.4, -0.12)
M, G = 77.5, 9.81
UP = np.array([0.0, 0.0, M * G])  # N: the weight's contact force


def test_hull_of_a_rectangle_with_inner_points_is_its_corners_counter_clockwise():
    inner = np.array([[0.4, -0.12, 0.0], [0.45, -0.1, 0.0]])
    hull = convex_hull(np.vstack([SOLE, inner]))
    assert len(hull) == 4
    assert {tuple(v) for v in hull.round(9)} == {tuple(v) for v in SOLE[:, :2].round(9)}
    area = 0.5 * sum(hull[i - 1, 0] * hull[i, 1] - hull[i, 0] * hull[i - 1, 1]
                     for i in range(len(hull)))
    assert area == pytest.approx(0.25 * 0.14)  # positive: counter-clockwise


@settings(max_examples=60, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-0.5, 0.5))
def test_closest_point_matches_a_dense_search(x, y, yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, s], [-s, c]])
    two_feet = np.vstack([SOLE, SOLE + np.array([0.2, 0.3, 0.0])])[:, :2] @ rot
    A, b = polygon_halfplanes(convex_hull(two_feet))
    p = np.array([x, y])
    q = closest_in_polygon(p, A, b)
    assert (A @ q <= b + 1e-9).all()
    # every point of the polygon (convex combinations of its vertices) is at least as far
    rng = np.random.default_rng(0)
    w = rng.dirichlet(np.ones(len(two_feet)), size=4000)
    samples = np.vstack([w @ two_feet, two_feet])
    assert np.linalg.norm(q - p) <= np.min(np.linalg.norm(samples - p, axis=1)) + 1e-9


OUT = np.array([0.0, -1.0])  # away from a left swing foot


def rate(com, ldot, k=None, damping=2.0, max_offset=0.05, max_momentum=5.0, lean=None,
         outward=OUT):
    k = np.zeros(3) if k is None else k
    lean = np.zeros(3) if lean is None else lean
    return cmp_momentum_rate(com, ldot, M, G, SOLE, k, damping, max_offset, max_momentum, lean,
                             0.2, outward)


def test_damping_alone_while_the_cmp_and_the_cop_are_on_the_sole():
    com = np.array([0.42, -0.15, 0.92])
    ldot = M * (G / 0.92) * np.array([0.0, -0.03, 0.0])  # CMP 3 cm to the left of the CoM
    k = np.array([1.0, -0.5, 0.3])
    kdot, bound = rate(com, ldot, k)
    assert not bound
    np.testing.assert_allclose(kdot, -2.0 * k[:2])


def test_damping_is_limited_to_what_the_sole_allows():
    com = np.array([0.42, -0.17, 0.92])
    ldot = M * (G / 0.92) * np.array([0.0, 0.01, 0.0])  # CMP at y = -0.18, 1 cm inside
    force = ldot + UP
    p0 = zero_moment_point(com, force, 0.0)
    kdot, bound = rate(com, ldot, np.array([10.0, 0.0, 0.0]))  # damping: CoP 2.6 cm out
    assert bound
    cop = p0 + np.array([-kdot[1], kdot[0]]) / force[2]
    np.testing.assert_allclose(cop, [p0[0], -0.19], atol=1e-12)  # the sole's outer edge
    np.testing.assert_allclose(kdot, [-0.01 * force[2], 0.0], atol=1e-9)  # not -20


def test_rate_puts_the_cop_on_the_sole_and_keeps_the_cmp():
    com = np.array([0.42, -0.17, 0.92])
    ldot = M * (G / 0.92) * np.array([0.01, 0.06, 0.0])  # CMP at y = -0.23: 4 cm off the sole
    force = ldot + UP
    p0 = zero_moment_point(com, force, 0.0)
    assert p0[1] == pytest.approx(-0.23)
    kdot, bound = rate(com, ldot)
    assert bound
    # the CoP p that gives this rate with the force F: kdot = (p - p0) x F (x, y)
    p = p0 + np.array([-kdot[1], kdot[0]]) / force[2]
    np.testing.assert_allclose(p, [p0[0], -0.19], atol=1e-12)  # the sole's outer edge
    moment = np.cross(np.append(p, 0.0) - com, force)
    np.testing.assert_allclose(moment[:2], kdot, atol=1e-9)  # the contact wrench's moment
    assert kdot[0] > 0.0  # positive roll: the upper body leans towards the push
    # towards the swinging foot (a step catches it): only the damping
    kdot, bound = rate(com, ldot, np.array([1.0, 0.0, 0.0]), outward=-OUT)
    assert not bound
    np.testing.assert_allclose(kdot, [-2.0, 0.0])
    # in double support (no foot swings): in any direction
    np.testing.assert_allclose(rate(com, ldot, outward=None)[0], rate(com, ldot)[0])


def test_rate_is_capped_by_the_offset_and_the_momentum_bound():
    com = np.array([0.42, -0.17, 0.92])
    ldot = M * (G / 0.92) * np.array([0.0, 0.06, 0.0])
    force = ldot + UP
    capped, _ = rate(com, ldot, max_offset=0.01)
    np.testing.assert_allclose(capped, [0.01 * force[2], 0.0], atol=1e-9)
    half, _ = rate(com, ldot, np.array([2.5, 0.0, 0.0]), max_offset=0.01)
    np.testing.assert_allclose(half, 0.5 * capped)
    spent, bound = rate(com, ldot, np.array([6.0, 0.0, 0.0]), max_offset=0.01)
    assert not bound
    np.testing.assert_allclose(spent, [-12.0, 0.0])  # the damping: the lean comes back
    leant, bound = rate(com, ldot, np.array([1.0, 0.0, 0.0]), lean=np.array([0.21, -0.3, 0.0]))
    assert not bound
    np.testing.assert_allclose(leant, [-2.0, 0.0])
    sideways, bound = rate(com, ldot, lean=np.array([0.0, 0.3, 0.0]), max_offset=0.01)
    assert bound
    np.testing.assert_allclose(sideways, capped)  # a tilt about another axis does not count
    against, _ = rate(com, ldot, np.array([-3.0, 1.0, 0.0]), max_offset=0.01)
    np.testing.assert_allclose(against, capped)


@pytest.mark.parametrize("field,value", [("cmp_max_offset", -0.01), ("cmp_max_offset", 0.3),
                                         ("cmp_max_momentum", 0.0), ("cmp_max_lean", 1.5),
                                         ("cmp_momentum_gain", 0.5)])
def test_strategy_fields_are_validated(field, value):
    with pytest.raises(ConfigError, match=f"wbc.{field}"):
        WbcConfig(**{field: value}).validate()


def test_momentum_gain_weights_both_momentum_tasks_by_its_square():
    """The QP's force block with `momentum_gain` g is that of momentum weights x g^2."""
    builder = DiagramBuilder()
    robot = add_robot_plant(builder, RobotConfig(), PlantConfig()).robot
    q = nominal_posture(robot)
    base = WbcConfig()
    heavy = dc.replace(base, w_linear_momentum=9.0 * base.w_linear_momentum,
                       w_angular_momentum=9.0 * base.w_angular_momentum)
    wbc = WholeBodyControl(robot, base)
    kin = wbc.evaluator.evaluate(wbc.evaluator.at_state(np.concatenate([q, np.zeros(robot.nv)])))
    ref = WbcReference(ldot_d=np.array([20.0, -60.0, 5.0]), contact={"left": False, "right": True},
                       swing={"left": FootTarget(kin.feet["left"].p, kin.feet["left"].R)},
                       R_pelvis=np.eye(3), R_torso=np.eye(3), q_joints=q[robot.joint_q])
    cmd = make_command(robot, kin, ref, base)
    gained = wbc.qp.terms(kin, dc.replace(cmd, momentum_gain=3.0))
    weighted = WholeBodyControl(robot, heavy).qp.terms(kin, cmd)
    np.testing.assert_allclose(gained.P_ff, weighted.P_ff, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(gained.q_f, weighted.q_f, rtol=1e-12, atol=1e-9)
    plain = wbc.qp.terms(kin, cmd)
    assert not np.allclose(plain.P_ff, gained.P_ff)
