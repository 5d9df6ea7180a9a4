import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from drake_dcm.footsteps import Footstep, WalkConfig, generate_walk
from drake_dcm.geometry import rot2
from drake_dcm.reachability import ReachabilityConfig, TwoCircleRegion
from drake_dcm.validation import ConfigError

REGION = TwoCircleRegion.from_config(ReachabilityConfig())


def test_circle_parameters_span_the_box():
    cfg = ReachabilityConfig()
    a, b = 0.5 * (cfg.x_max - cfg.x_min), 0.5 * (cfg.y_max - cfg.y_min)
    r = REGION.radius
    c_lo, c_hi = REGION.centers("left")
    e = 0.5 * (c_hi[1] - c_lo[1])
    assert r - e == pytest.approx(b) and r**2 - e**2 == pytest.approx(a**2)
    stance = Footstep("right", 0, 0, 0, 0)
    # the four box-side midpoints lie on the lens boundary
    for x, y in ((cfg.x_min, 0.2625), (cfg.x_max, 0.2625), (0.1, cfg.y_min), (0.1, cfg.y_max)):
        assert REGION.margin(stance, Footstep("left", x, y, 0, 0)) == pytest.approx(0, abs=1e-12)


@pytest.mark.parametrize("cfg", [
    WalkConfig(),  # fig 9/10 gait
    WalkConfig(step_length=0.35, step_duration=1.0, double_support_duration=0.3),  # fig 7
    WalkConfig(step_length=0.3, total_yaw=0.9, step_duration=1.0,
               double_support_duration=0.3),  # fig 8
    WalkConfig(step_length=0.3, total_yaw=-0.9, first_side="right"),
    WalkConfig(num_steps=4, step_length=0.0, total_yaw=0.6, step_duration=2.0),  # turn in place
])
def test_nominal_steps_of_generated_plans_are_reachable(cfg):
    plan = generate_walk(cfg)
    for i, step in enumerate(plan.steps):
        assert REGION.contains(plan.stance_foot(i), step), i


@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-math.pi, math.pi),
       st.sampled_from(["left", "right"]))
def test_points_outside_the_box_are_rejected(x, y, stance_yaw, side):
    cfg = ReachabilityConfig()
    y_local = y if side == "left" else -y
    inside_box = cfg.x_min <= x <= cfg.x_max and cfg.y_min <= y_local <= cfg.y_max
    stance = Footstep("right" if side == "left" else "left", 0.3, -0.2, 0.0, stance_yaw)
    p = stance.xy + rot2(stance_yaw) @ np.array([x, y])
    step = Footstep(side, p[0], p[1], 0.0, stance_yaw)
    if not inside_box:
        assert not REGION.contains(stance, step)


def test_yaw_limits_mirror_for_right_steps():
    assert REGION.yaw_limits("left") == (-0.4, 0.4)
    region = TwoCircleRegion.from_config(ReachabilityConfig(yaw_min=-0.1, yaw_max=0.5))
    assert region.yaw_limits("right") == (-0.5, 0.1)
    stance = Footstep("left", 0, 0.125, 0, 0)
    assert not region.contains(stance, Footstep("right", 0.1, -0.14, 0, 0.2))
    assert region.contains(stance, Footstep("right", 0.1, -0.14, 0, -0.2))


def test_bad_box_is_rejected():
    with pytest.raises(ConfigError, match=r"reachability.x_max = 0.1 m: must be in \(0.2, 1\] m"):
        TwoCircleRegion.from_config(ReachabilityConfig(x_min=0.2, x_max=0.1))
