"""Estimator: CoM, CoM velocity and the time-varying DCM from the plant state (eq. 2)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from drake_dcm.footsteps import WalkConfig, generate_walk
from drake_dcm.reference import plan_reference
from drake_dcm.robot import PlantConfig, RobotConfig, add_robot_plant, nominal_posture
from drake_dcm.systems.estimator import StateEstimator, com_state, dcm_from_com, dcm_rate


@pytest.fixture(scope="module")
def robot():
    return add_robot_plant(DiagramBuilder(), RobotConfig(), PlantConfig()).robot


def test_com_state_of_a_translating_robot(robot):
    q = nominal_posture(robot)
    v = np.zeros(robot.nv)
    v[3:6] = [0.3, -0.1, 0.05]  # pure base translation: every body moves with it
    context = robot.plant.CreateDefaultContext()
    robot.plant.SetPositionsAndVelocities(context, np.concatenate([q, v]))
    com, com_vel = com_state(robot, context)
    np.testing.assert_allclose(com, [0.0, 0.0, 0.925], atol=1e-6)
    np.testing.assert_allclose(com_vel, [0.3, -0.1, 0.05], atol=1e-12)


def test_com_velocity_matches_finite_difference(robot):
    rng = np.random.default_rng(1)
    q = nominal_posture(robot)
    v = rng.normal(size=robot.nv) * 0.3
    plant = robot.plant
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.concatenate([q, v]))
    com, com_vel = com_state(robot, context)
    h = 1e-6
    plant.SetPositionsAndVelocities(context, np.concatenate([q, v]))
    qdot = plant.MapVelocityToQDot(context, v)
    plant.SetPositions(context, q + h * qdot)
    fd = (plant.CalcCenterOfMassPositionInWorld(context) - com) / h
    np.testing.assert_allclose(com_vel, fd, atol=1e-5)


def test_dcm_definition():
    np.testing.assert_allclose(dcm_from_com(np.array([0.1, 0.0, 0.9]), np.array([0.3, -0.6, 0.0]),
                                            3.0), [0.2, -0.2, 0.9])


def test_estimator_system_uses_reference_omega(robot):
    plan = generate_walk(WalkConfig(num_steps=2))
    ref = plan_reference(plan).dcm
    estimator = StateEstimator(robot, 1e-3)
    context = estimator.CreateDefaultContext()
    q = nominal_posture(robot)
    v = np.zeros(robot.nv)
    v[3] = 0.2
    estimator.GetInputPort("state").FixValue(context, np.concatenate([q, v]))
    estimator.GetInputPort("dcm_reference").FixValue(context, ref)
    context.SetTime(1.5)
    omega = ref.sample(1.5).omega
    assert omega == pytest.approx(math.sqrt(9.81 / 0.925))
    com = estimator.GetOutputPort("com").Eval(context)
    np.testing.assert_allclose(estimator.GetOutputPort("com_vel").Eval(context), [0.2, 0, 0],
                               atol=1e-12)
    np.testing.assert_allclose(estimator.GetOutputPort("dcm").Eval(context),
                               com + np.array([0.2, 0, 0]) / omega, atol=1e-9)


def test_dcm_rate_from_a_given_contact_force(robot):
    """With "contact_force" connected, xddot = f / m + g; unconnected, the measured (here: none,
    a robot in the air) force gives free fall."""
    from pydrake.multibody.plant import ContactResults

    ref = plan_reference(generate_walk(WalkConfig(num_steps=2))).dcm
    v = np.zeros(robot.nv)
    v[3:6] = [0.2, -0.1, 0.0]
    t = 1.5
    w = ref.sample(t)
    omega, omega_dot = float(w.omega), float(w.omega_dot)
    force = np.array([30.0, -20.0, robot.mass * 9.81])
    rates = []
    for given in (force, None):
        estimator = StateEstimator(robot, 1e-3)
        context = estimator.CreateDefaultContext()
        estimator.GetInputPort("state").FixValue(context, np.concatenate([nominal_posture(robot),
                                                                          v]))
        estimator.GetInputPort("dcm_reference").FixValue(context, ref)
        estimator.GetInputPort("contact_results").FixValue(context, ContactResults())
        if given is not None:
            estimator.GetInputPort("contact_force").FixValue(context, given)
        context.SetTime(t)
        rates.append(estimator.GetOutputPort("dcm_rate").Eval(context))
    com_vel = v[3:6]
    acc = force / robot.mass + [0.0, 0.0, -9.81]
    np.testing.assert_allclose(rates[0], dcm_rate(com_vel, acc, omega, omega_dot), atol=1e-9)
    np.testing.assert_allclose(rates[1], dcm_rate(com_vel, np.array([0.0, 0.0, -9.81]), omega,
                                                  omega_dot), atol=1e-9)


def test_estimator_takes_the_wbc_kinematics(robot):
    """Connected to the WBC's "kinematics" output, the estimator gives the same outputs."""
    from drake_dcm.wbc.kinematics import KinematicsEvaluator

    ref = plan_reference(generate_walk(WalkConfig(num_steps=2))).dcm
    rng = np.random.default_rng(4)
    x = np.concatenate([nominal_posture(robot), rng.normal(size=robot.nv) * 0.2])
    outputs = []
    evaluator = KinematicsEvaluator(robot)
    for kinematics in (None, evaluator.evaluate(evaluator.at_state(x))):
        estimator = StateEstimator(robot, 1e-3)
        context = estimator.CreateDefaultContext()
        estimator.GetInputPort("state").FixValue(context, x)
        estimator.GetInputPort("dcm_reference").FixValue(context, ref)
        if kinematics is not None:
            estimator.GetInputPort("kinematics").FixValue(context, kinematics)
        context.SetTime(1.2)
        outputs.append([estimator.GetOutputPort(name).Eval(context)
                        for name in ("com", "com_vel", "dcm")])
    np.testing.assert_allclose(outputs[0], outputs[1], atol=1e-12)


def test_dcm_rate_formula():
    # xi = x + xdot / omega with omega(t): d/dt = xdot + xddot / omega - xdot omegadot / omega^2
    v, a, w, wd = np.array([0.2, -0.1, 0.0]), np.array([1.0, 0.5, 0.0]), 3.0, 0.6
    np.testing.assert_allclose(dcm_rate(v, a, w, wd), v + a / w - v * wd / w**2)


def test_dcm_rate_matches_logged_dcm_derivative(tmp_path):
    """In closed loop, the force-based DCM rate matches the derivative of the logged DCM."""
    from drake_dcm.robot.config import REPO_ROOT
    from drake_dcm.runner import run_scenario
    from drake_dcm.scenario import load_simulation_scenario

    scenario = load_simulation_scenario(REPO_ROOT / "diagrams" / "walk_fixed.yaml")
    scenario.run.duration = 2.5
    scenario.run.figures = False
    scenario.run.log_period = 0.002
    run_scenario(scenario, tmp_path, progress=False)
    log = np.load(tmp_path / "log.npz")
    t, dcm, rate = log["t"], log["dcm"], log["dcm_rate"]
    fd = np.gradient(dcm, t, axis=0)
    inside = (t > 0.1) & (t < 2.4)
    err = np.linalg.norm(rate[inside] - fd[inside], axis=1)
    # m/s, against DCM rates up to ~0.4 m/s; the few samples at lift-off and touchdown
    # impacts, where both differ, are left out by the percentile.
    assert np.percentile(err, 95) < 0.01
    assert np.abs(fd[inside, 1]).max() > 0.1
