"""Retimed footstep plans, retimed swings, and the contact sequence following a retimed plan."""

import dataclasses as dc
import itertools

import numpy as np
import pytest

from drake_dcm.footsteps import Footstep, WalkConfig, generate_walk
from drake_dcm.mpc.config import MpcConfig, MpcTimingConfig
from drake_dcm.omega import omega_key
from drake_dcm.validation import ConfigError
from drake_dcm.wbc.contact import ContactConfig, advance, initial_contact_state
from drake_dcm.wbc.swing import SwingConfig, SwingTrajectory


@pytest.fixture
def plan():
    return generate_walk(WalkConfig(num_steps=6, step_length=0.2, step_duration=1.5,
                                    double_support_duration=0.45))


def test_retimed_plan_shifts_every_later_phase(plan):
    new = plan.retimed(2, single_support=0.7, next_single_support=0.9)
    assert new.single_support_duration(2) == pytest.approx(0.7)
    assert new.single_support_duration(3) == pytest.approx(0.9)
    assert new.double_support_durations == plan.double_support_durations
    assert new.liftoff_time(2) == plan.liftoff_time(2)
    assert new.touchdown_time(2) == pytest.approx(plan.touchdown_time(2) - 0.35)
    # phases contiguous, the double supports unchanged, everything after step 3 shifted by 0.5 s
    phases = new.phases()
    for a, b in itertools.pairwise(phases):
        assert b.t_start == pytest.approx(a.t_end)
    assert phases[-1].t_end == pytest.approx(new.duration)
    assert new.duration == pytest.approx(plan.duration - 0.5)
    for j in range(4, plan.num_steps):
        assert new.liftoff_time(j) == pytest.approx(plan.liftoff_time(j) - 0.5)
    assert new.steps == plan.steps and plan.single_support_duration(2) == pytest.approx(1.05)
    new.validate()


def test_retimed_keeps_unchanged_durations_bit_for_bit(plan):
    same = plan.retimed(1, single_support=plan.single_support_duration(1))
    assert same.step_durations == plan.step_durations
    assert plan.retimed(5, 0.8, 0.8).step_durations[5] == pytest.approx(0.8 + 0.45)


def test_with_timing_takes_the_durations_only(plan):
    moved = plan.with_steps([s.moved(s.x + 0.1, s.y, s.yaw) for s in plan.steps])
    new = moved.with_timing(plan.retimed(0, 0.6))
    assert new.steps == moved.steps and new.single_support_duration(0) == pytest.approx(0.6)


@pytest.mark.parametrize("args", [(-1, 0.5), (6, 0.5), (1, 0.0), (1, -0.2)])
def test_retimed_rejects_bad_input(plan, args):
    with pytest.raises(ConfigError, match="retimed"):
        plan.retimed(*args)


@pytest.mark.parametrize("field,value", [("min_single_support", 0.0), ("grid", 0.0),
                                         ("grid", 2.0), ("weight", -1.0),
                                         ("min_remaining", -0.1)])
def test_timing_config_names_the_field(field, value):
    with pytest.raises(ConfigError, match=f"mpc.timing.{field}"):
        MpcConfig(timing=dc.replace(MpcTimingConfig(), **{field: value})).validate()


def test_omega_key_ignores_timing_only_on_flat_ground(plan):
    assert omega_key(plan) == omega_key(plan.retimed(2, 0.6))
    raised = plan.with_steps([dc.replace(s, z=0.1 * (i == 3)) for i, s in enumerate(plan.steps)])
    assert omega_key(raised) != omega_key(raised.retimed(2, 0.6))


def _swing():
    target = Footstep("left", 0.6, 0.125, 0.0, 0.0)
    return SwingTrajectory.plan(1.0, 2.05, np.array([0.2, 0.125, 0.0]), 0.0, target,
                                SwingConfig())


def test_retimed_swing_is_continuous_and_lands_at_the_new_time_at_rest():
    swing = _swing()
    moved = Footstep("left", 0.62, 0.2, 0.0, 0.05)
    new = swing.retimed(1.5, moved, 1.8, max_acceleration=100.0)
    a, b = swing.sample(1.5), new.sample(1.5)
    np.testing.assert_allclose(b.p, a.p, atol=1e-12)
    np.testing.assert_allclose(b.v, a.v, atol=1e-9)
    np.testing.assert_allclose(b.a, a.a, atol=1e-7)
    assert new.t_end == pytest.approx(1.8) and new.touchdown_request == pytest.approx(1.8)
    end = new.sample(1.8)
    np.testing.assert_allclose(end.p, [0.62, 0.2, 0.0], atol=1e-12)
    np.testing.assert_allclose(end.v, 0.0, atol=1e-9)
    assert end.yaw == pytest.approx(0.05)
    grid = np.linspace(1.5, 1.8, 301)
    assert np.max(np.linalg.norm(new.sample_many(grid).a, axis=1)) <= 100.0
    assert np.all(new.sample_many(grid).p[:, 2] >= -1e-12)  # never below the ground


def test_a_descending_swing_given_more_time_rises_again_instead_of_dipping():
    """Retimed to land soon (it descends fast), then given more time: one quintic from that
    descent to rest at the target would pass below the ground; the foot rises again, and
    stays continuous and above the target's height until it lands at rest."""
    swing = _swing()
    early = swing.retimed(1.4, swing.target, 1.55, max_acceleration=100.0)
    now = early.sample(1.5)
    assert now.v[2] < -0.3 and now.p[2] < 0.04  # low and coming down fast
    later = early.retimed(1.5, swing.target, 1.75, max_acceleration=100.0)
    b = later.sample(1.5)
    np.testing.assert_allclose(b.p, now.p, atol=1e-12)
    np.testing.assert_allclose(b.v, now.v, atol=1e-9)
    np.testing.assert_allclose(b.a, now.a, atol=1e-7)
    z = later.sample_many(np.linspace(1.5, 1.75, 251)).p[:, 2]
    assert z.min() >= swing.target.z - 1e-9 and z.max() > now.p[2]
    end = later.sample(1.75)
    np.testing.assert_allclose(end.p[2], swing.target.z, atol=1e-12)
    np.testing.assert_allclose(end.v, 0.0, atol=1e-9)


def test_retimed_swing_is_stretched_to_bound_its_acceleration():
    swing = _swing()
    late = swing.retimed(1.6, swing.target, 1.7, max_acceleration=20.0)
    assert late.t_end > 1.7 and late.touchdown_request == pytest.approx(1.7)
    grid = np.linspace(1.6, late.t_end, 401)
    peak = np.max(np.linalg.norm(late.sample_many(grid).a, axis=1))
    assert peak <= 20.0
    fast = swing.retimed(1.6, swing.target, 1.7, max_acceleration=1e3)
    assert fast.t_end == pytest.approx(1.7)
    assert np.max(np.linalg.norm(fast.sample_many(np.linspace(1.6, 1.7, 401)).a, axis=1)) > 20.0


def test_contact_sequence_follows_a_retimed_plan(plan):
    config = ContactConfig()
    feet = {"left": (np.array([0.0, 0.125, 0.05]), 0.0, 0.0),
            "right": (np.array([0.0, -0.125, 0.0]), 0.0, 0.0)}
    state = advance(initial_contact_state(), plan, plan.liftoff_time(0), feet.get, config)
    assert state.swing is not None and state.swing.t_end == pytest.approx(plan.touchdown_time(0))
    t = plan.liftoff_time(0) + 0.5
    short = plan.retimed(0, 0.75)
    state = advance(state, short, t, feet.get, config)
    assert state.swing.t_end == pytest.approx(short.touchdown_time(0))
    again = advance(state, short, t + 0.002, feet.get, config)
    assert again.swing is state.swing  # no replanning while the timing stays
    # the next lift-off follows the retimed plan
    landed = {"left": (np.array([0.2, 0.125, 0.0]), 0.0, -0.01), "right": feet["right"]}
    state = advance(state, short, short.touchdown_time(0), landed.get, config)
    assert state.swing is None
    state = advance(state, short, short.liftoff_time(1), landed.get, config)
    assert state.step_index == 1 and short.liftoff_time(1) < plan.liftoff_time(1) - 0.2
