"""Bad input raises ConfigError naming the field and the allowed range."""

import dataclasses
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from drake_dcm.footsteps import Footstep, WalkConfig, generate_walk
from drake_dcm.reference import ReferenceConfig, plan_reference
from drake_dcm.scenario import Scenario
from drake_dcm.validation import ConfigError, check_range
from drake_dcm.yaml_input import load_yaml

bad_durations = st.one_of(st.floats(max_value=0.0), st.just(math.nan), st.just(-math.inf))


@given(bad_durations)
def test_non_positive_step_duration(value):
    with pytest.raises(ConfigError, match=r"walk.step_duration = .*must be in \(0, 10\] s"):
        WalkConfig(step_duration=value).validate()


@given(bad_durations)
def test_non_positive_double_support_in_explicit_plan(value):
    plan = generate_walk(WalkConfig(num_steps=2))
    plan.double_support_durations[1] = value
    with pytest.raises(ConfigError,
                       match=r"double_support_durations\[1\] = .*must be in \(0, 1.5\)"):
        plan.validate()


@given(st.floats(min_value=1.5, max_value=1e6))
def test_double_support_not_shorter_than_step(value):
    with pytest.raises(ConfigError, match=r"walk\.double_support_duration"):
        WalkConfig(step_duration=1.5, double_support_duration=value).validate()


@given(st.sampled_from(["x", "y", "z", "yaw"]), st.sampled_from([math.nan, math.inf, -math.inf]))
def test_nan_positions(field, value):
    plan = generate_walk(WalkConfig(num_steps=2))
    setattr(plan.steps[0], field, value)
    with pytest.raises(ConfigError, match=rf"steps\[0\].{field} = .*: must be in \[-"):
        plan.validate()


@given(st.one_of(st.floats(max_value=0.0), st.just(math.nan)))
def test_com_height_must_be_above_ground(value):
    with pytest.raises(ConfigError, match=r"reference.com_height = .*must be in \(0, 3\] m"):
        plan_reference(generate_walk(WalkConfig(num_steps=2)), ReferenceConfig(com_height=value))


# keys starting with "_" are unknown keys too (Drake's own reader would drop them)
@given(st.from_regex(r"[a-z_][a-z_0-9]{2,11}", fullmatch=True))
def test_unknown_yaml_keys_are_named(key):
    if key in {"name", "plan", "reference", "mpc"} | {
        f.name for f in dataclasses.fields(WalkConfig)
    }:
        return
    with pytest.raises(ConfigError, match=rf"<text>: {key}: unknown key: must be one of"):
        load_yaml(Scenario, text=f"name: s\n{key}: 1\n")
    with pytest.raises(ConfigError, match=rf"<text>: plan.walk.{key}: unknown key"):
        load_yaml(Scenario, text=f"plan:\n  walk:\n    {key}: 1\n")


def test_yaml_values_are_validated_after_loading():
    with pytest.raises(ConfigError, match=r"<text>: plan.walk.num_steps = 0"):
        load_yaml(Scenario, text="plan:\n  walk:\n    num_steps: 0\n")
    with pytest.raises(ConfigError, match=r"plan\.walk\.step_length = 'abc': must be a number"):
        load_yaml(Scenario, text="plan:\n  walk:\n    step_length: abc\n")


def test_unknown_side_is_rejected():
    with pytest.raises(ConfigError, match=r"f.side = 'middle': must be one of \['left', 'right'\]"):
        Footstep(side="middle").validate("f")


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_check_range_accepts_exactly_the_interval(value):
    inside = 0.0 < value <= 2.0
    if inside:
        assert check_range("v", value, 0.0, 2.0, lo_open=True) == value
    else:
        with pytest.raises(ConfigError, match=r"v = .*: must be in \(0, 2\]"):
            check_range("v", value, 0.0, 2.0, lo_open=True)
