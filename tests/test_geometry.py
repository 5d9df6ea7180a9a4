"""drake_dcm.geometry: rotations about z, yaws, the feet, the minimum-jerk quintic, gravity."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.common.yaml import yaml_dump_typed
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant

from drake_dcm.footsteps import Footstep
from drake_dcm.geometry import (
    GRAVITY,
    SIDES,
    Quintic,
    Side,
    mean_yaw,
    min_jerk_basis,
    min_jerk_inverse,
    other_side,
    plant_gravity,
    rot2,
    rot_z,
    side_sign,
    wrap_angle,
    yaw_of,
)
from drake_dcm.yaml_input import load_yaml

angles = st.floats(-50.0, 50.0, allow_nan=False)


def test_rotations_match_drake_and_compose():
    for yaw in (0.0, 0.3, -2.0, math.pi, 7.0):
        np.testing.assert_allclose(rot_z(yaw), RotationMatrix.MakeZRotation(yaw).matrix(),
                                   atol=1e-15)
        np.testing.assert_allclose(rot2(yaw), rot_z(yaw)[:2, :2], atol=0)
    np.testing.assert_allclose(rot_z(0.4) @ rot_z(-1.1), rot_z(-0.7), atol=1e-15)
    np.testing.assert_allclose(rot2(math.pi / 2) @ [1.0, 0.0], [0.0, 1.0], atol=1e-16)


@settings(max_examples=200, deadline=None)
@given(a=angles)
def test_wrap_angle_is_in_range_and_a_whole_number_of_turns_away(a):
    w = wrap_angle(a)
    assert -math.pi < w <= math.pi
    turns = (a - w) / (2 * math.pi)
    assert turns == pytest.approx(round(turns), abs=1e-9)
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-12)
    assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-12)


def test_wrap_angle_values():
    assert wrap_angle(0.0) == 0.0
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-7.0) == pytest.approx(-7.0 + 2 * math.pi)


@settings(max_examples=200, deadline=None)
@given(a=angles, roll=st.floats(-0.5, 0.5), pitch=st.floats(-0.5, 0.5))
def test_yaw_of_a_rotation_round_trips(a, roll, pitch):
    assert yaw_of(rot_z(a)) == pytest.approx(wrap_angle(a), abs=1e-12)
    assert yaw_of(rot2(a)) == pytest.approx(wrap_angle(a), abs=1e-12)
    # Drake's roll-pitch-yaw (z-y-x): roll and pitch leave the x axis' heading at the yaw.
    R = RotationMatrix(RollPitchYaw(roll, pitch, a)).matrix()
    assert wrap_angle(yaw_of(R) - a) == pytest.approx(0.0, abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(a=angles, d=st.floats(0.0, 1.5))
def test_mean_yaw_of_a_symmetric_pair_is_its_middle(a, d):
    assert wrap_angle(mean_yaw([a - d, a + d]) - a) == pytest.approx(0.0, abs=1e-9)
    assert wrap_angle(mean_yaw([a, a + 2 * math.pi, a - 4 * math.pi]) - a) == pytest.approx(
        0.0, abs=1e-9)


def test_mean_yaw_across_the_seam():
    assert abs(mean_yaw([math.pi - 0.1, -math.pi + 0.1])) == pytest.approx(math.pi)
    assert mean_yaw([0.2, 0.4, 0.9]) == pytest.approx(
        math.atan2(sum(map(math.sin, (0.2, 0.4, 0.9))), sum(map(math.cos, (0.2, 0.4, 0.9)))))
    assert mean_yaw(iter([0.1, 0.3])) == pytest.approx(0.2)


@settings(max_examples=100, deadline=None)
@given(T=st.floats(0.1, 3.0), p0=st.floats(-2, 2), v0=st.floats(-2, 2), p1=st.floats(-2, 2),
       v1=st.floats(-2, 2))
def test_the_hermite_basis_is_the_quintic_with_zero_end_accelerations(T, p0, v0, p1, v1):
    q = Quintic.fit(0.0, T, p0, v0, 0.0, p1, v1, 0.0)
    s = np.linspace(0.0, 1.0, 11)
    pva = q.evaluate(s * T)[:, :, 0]  # (3, K)
    ends = np.array([p0, v0, p1, v1])
    scale = 1.0 + np.abs(ends).sum() * (1.0 + 1.0 / T) ** 2
    for derivative in range(3):
        np.testing.assert_allclose(min_jerk_basis(s, T, derivative) @ ends, pva[derivative],
                                   atol=1e-9 * scale)


def test_quintic_meets_its_end_conditions():
    q = Quintic.fit(1.0, 2.0, [0.0, 1.0], [0.5, 0.0], [0.0, -1.0], [1.0, 2.0], [0.0, 0.3],
                    [0.2, 0.0])
    for t, expected in ((1.0, ([0.0, 1.0], [0.5, 0.0], [0.0, -1.0])),
                        (3.0, ([1.0, 2.0], [0.0, 0.3], [0.2, 0.0]))):
        for got, want in zip(q(t), expected, strict=True):
            np.testing.assert_allclose(got, want, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(s=st.floats(0.0, 1.0))
def test_min_jerk_inverse_round_trips(s):
    def y(u):
        return 10 * u**3 - 15 * u**4 + 6 * u**5

    assert y(min_jerk_inverse(y(s))) == pytest.approx(y(s), abs=1e-14)
    if 0.01 < s < 0.99:  # flat ends: s itself is ill-conditioned there
        assert min_jerk_inverse(y(s)) == pytest.approx(s, abs=1e-9)


def test_min_jerk_inverse_clamps():
    assert min_jerk_inverse(-0.5) == 0.0 and min_jerk_inverse(1.5) == 1.0
    assert min_jerk_inverse(0.5) == pytest.approx(0.5)


def test_plant_gravity():
    plant = MultibodyPlant(0.0)
    assert plant_gravity(plant) == GRAVITY == 9.81
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -1.62])
    assert plant_gravity(plant) == 1.62


def test_sides_are_their_strings():
    assert SIDES == ("left", "right") and list(SIDES) == [Side.LEFT, Side.RIGHT]
    assert other_side("left") is Side.RIGHT and other_side(Side.RIGHT) is Side.LEFT
    assert side_sign("left") == 1.0 and side_sign(Side.RIGHT) == -1.0
    assert repr(Side.LEFT) == "'left'" and f"{Side.RIGHT}" == "right"
    assert json.dumps({Side.LEFT: [Side.RIGHT]}) == '{"left": ["right"]}'
    assert {"left": 1}[Side.LEFT] == 1 and Side("right") is Side.RIGHT
    loaded = load_yaml(Footstep, text="{side: right, x: 0.1}")  # plain strings from YAML
    assert loaded.side == Side.RIGHT
    assert "side: left" in yaml_dump_typed(Footstep(side=other_side(loaded.side)))
