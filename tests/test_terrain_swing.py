"""Swing trajectories over tread edges, and touchdown detection at any sole height."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from drake_dcm.footsteps import Footstep, WalkConfig, generate_walk
from drake_dcm.terrain import TerrainBox, terrain_height
from drake_dcm.validation import ConfigError
from drake_dcm.wbc import swing as swing_module
from drake_dcm.wbc.contact import ContactConfig, advance, initial_contact_state
from drake_dcm.wbc.swing import SwingConfig, SwingTrajectory

SOLE = (0.135, 0.08)  # half length and width of the humanoid's sole, corner spheres included (m)
T0, T1 = 1.0, 2.05  # lift-off and planned touchdown (s): the 1.5 s / 0.45 s gait


@dc.dataclass
class Edge:
    """A swing across one tread edge at x = `x_edge`, from height z0 to z1 (one is 0)."""

    rise: float  # z1 - z0 (m)
    stride: float  # x1 - x0 (m)
    start_gap: float  # start toe to the edge (m)
    yaw: float  # target yaw (rad)

    @property
    def x0(self) -> float:
        return 0.0

    @property
    def x_edge(self) -> float:
        return self.x0 + SOLE[0] + self.start_gap

    @property
    def z0(self) -> float:
        return max(-self.rise, 0.0)

    @property
    def z1(self) -> float:
        return max(self.rise, 0.0)

    def terrain(self) -> list[TerrainBox]:
        """The higher side as a box: after the edge stepping up, before it stepping down."""
        h = abs(self.rise)
        centre = self.x_edge + (5.0 if self.rise > 0 else -5.0)
        return [TerrainBox(center=[centre, 0.0, 0.5 * h], size=[10.0, 2.0, h])]

    def swing(self, config: SwingConfig) -> SwingTrajectory:
        target = Footstep("left", self.x0 + self.stride, 0.0, self.z1, self.yaw)
        return SwingTrajectory.plan(T0, T1, np.array([self.x0, 0.0, self.z0]), 0.0, target, config)


def clearances(swing: SwingTrajectory, terrain: list[TerrainBox], t_from: float = T0):
    """Per sample time from `t_from` to T1: sole height above the highest terrain under the
    sole (m), and whether the sole straddles the edge (terrain on an 11 x 5 grid over the sole)."""
    s = swing.sample_many(np.linspace(t_from, T1, 400))
    u, w = np.meshgrid(np.linspace(-SOLE[0], SOLE[0], 11), np.linspace(-SOLE[1], SOLE[1], 5))
    c, sn = np.cos(s.yaw)[:, None], np.sin(s.yaw)[:, None]
    x = s.p[:, :1] + c * u.ravel() - sn * w.ravel()
    y = s.p[:, 1:2] + sn * u.ravel() + c * w.ravel()
    h = terrain_height(terrain, np.stack([x.ravel(), y.ravel()], axis=1)).reshape(x.shape)
    return s.p[:, 2] - h.max(axis=1), np.ptp(h, axis=1) > 1e-9


def half_length(yaw: float) -> float:
    """Half the x extent (m) of the sole turned by yaw."""
    return SOLE[0] * np.cos(yaw) + SOLE[1] * abs(np.sin(yaw))


# Worst cases included: the start toe 1 mm from the edge, the target heel 1 mm past it.
edges = st.builds(
    Edge,
    rise=st.one_of(st.floats(0.02, 0.2), st.floats(-0.2, -0.02)),
    stride=st.floats(0.001, 0.45),
    start_gap=st.floats(0.001, 0.3),
    yaw=st.floats(-0.3, 0.3),
).map(lambda e: dc.replace(e, stride=e.start_gap + SOLE[0] + half_length(e.yaw) + e.stride))
configs = st.builds(SwingConfig, lift_height=st.floats(0.05, 0.15),
                    edge_clearance=st.floats(0.005, 0.04))


@given(edges, configs)
def test_swing_clears_a_tread_edge_between_its_ends(edge, config):
    gaps, straddles = clearances(edge.swing(config), edge.terrain())
    assert gaps.min() >= -1e-9  # never below the terrain under the sole
    assert straddles.any()  # the sole passes over the edge ...
    assert gaps[straddles].min() >= config.edge_clearance - 1e-9  # ... edge_clearance above it


@pytest.mark.parametrize("rise", [0.1, -0.1])
def test_plain_shape_clips_the_edge(rise, monkeypatch):
    """Without the lift-before-move shape (every swing level), the toe stepping up from the
    edge and the heel stepping down onto it go through the tread corner."""
    gap = 0.001 if rise > 0 else 0.35 - 2 * SOLE[0] - 0.001  # toe, or target heel, at the edge
    edge = Edge(rise=rise, stride=0.35, start_gap=gap, yaw=0.0)
    monkeypatch.setattr(swing_module, "LEVEL_TOLERANCE", 1.0)
    gaps, _ = clearances(edge.swing(SwingConfig()), edge.terrain())
    assert gaps.min() < -0.02


@pytest.mark.parametrize("rise", [0.004, -0.004, 0.0])
def test_level_swing_moves_over_the_whole_single_support(rise):
    swing = Edge(rise=rise, stride=0.4, start_gap=0.0, yaw=0.0).swing(SwingConfig())
    assert (swing.planar.t0, swing.planar.t0 + swing.planar.T) == pytest.approx((T0, T1))


@pytest.mark.parametrize("rise", [0.1, -0.1])
def test_stair_swing_lifts_before_it_moves_and_stops_before_it_lowers(rise):
    config = SwingConfig(lift_height=0.08, edge_clearance=0.02)
    swing = Edge(rise=rise, stride=0.6, start_gap=0.05, yaw=0.0).swing(config)
    t_a, t_b = swing.planar.t0, swing.planar.t0 + swing.planar.T
    assert T0 < t_a < t_b < T1
    high = abs(rise)  # the higher end: the target stepping up, the start stepping down
    for t in (t_a, t_b):
        assert swing.sample(t).p[2] == pytest.approx(high + config.edge_clearance, abs=1e-9)
    mid = swing.sample(0.5 * (T0 + T1))
    assert mid.p[2] == pytest.approx(high + config.lift_height)
    end = swing.sample(T1)
    np.testing.assert_allclose(end.p, [0.6, 0.0, max(0.0, rise)], atol=1e-9)
    np.testing.assert_allclose(end.v, 0.0, atol=1e-9)


@given(st.sampled_from([0.1, -0.1]), st.floats(T0 + 0.01, T1 - 0.1),
       st.floats(-0.01, 0.01), st.floats(-0.01, 0.01))
def test_retargeted_stair_swing_is_continuous_and_still_clears(rise, t_replan, dx, dy):
    # 4 cm between the soles and the edge, as in diagrams/stairs.yaml; the MPC moves by 1 cm
    edge = Edge(rise=rise, stride=0.35, start_gap=0.04, yaw=0.0)
    swing = edge.swing(SwingConfig())
    moved = dc.replace(swing.target, x=swing.target.x + dx, y=swing.target.y + dy, yaw=0.05)
    new = swing.retarget(t_replan, moved)
    a, b = swing.sample(t_replan), new.sample(t_replan)
    np.testing.assert_allclose(a.p, b.p, atol=1e-9)
    np.testing.assert_allclose(a.v, b.v, atol=1e-9)
    np.testing.assert_allclose(a.a, b.a, atol=1e-6)
    assert (a.yaw, a.yaw_rate) == pytest.approx((b.yaw, b.yaw_rate), abs=1e-9)
    end = new.sample(T1)
    np.testing.assert_allclose(end.p, [moved.x, moved.y, moved.z], atol=1e-9)
    assert end.yaw == pytest.approx(0.05)
    # x-y move no earlier than before: the foot still lifts first
    before = new.sample_many(np.linspace(T0, swing.planar.t0, 50))
    np.testing.assert_allclose(before.p[:, :2], [[edge.x0, 0.0]] * 50, atol=1e-12)
    gaps, _ = clearances(new, edge.terrain(), t_from=t_replan)  # z is replanned from t_replan
    assert gaps.min() >= -1e-9


@given(st.floats(-1.0, 1.0))
def test_edge_clearance_must_be_below_the_lift_height(value):
    config = SwingConfig(lift_height=0.08, edge_clearance=value)
    if 0.0 <= value < 0.08:
        config.validate()
    else:
        with pytest.raises(ConfigError,
                           match=r"swing.edge_clearance = .*: must be in \[0, 0.08\) m"):
            config.validate()


def _measure(p, vz=0.0):
    return lambda side: (np.array(p), 0.0, vz)


@pytest.mark.parametrize("ground_z, height", [(0.0, 0.1), (0.0, -0.12), (0.3, 0.0),
                                              (0.12, -0.12), (0.0, 0.0)])
def test_touchdown_is_detected_at_the_target_height(ground_z, height):
    plan = generate_walk(WalkConfig(num_steps=2, ground_z=ground_z, step_heights=[height, 0.0]))
    config = ContactConfig()
    step = plan.steps[0]
    z = step.z
    start = [plan.initial_left.x, plan.initial_left.y, ground_z]
    swinging = advance(initial_contact_state(), plan, plan.liftoff_time(0), _measure(start),
                       config)
    assert swinging.swing is not None and swinging.swing.target.z == pytest.approx(z)
    t = plan.liftoff_time(0) + 0.9 * plan.single_support_duration(0)
    xy = [step.x, step.y]
    landed = advance(swinging, plan, t, _measure([*xy, z + 0.001]), config)
    assert landed.contact["left"] and landed.touchdowns[-1].position[2] == pytest.approx(z + 1e-3)
    above = advance(swinging, plan, t, _measure([*xy, z + 0.01]), config)
    assert above.swing is not None
    rising = advance(swinging, plan, t, _measure([*xy, z + 0.001], vz=0.05), config)
    assert rising.swing is not None
