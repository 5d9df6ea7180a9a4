"""Minimum-jerk swing trajectories and contact sequencing with touchdown detection."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_dcm.footsteps import Footstep, WalkConfig, generate_walk
from drake_dcm.geometry import Quintic
from drake_dcm.validation import ConfigError
from drake_dcm.wbc.contact import ContactConfig, advance, initial_contact_state
from drake_dcm.wbc.grid import grid_times
from drake_dcm.wbc.swing import SwingConfig, SwingTrajectory

finite = st.floats(-2.0, 2.0)


@given(st.lists(finite, min_size=6, max_size=6), st.floats(0.1, 2.0))
def test_quintic_meets_boundary_conditions(bc, T):
    p0, v0, a0, p1, v1, a1 = bc
    quintic = Quintic.fit(0.5, T, p0, v0, a0, p1, v1, a1)
    start = quintic(0.5)
    end = quintic(0.5 + T - 1e-12)
    np.testing.assert_allclose([x[0] for x in start], [p0, v0, a0], atol=1e-9)
    np.testing.assert_allclose([x[0] for x in end], [p1, v1, a1], atol=1e-6)


def test_quintic_is_minimum_jerk_rest_to_rest():
    q = Quintic.fit(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0)
    for s in (0.25, 0.5, 0.8):
        assert q(s)[0][0] == pytest.approx(10 * s**3 - 15 * s**4 + 6 * s**5)


def _swing():
    target = Footstep("left", 0.2, 0.125, 0.0, 0.1)
    return SwingTrajectory.plan(1.0, 2.05, np.array([0.0, 0.125, 0.0]), 0.0, target,
                                SwingConfig(lift_height=0.08, touchdown_speed=0.1))


def test_swing_shape():
    swing = _swing()
    start, mid, end = swing.sample(1.0), swing.sample(1.525), swing.sample(2.05)
    np.testing.assert_allclose(start.p, [0.0, 0.125, 0.0], atol=1e-12)
    np.testing.assert_allclose(start.v, 0.0, atol=1e-12)
    assert mid.p[2] == pytest.approx(0.08)
    np.testing.assert_allclose(end.p, [0.2, 0.125, 0.0], atol=1e-9)
    np.testing.assert_allclose(end.v, 0.0, atol=1e-9)
    assert end.yaw == pytest.approx(0.1)
    late = swing.sample(2.15)  # past the planned touchdown: keep descending
    assert late.p[2] == pytest.approx(-0.01)
    assert late.v[2] == pytest.approx(-0.1)


@pytest.mark.parametrize("t_replan", [1.2, 1.7])
def test_retarget_is_continuous_and_reaches_new_target(t_replan):
    swing = _swing()
    moved = Footstep("left", 0.25, 0.2, 0.0, -0.05)
    new = swing.retarget(t_replan, moved)
    a, b = swing.sample(t_replan), new.sample(t_replan)
    np.testing.assert_allclose(a.p, b.p, atol=1e-9)
    np.testing.assert_allclose(a.v, b.v, atol=1e-9)
    np.testing.assert_allclose(a.a, b.a, atol=1e-6)
    end = new.sample(2.05)
    np.testing.assert_allclose(end.p, [0.25, 0.2, 0.0], atol=1e-9)
    assert end.yaw == pytest.approx(-0.05)
    assert new.t_end == swing.t_end


@pytest.mark.parametrize("t_replan", [None, 1.2, 1.7])
def test_swing_table_matches_samples(t_replan):
    swing = _swing()
    if t_replan is not None:
        swing = swing.retarget(t_replan, Footstep("left", 0.25, 0.2, 0.0, -0.05))
    dt = 1e-3
    start = t_replan or 1.0
    for t in start + dt * np.arange(0, 1300, 7):
        table, k = swing.table(dt, t)
        s = swing.sample(grid_times(table.t0, dt, k + 1)[k])  # its grid time (~t)
        np.testing.assert_allclose(table.p[k], s.p, atol=1e-12)
        np.testing.assert_allclose(table.V[k], [0, 0, s.yaw_rate, *s.v], atol=1e-12)
        np.testing.assert_allclose(table.A[k], [0, 0, s.yaw_acc, *s.a], atol=1e-9)
        c, sn = np.cos(s.yaw), np.sin(s.yaw)
        np.testing.assert_allclose(table.R[k], [[c, -sn, 0], [sn, c, 0], [0, 0, 1]], atol=1e-12)
    table, k = swing.table(dt, start)
    assert swing.table(dt, start + 0.05) == (table, k + 50)  # reused while t is on it
    assert table.index(start + 0.5 * dt) is None  # off the grid
    assert table.index(start + SwingTrajectory.TABLE_SPAN + 0.01) is None  # past it


def _measure(poses, vz):
    return lambda side: (*poses[side], vz[side])


def _poses(left=(0.0, 0.125, 0.0), right=(0.0, -0.125, 0.0)):
    return {"left": (np.array(left), 0.0), "right": (np.array(right), 0.0)}


def test_contact_sequence_follows_plan_timing():
    plan = generate_walk(WalkConfig(num_steps=2, step_duration=1.5, double_support_duration=0.45))
    config = ContactConfig()
    vz = {"left": 0.0, "right": 0.0}
    state = initial_contact_state()
    state = advance(state, plan, 0.99, _measure(_poses(), vz), config)
    assert state.contact == {"left": True, "right": True} and state.swing is None
    state = advance(state, plan, 1.0, _measure(_poses(), vz), config)  # lift-off of step 0 (left)
    assert state.contact == {"left": False, "right": True}
    assert state.step_index == 0 and state.swing.t_end == pytest.approx(plan.touchdown_time(0))
    # Early in the swing a low foot is not a touchdown.
    assert advance(state, plan, 1.1, _measure(_poses(), vz), config).swing is not None
    # Late in the swing a foot at the ground, not rising, is.
    landed = advance(state, plan, 1.9, _measure(_poses(left=(0.2, 0.125, 0.001)), vz), config)
    assert landed.contact["left"] and landed.swing is None
    assert landed.touchdowns[-1].time == pytest.approx(1.9)
    np.testing.assert_allclose(landed.touchdowns[-1].position, [0.2, 0.125, 0.001])
    assert landed.touchdowns[-1].target == plan.steps[0]
    # A rising foot is not landing.
    rising = advance(state, plan, 1.9, _measure(_poses(left=(0.2, 0.125, 0.001)),
                                                {"left": 0.05, "right": 0.0}), config)
    assert rising.swing is not None
    # Without detection, contact is declared after the timeout.
    high = _poses(left=(0.2, 0.125, 0.05))
    t_td = plan.touchdown_time(0)
    assert advance(state, plan, t_td + 0.1, _measure(high, vz), config).swing is not None
    assert advance(state, plan, t_td + config.touchdown_timeout, _measure(high, vz),
                   config).swing is None


def test_moved_target_is_replanned():
    plan = generate_walk(WalkConfig(num_steps=2))
    config = ContactConfig()
    vz = {"left": 0.0, "right": 0.0}
    state = advance(initial_contact_state(), plan, 1.0, _measure(_poses(), vz), config)
    steps = list(plan.steps)
    steps[0] = steps[0].moved(steps[0].x + 0.05, steps[0].y + 0.03, 0.0)
    moved_plan = plan.with_steps(steps)
    new = advance(state, moved_plan, 1.3, _measure(_poses(left=(0.05, 0.125, 0.06)), vz), config)
    assert new.swing.target == steps[0]
    end = new.swing.sample(plan.touchdown_time(0))
    np.testing.assert_allclose(end.p[:2], [steps[0].x, steps[0].y], atol=1e-9)
    # An unchanged plan keeps the same trajectory object.
    same = advance(new, moved_plan, 1.31, _measure(_poses(left=(0.05, 0.125, 0.06)), vz),
                   config)
    assert same.swing is new.swing


@settings(max_examples=30)
@given(st.sampled_from(["touchdown_height", "min_swing_fraction", "touchdown_timeout",
                        "update_period"]),
       st.floats(-1.0, 2.0))
def test_contact_config_validation(field, value):
    config = dc.replace(ContactConfig(), **{field: value})
    bounds = {"touchdown_height": (0.0, 0.05, True), "min_swing_fraction": (0.0, 1.0, False),
              "touchdown_timeout": (0.0, 1.0, False), "update_period": (0.0, 0.02, False)}
    lo, hi, lo_open = bounds[field]
    ok = (value > lo if lo_open else value >= lo) and value <= hi
    if ok:
        config.validate()
    else:
        with pytest.raises(ConfigError, match=field):
            config.validate()


def test_sequencer_measures_from_the_wbc_kinematics():
    """With the WBC's "kinematics" connected, the sequencer's lift-off pose is the same."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from drake_dcm.robot import PlantConfig, RobotConfig, add_robot_plant, nominal_posture
    from drake_dcm.systems.contact_sequencer import ContactSequencer
    from drake_dcm.wbc.kinematics import KinematicsEvaluator

    robot = add_robot_plant(DiagramBuilder(), RobotConfig(), PlantConfig()).robot
    x = np.concatenate([nominal_posture(robot), np.zeros(robot.nv)])
    plan = generate_walk(WalkConfig(num_steps=2))
    swings = []
    evaluator = KinematicsEvaluator(robot)
    for kinematics in (None, evaluator.evaluate(evaluator.at_state(x))):
        sequencer = ContactSequencer(robot, ContactConfig(), 1e-3)
        simulator = Simulator(sequencer)
        context = simulator.get_mutable_context()
        sequencer.GetInputPort("state").FixValue(context, x)
        sequencer.GetInputPort("footstep_plan").FixValue(context, plan)
        if kinematics is not None:
            sequencer.GetInputPort("kinematics").FixValue(context, kinematics)
        simulator.AdvanceTo(plan.liftoff_time(0) + 0.005)
        command = sequencer.GetOutputPort("contact_command").Eval(context)
        assert command.state.step_index == 0 and command.swing is not None
        swings.append(command.swing.sample(plan.liftoff_time(0) + 0.005).p)
    np.testing.assert_allclose(swings[0], swings[1], atol=1e-12)
