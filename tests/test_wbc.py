"""The inverse-dynamics WBC on its own (standing forces, torque limits, task tracking)."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_dcm.robot import PlantConfig, RobotConfig, add_robot_plant, nominal_posture
from drake_dcm.robot.config import REPO_ROOT
from drake_dcm.validation import ConfigError
from drake_dcm.wbc.config import WbcConfig
from drake_dcm.wbc.controller import WholeBodyControl
from drake_dcm.wbc.kinematics import skew
from drake_dcm.wbc.tasks import FootTarget, WbcReference, make_command


@pytest.fixture(scope="module")
def rig():
    builder = DiagramBuilder()
    rp = add_robot_plant(builder, RobotConfig(), PlantConfig())
    diagram = builder.Build()
    robot = rp.robot
    return diagram, rp.plant, robot, nominal_posture(robot), WholeBodyControl(robot, WbcConfig())


def _x(q, v):
    return np.concatenate([q, v])


def _standing_ref(robot, q, ldot=(0.0, 0.0, 0.0)):
    return WbcReference(ldot_d=np.asarray(ldot, dtype=float),
                        contact={"left": True, "right": True}, swing={}, R_pelvis=np.eye(3),
                        R_torso=np.eye(3), q_joints=q[robot.joint_q])


def test_standing_forces_balance_gravity(rig):
    _, _, robot, q, wbc = rig
    solution, _ = wbc.compute(_x(q, np.zeros(robot.nv)), _standing_ref(robot, q))
    assert solution.success
    total = solution.forces.sum(axis=0)
    np.testing.assert_allclose(total, [0.0, 0.0, robot.mass * 9.81], atol=0.05)
    assert np.all(solution.forces[:, 2] >= -1e-6)
    assert np.all(np.abs(solution.tau) <= robot.effort_limits + 1e-9)
    # Both feet carry weight, about evenly in the symmetric posture.
    left, right = solution.forces[:4, 2].sum(), solution.forces[4:, 2].sum()
    assert abs(left - right) < 0.02 * robot.mass * 9.81


def test_standing_torques_within_limits_with_velocities(rig):
    _, _, robot, q, wbc = rig
    rng = np.random.default_rng(3)
    for _ in range(20):
        v = rng.normal(size=robot.nv) * 0.2
        solution, _ = wbc.compute(_x(q, v), _standing_ref(robot, q, rng.normal(size=3) * 30))
        assert solution.success
        assert np.all(np.abs(solution.tau) <= robot.effort_limits + 1e-9)
        f = solution.forces
        mu = wbc.config.mu / np.sqrt(2)
        assert np.all(np.abs(f[:, :2]) <= mu * f[:, 2:3] + 1e-6)


def _step_plant(diagram, plant, q, v, tau, steps: int = 1):
    """Hold torques tau from (q, v) for `steps` discrete steps.

    Returns plant contexts before and after the last step.
    """
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, q)
    plant.SetVelocities(plant_context, v)
    plant.get_actuation_input_port().FixValue(plant_context, tau)
    simulator = Simulator(diagram, context)
    simulator.Initialize()
    before = plant.CreateDefaultContext()
    for k in range(1, steps + 1):
        plant.SetPositionsAndVelocities(before, plant.GetPositionsAndVelocities(plant_context))
        simulator.AdvanceTo(k * plant.time_step())  # runs the step at (k - 1) dt
    return before, plant_context


@pytest.fixture(scope="module")
def settled():
    """(q, v) after standing 0.5 s in closed loop: the contact forces carry the weight."""
    from drake_dcm.diagram import build_diagram
    from drake_dcm.footsteps import FootstepPlan, PlanConfig
    from drake_dcm.runner import simulate
    from drake_dcm.scenario import SimulationScenario

    scenario = SimulationScenario(name="settle", plan=PlanConfig(
        footsteps=FootstepPlan(initial_double_support_duration=1.0)))
    scenario.mpc.enabled = False  # standing: fixed (empty) plan
    scenario.run.duration = 0.5
    diagram, handles = build_diagram(scenario)
    result = simulate(diagram, handles, progress=False)
    x = handles.plant.GetPositionsAndVelocities(
        handles.plant.GetMyContextFromRoot(result["context"]))
    return x[:handles.robot.nq], x[handles.robot.nq:]


def test_momentum_rate_realised_by_the_plant(rig, settled):
    """The commanded momentum rate, realised once the compliant contact has caught up.

    The SAP contact has a 2 ms relaxation time (models/README.md), so in the
    first 1 ms step the contact forces lag (about 70 % of the change); from the
    third step on the plant's momentum rate matches ldot_d.
    """
    diagram, plant, robot, _, wbc = rig
    q, v = settled
    ldot_d = np.array([25.0, -40.0, 15.0])
    solution, _ = wbc.compute(_x(q, v), _standing_ref(robot, q, ldot_d))
    assert solution.success
    before, after = _step_plant(diagram, plant, q, v, solution.tau, steps=3)
    dt = plant.time_step()
    l0 = plant.CalcSpatialMomentumInWorldAboutPoint(before, np.zeros(3)).translational()
    l1 = plant.CalcSpatialMomentumInWorldAboutPoint(after, np.zeros(3)).translational()
    np.testing.assert_allclose((l1 - l0) / dt, ldot_d, atol=1.5)


@pytest.fixture(scope="module")
def mid_swing():
    """(q, v, ldot_d) at 1.5 s of walk_fixed: mid single support, left foot swinging."""
    from drake_dcm.diagram import build_diagram
    from drake_dcm.runner import simulate
    from drake_dcm.scenario import load_simulation_scenario

    scenario = load_simulation_scenario(REPO_ROOT / "diagrams" / "walk_fixed.yaml")
    scenario.run.duration = 1.5
    diagram, handles = build_diagram(scenario)
    result = simulate(diagram, handles, progress=False)
    root = result["context"]
    x = handles.plant.GetPositionsAndVelocities(handles.plant.GetMyContextFromRoot(root))
    ldot = handles.loggers["ldot_d"].FindLog(root).data()[:, -1]
    contact = handles.sequencer.contact_state(handles.sequencer.GetMyContextFromRoot(root))
    assert contact.contact == {"left": False, "right": True}
    return x[:handles.robot.nq], x[handles.robot.nq:], ldot


def test_swing_foot_acceleration_realised_in_one_step(rig, mid_swing):
    """In mid single support, one plant step realises the swing-foot acceleration the QP planned.

    The stance contact is settled, so the plant's step matches the QP's
    prediction; the prediction is close to the command (the task is soft).
    """
    diagram, plant, robot, q0, wbc = rig
    q, v, ldot = mid_swing
    kin = wbc.evaluator.evaluate(wbc.evaluator.at_state(_x(q, v)))
    foot = kin.feet["left"]
    ref = WbcReference(ldot, {"left": False, "right": True},
                       {"left": FootTarget(foot.p, foot.R, foot.V * [0, 0, 0, 1, 1, 1])},
                       np.eye(3), np.eye(3), q0[robot.joint_q])
    base = make_command(robot, kin, ref, wbc.config)
    a_d = np.array([0.0, 0.0, 0.0, 1.5, -0.5, 2.0])  # [angular; linear] of the left sole
    cmd = dc.replace(base, foot_acc_d={"left": a_d})
    solution = wbc.qp.solve(kin, cmd)
    assert solution.success
    before, after = _step_plant(diagram, plant, q, v, solution.tau)
    frame = robot.sole_frame("left")
    v0 = frame.CalcSpatialVelocityInWorld(before)
    v1 = frame.CalcSpatialVelocityInWorld(after)
    dt = plant.time_step()
    realised = np.concatenate([v1.rotational() - v0.rotational(),
                               v1.translational() - v0.translational()]) / dt
    predicted = foot.J @ solution.vdot + foot.Jdot_v  # what the QP planned
    np.testing.assert_allclose(realised, predicted, atol=0.03)
    # The swing task is soft: the QP trades 10 % of it against the other tasks.
    np.testing.assert_allclose(predicted, a_d, atol=0.25)


def test_contact_jacobian_matches_drake(rig):
    _, plant, robot, q, wbc = rig
    from pydrake.multibody.tree import JacobianWrtVariable

    q = q.copy()
    q[robot.joint_q] += 0.1 * np.random.default_rng(0).normal(size=robot.nu)
    ctx = wbc.evaluator.at_state(_x(q, np.zeros(robot.nv)))
    kin = wbc.evaluator.evaluate(ctx)
    cmd = make_command(robot, kin, _standing_ref(robot, q), wbc.config)
    JcT = wbc.qp.terms(kin, cmd).JcT / wbc.qp.f_scale
    world = plant.world_frame()
    J = np.vstack([plant.CalcJacobianTranslationalVelocity(
        ctx, JacobianWrtVariable.kV, robot.sole_frame(side), robot.corners[side].T, world, world)
        for side in ("left", "right")])
    np.testing.assert_allclose(JcT, J.T, atol=1e-12)
    h = plant.CalcBiasTerm(ctx) - plant.CalcGravityGeneralizedForces(ctx)
    np.testing.assert_allclose(kin.h, h, atol=1e-9)


def test_kinematics_match_drake(rig):
    _, plant, robot, q, wbc = rig
    rng = np.random.default_rng(5)
    q = q.copy()
    q[:4] = [0.9, 0.1, -0.2, 0.3]  # a tilted pelvis, unnormalised quaternion
    q[robot.joint_q] += 0.1 * rng.normal(size=robot.nu)
    ctx = wbc.evaluator.at_state(_x(q, rng.normal(size=robot.nv)))
    kin = wbc.evaluator.evaluate(ctx)
    X_pelvis = plant.EvalBodyPoseInWorld(ctx, robot.pelvis)
    np.testing.assert_allclose(kin.R_pelvis, X_pelvis.rotation().matrix(), atol=1e-12)
    np.testing.assert_allclose(kin.p_pelvis, X_pelvis.translation(), atol=1e-12)
    for side in ("left", "right"):
        X = robot.sole_frame(side).CalcPoseInWorld(ctx)
        np.testing.assert_allclose(kin.feet[side].R, X.rotation().matrix(), atol=1e-12)
        corners = kin.corners[:4] if side == "left" else kin.corners[4:]
        np.testing.assert_allclose(corners, (X @ robot.corners[side].T).T, atol=1e-12)
    np.testing.assert_allclose(kin.r_corners + np.repeat([kin.feet[s].p for s in ("left", "right")],
                                                         4, axis=0), kin.corners, atol=1e-12)
    # the QP's lever arms: the corner offsets, then the corners relative to the CoM
    com = plant.CalcCenterOfMassPositionInWorld(ctx)
    np.testing.assert_array_equal(kin.arms[:8], kin.r_corners)
    np.testing.assert_allclose(kin.arms[8:], kin.corners - com, atol=1e-12)


def test_wbc_system_kinematics_output(rig):
    """The WBC system's "kinematics" output is the bundle of its state input."""
    from drake_dcm.systems.wbc import WholeBodyController

    _, _, robot, q, wbc = rig
    system = WholeBodyController(robot, WbcConfig(), q, 1e-3)
    context = system.CreateDefaultContext()
    x = _x(q, np.random.default_rng(2).normal(size=robot.nv) * 0.1)
    system.GetInputPort("state").FixValue(context, x)
    kin = system.GetOutputPort("kinematics").Eval(context)
    expected = wbc.evaluator.evaluate(wbc.evaluator.at_state(x))
    np.testing.assert_allclose(kin.M, expected.M, atol=1e-12)
    np.testing.assert_allclose(kin.J_feet, expected.J_feet, atol=1e-12)
    np.testing.assert_allclose(kin.com_vel, expected.com_vel, atol=1e-12)
    assert system.GetOutputPort("kinematics").Eval(context) is kin  # cached


def test_skew():
    a, b = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.2, -1.0])
    np.testing.assert_allclose(skew(a) @ b, np.cross(a, b))


def test_solver_failure_falls_back(rig):
    _, _, robot, q, _ = rig
    wbc = WholeBodyControl(robot, WbcConfig(max_normal_force=1.0))  # cannot carry the weight
    ref = _standing_ref(robot, q)
    solution, _ = wbc.compute(_x(q, np.zeros(robot.nv)), ref)
    # The momentum task is soft, so the QP stays feasible; the forces are capped.
    assert solution.success
    assert np.all(solution.forces[:, 2] <= 1.0 + 1e-6)
    infeasible = WholeBodyControl(robot, WbcConfig(min_normal_force=50.0, max_normal_force=51.0))
    ref.contact = {"left": True, "right": True}
    kin = infeasible.evaluator.evaluate(infeasible.evaluator.at_state(_x(q, np.zeros(robot.nv))))
    terms = infeasible.qp.terms(kin, make_command(robot, kin, ref, infeasible.config))
    sol = infeasible.qp.solution(terms, None, None, None, 0)
    assert not sol.success
    assert np.all(np.isfinite(sol.tau))
    np.testing.assert_allclose(sol.tau, np.clip(kin.h[robot.actuated_v], -robot.effort_limits,
                                                robot.effort_limits))


@given(st.sampled_from(["mu", "w_linear_momentum", "max_normal_force", "primal_tol"]),
       st.floats(allow_nan=True, allow_infinity=True))
def test_config_rejects_out_of_range(field, value):
    config = WbcConfig(**{field: value})
    limits = {"mu": (0.0, 2.0), "w_linear_momentum": (0.0, 1e6),
              "max_normal_force": (0.0, 1e5), "primal_tol": (1e-12, 1e-2)}
    lo, hi = limits[field]
    ok = np.isfinite(value) and lo < value <= hi if field in ("mu", "max_normal_force") else (
        np.isfinite(value) and lo <= value <= hi)
    if ok:
        config.validate()
    else:
        with pytest.raises(ConfigError, match=field):
            config.validate()


def _cost(data, x):
    return 0.5 * x @ data.P @ x + data.q @ x


def _clarabel_optimum(qp, data):
    """Clarabel's optimum of the full WBC problem `data` (`WbcQp.dense`)."""
    from pydrake.solvers import ClarabelSolver, MathematicalProgram

    from drake_dcm.wbc.qp import DAQP_INF

    prog = MathematicalProgram()
    xv = prog.NewContinuousVariables(qp.n)
    prog.AddQuadraticCost(data.P, data.q, xv, is_convex=True)
    prog.AddLinearEqualityConstraint(data.A_eq, data.b_eq, xv)
    lo, hi = data.x_lo.copy(), data.x_hi.copy()
    lo[lo <= -DAQP_INF], hi[hi >= DAQP_INF] = -np.inf, np.inf
    prog.AddBoundingBoxConstraint(lo, hi, xv[:qp.nf])
    l_in = data.l_in.copy()
    l_in[l_in <= -DAQP_INF] = -np.inf
    prog.AddLinearConstraint(data.A_in, l_in, data.u_in, xv)
    result = ClarabelSolver().Solve(prog)
    assert result.is_success()
    return result.GetSolution(xv)


def test_reduced_qp_matches_full_qp(rig):
    """Eliminating vdot (KKT) and solving for the forces gives the full QP's optimum."""


    _, _, robot, q, wbc = rig
    rng = np.random.default_rng(7)
    qp = wbc.qp
    for contact in ({"left": True, "right": True}, {"left": True, "right": False}):
        v = rng.normal(size=robot.nv) * 0.1
        kin = wbc.evaluator.evaluate(wbc.evaluator.at_state(_x(q, v)))
        foot = kin.feet["right"]
        ref = WbcReference(rng.normal(size=3) * 40, contact,
                           {"right": FootTarget(foot.p + np.array([0.02, 0, 0.03]), foot.R)},
                           np.eye(3), np.eye(3), q[robot.joint_q])
        terms = qp.terms(kin, make_command(robot, kin, ref, wbc.config))
        data = qp.dense(terms)
        x, _ = qp.solve_terms(terms)
        assert _cost(data, x) == pytest.approx(_cost(data, _clarabel_optimum(qp, data)),
                                               rel=1e-6, abs=1e-6)
        np.testing.assert_allclose(data.A_eq @ x, data.b_eq, atol=1e-7)


@given(st.lists(st.floats(-3.1, 3.1), min_size=6, max_size=6))
def test_rotation_error_matches_drake(angles):
    from pydrake.math import RollPitchYaw, RotationMatrix

    from drake_dcm.wbc.tasks import rotation_error

    R_d = RotationMatrix(RollPitchYaw(angles[:3])).matrix()
    R = RotationMatrix(RollPitchYaw(angles[3:])).matrix()
    aa = RotationMatrix(R_d @ R.T).ToAngleAxis()
    expected = aa.angle() * aa.axis()
    if aa.angle() < 3.1:  # near a half turn the sign of the axis is arbitrary
        np.testing.assert_allclose(rotation_error(R_d, R), expected, atol=1e-8)


def test_torque_rows_that_bind_the_forces_alone_fall_to_the_full_qp(rig):
    """A double-support tick of a pushed fast walk (fig9_recovery's WBC, fig7's pace, 250 N
    forward): with the accelerations held at their best for the forces, no force keeps every
    torque within its limit, so the reduced problem is infeasible; the full problem (the
    accelerations free) is solved instead, and its optimum is Clarabel's."""

    from drake_dcm.scenario import load_simulation_scenario

    _, _, robot, _, _ = rig
    case = np.load(REPO_ROOT / "tests" / "data" / "wbc_double_support_torque_bound.npz")
    config = load_simulation_scenario(REPO_ROOT / "diagrams" / "fig9_recovery.yaml").control.wbc
    wbc = WholeBodyControl(robot, config)
    qp = wbc.qp
    ref = WbcReference(case["ldot_d"], dict(zip(("left", "right"), map(bool, case["contact"]),
                                                strict=True)),
                       {}, case["R_pelvis"], case["R_torso"], case["q_joints"])
    kin = wbc.evaluator.evaluate(wbc.evaluator.at_state(case["x"]))
    terms = qp.terms(kin, make_command(robot, kin, ref, config))
    f, _, _ = qp._daqp(qp.reduce(terms), qp._all_rows, case["active"])
    assert f is None  # the reduced problem with every row has no solution
    solution = wbc.solve(kin, ref, case["active"])
    assert solution.success
    assert np.all(np.abs(solution.tau) <= robot.effort_limits + 1e-6)
    data = qp.dense(terms)
    x = np.concatenate([solution.forces.reshape(-1) / qp.f_scale, solution.vdot])
    assert _cost(data, x) == pytest.approx(_cost(data, _clarabel_optimum(qp, data)),
                                           rel=1e-6, abs=1e-6)


def test_swinging_legs_posture_weight_bends_a_straight_knee(rig):
    """At a straight knee (0 rad, its limit) the swing foot's task cannot bend it (the leg's
    Jacobian has lost the direction along the leg); the swinging leg's posture weight pulls it
    towards the nominal bend, and only the swinging leg's joints weigh more."""
    _, _, robot, q0, default = rig
    q = q0.copy()
    for name in ("r_hip_pitch", "r_knee", "r_ankle_pitch"):
        q[robot.joint_q_index(name)] = 0.0
    knee = robot.plant.GetJointByName("r_knee").velocity_start()
    weighted = WholeBodyControl(robot, WbcConfig(w_posture_swing_leg=0.1))
    contact = {"left": True, "right": False}
    knee_acc = []
    for wbc in (default, weighted):
        kin = wbc.evaluator.evaluate(wbc.evaluator.at_state(_x(q, np.zeros(robot.nv))))
        foot = kin.foot("right")
        ref = WbcReference(np.zeros(3), contact,
                           {"right": FootTarget(foot.p + np.array([0.0, 0.0, 0.03]), foot.R)},
                           np.eye(3), np.eye(3), q0[robot.joint_q])
        solution = wbc.solve(kin, ref)
        assert solution.success
        knee_acc.append(solution.vdot[knee])
    assert knee_acc[1] > 3.0 * knee_acc[0] > 0.0  # rad/s^2 of flexion (17.6 and 73 today)
    base = default.qp._mode((True, False)).d
    mode = weighted.qp._mode((True, False)).d
    changed = np.flatnonzero(mode != base)
    right_leg = [robot.plant.GetJointByName(name).velocity_start()
                 for name in ("r_hip_yaw", "r_hip_roll", "r_hip_pitch", "r_knee",
                              "r_ankle_pitch", "r_ankle_roll")]
    assert sorted(changed) == sorted(right_leg)
    np.testing.assert_array_equal(weighted.qp._mode((True, True)).d, base)
