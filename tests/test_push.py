import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydrake.multibody.tree import BodyIndex

from drake_dcm.footsteps import WalkConfig, generate_walk
from drake_dcm.systems.push import PushConfig, PushSource
from drake_dcm.validation import ConfigError

PLAN = generate_walk(WalkConfig(num_steps=6))


def test_step_phase_start_is_midway_through_the_swing():
    push = PushConfig(force=[0.0, 200.0, 0.0], step=3, phase=0.5)
    # step 3 lifts off at 1.0 + 2 * 1.5 = 4.0 s and swings for 1.05 s
    assert push.start(PLAN) == pytest.approx(4.0 + 0.525)
    assert push.impulse == pytest.approx(20.0)
    assert PushConfig(force=[1, 0, 0], start_time=2.5).start(PLAN) == 2.5


@given(st.integers(-3, 20))
def test_step_outside_the_plan_is_rejected(step):
    push = PushConfig(force=[0, 1, 0], step=step)
    if 1 <= step <= PLAN.num_steps:
        assert push.start(PLAN) > 0
    else:
        with pytest.raises(ConfigError, match=r"push.step = .*must be an integer in \[1, 6\]"):
            push.start(PLAN)


@given(st.sampled_from([0.0, -0.1, float("nan")]))
def test_bad_duration_is_rejected(duration):
    with pytest.raises(ConfigError, match=r"push.duration = .*must be in \(0, 10\] s"):
        PushConfig(force=[0, 1, 0], start_time=1.0, duration=duration).validate()


def test_exactly_one_start():
    with pytest.raises(ConfigError, match="exactly one of 'start_time' or 'step'"):
        PushConfig(force=[0, 1, 0]).validate()
    with pytest.raises(ConfigError, match="exactly one"):
        PushConfig(force=[0, 1, 0], start_time=1.0, step=2).validate()
    with pytest.raises(ConfigError, match=r"push.force\[1\] = nan N: must be in \[-5000, 5000\] N"):
        PushConfig(force=[0, float("nan"), 0], start_time=1.0).validate()


def test_source_is_active_only_during_the_push():
    source = PushSource(BodyIndex(3), np.array([175.0, 200.0, 0.0]), 2.0, 0.1)
    ctx = source.CreateDefaultContext()
    for t, active in ((1.99, False), (2.0, True), (2.09, True), (2.1, False)):
        ctx.SetTime(t)
        forces = source.GetOutputPort("spatial_forces").Eval(ctx)
        vector = source.GetOutputPort("push_force").Eval(ctx)
        assert len(forces) == int(active)
        if active:
            assert forces[0].body_index == BodyIndex(3)
            assert np.array_equal(forces[0].F_Bq_W.translational(), [175.0, 200.0, 0.0])
            assert not forces[0].F_Bq_W.rotational().any()
        assert np.array_equal(vector, [175.0, 200.0, 0.0] if active else [0, 0, 0])
