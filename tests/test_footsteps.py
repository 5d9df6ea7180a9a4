import itertools
import math

import numpy as np
import pytest

from drake_dcm.footsteps import FootstepPlan, PlanConfig, WalkConfig, generate_walk
from drake_dcm.validation import ConfigError


def test_straight_walk_geometry_and_timing():
    plan = generate_walk(WalkConfig(num_steps=6, step_length=0.2, step_width=0.25,
                                    step_duration=1.5, double_support_duration=0.45))
    xs = [s.x for s in plan.steps]
    assert xs == pytest.approx([0.2, 0.4, 0.6, 0.8, 1.0, 1.0])
    assert [s.side for s in plan.steps] == ["left", "right"] * 3
    assert all(abs(abs(s.y) - 0.125) < 1e-12 for s in plan.steps)
    assert plan.duration == pytest.approx(1.0 + 6 * 1.5)
    assert plan.touchdown_time(0) == pytest.approx(1.0 + 1.05)
    phases = plan.phases()
    assert phases[0].t_start == 0.0 and phases[-1].t_end == pytest.approx(plan.duration)
    for a, b in itertools.pairwise(phases):
        assert a.t_end == pytest.approx(b.t_start)
        assert a.kind != b.kind
    assert plan.phase_at(2.0).kind == "single" and plan.phase_at(2.0).swing_side == "left"
    assert plan.phase_at(2.2).kind == "double"


def test_turning_walk_reaches_total_yaw_and_keeps_width():
    plan = generate_walk(WalkConfig(num_steps=6, step_length=0.3, total_yaw=0.9))
    assert plan.steps[-1].yaw == pytest.approx(0.9)
    assert plan.steps[-2].yaw == pytest.approx(0.9)
    left, right = plan.final_feet()
    # the closing step lands beside the other foot, step_width apart, across the heading
    d = left.xy - right.xy
    assert np.linalg.norm(d) == pytest.approx(0.25)
    assert d @ np.array([math.cos(0.9), math.sin(0.9)]) == pytest.approx(0.0, abs=1e-12)


def test_plan_config_needs_exactly_one_source():
    with pytest.raises(ConfigError, match="exactly one"):
        PlanConfig().validate()
    with pytest.raises(ConfigError, match="exactly one"):
        PlanConfig(walk=WalkConfig(), footsteps=FootstepPlan()).validate()


def test_alternation_and_list_lengths_are_checked():
    plan = generate_walk(WalkConfig(num_steps=3))
    plan.steps[1].side = "left"
    with pytest.raises(ConfigError, match=r"steps\[1\].side.*alternate"):
        plan.validate()
    plan = generate_walk(WalkConfig(num_steps=3))
    plan.step_durations.pop()
    with pytest.raises(ConfigError, match="step_durations has 2 entries"):
        plan.validate()


def test_step_heights_set_each_sole_height():
    plan = generate_walk(WalkConfig(num_steps=4, ground_z=0.05, step_heights=[0.1, 0.1, 0.2, 0.2]))
    assert [s.z for s in plan.steps] == pytest.approx([0.15, 0.15, 0.25, 0.25])
    assert plan.initial_left.z == plan.initial_right.z == 0.05
    with pytest.raises(ConfigError, match=r"walk.step_heights has 2 entries: must be empty or "
                                          r"have one per step \(4\)"):
        WalkConfig(num_steps=4, step_heights=[0.1, 0.2]).validate()


def test_a_plan_changed_after_it_passed_is_checked_again():
    plan = generate_walk(WalkConfig(num_steps=3))
    plan.validate()
    plan.steps[2].x = 1e3
    with pytest.raises(ConfigError, match=r"steps\[2\].x"):
        plan.validate()
    plan.steps[2].x = 0.4
    plan.validate()


def test_phase_at_is_the_phase_of_the_schedule():
    plan = generate_walk(WalkConfig(num_steps=4, step_duration=1.2))
    phases = plan.phases()
    for t in np.linspace(-0.5, plan.duration + 0.5, 97):
        assert plan.phase_at(t) == next((p for p in phases if t < p.t_end), phases[-1])


@pytest.mark.parametrize("field,entries", [("step_durations", 3), ("double_support_durations", 5)])
def test_phases_of_a_plan_without_a_duration_per_step_name_the_field(field, entries):
    """The phase schedule of a plan whose durations do not match its steps raises validate's
    error (not an index error, and not the phases of the durations it has)."""
    import dataclasses as dc

    plan = generate_walk(WalkConfig(num_steps=4))
    durations = getattr(plan, field)
    bad = dc.replace(plan, **{field: (durations + durations)[:entries]})
    for call in (bad.phases, lambda: bad.phase_at(0.5)):
        with pytest.raises(ConfigError, match=rf"plan.{field} has {entries} entries: must have "
                                              r"one per step \(4\)"):
            call()
