"""Run metrics on synthetic arrays with closed-form answers, the MPC update count against
Drake's event order, and summary.json written from a RunSummary."""

import dataclasses as dc
import json
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from drake_dcm.footsteps import Footstep
from drake_dcm.geometry import convex_hull
from drake_dcm.robot.config import REPO_ROOT
from drake_dcm.run_metrics import (
    adjustment_extremes,
    capture_margins,
    close_update_log,
    distance_outside,
    error_stats,
    expected_updates,
    margin_inside,
    signed_distance,
    step_adjustment,
    support_polygons,
)
from drake_dcm.runner import run_scenario
from drake_dcm.scenario import load_simulation_scenario
from drake_dcm.sim_output import RunSummary, push_label

#: a 0.2 m x 0.1 m sole centred on its frame
SOLE = np.array([[0.1, 0.05], [0.1, -0.05], [-0.1, 0.05], [-0.1, -0.05]])
CORNERS = {"left": SOLE, "right": SOLE}
SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_error_stats():
    e = np.array([3.0, 4.0, 0.0, 12.0])
    assert dc.astuple(error_stats(e[:2])) == pytest.approx((math.sqrt(12.5), 4.0))
    assert dc.astuple(error_stats(e, e < 10)) == pytest.approx((math.sqrt(25.0 / 3.0), 4.0))
    assert dc.astuple(error_stats(e, np.zeros(4, bool))) == (None, None)


def test_step_adjustment_in_the_stance_frame():
    # stance right foot facing +y: its x axis is world +y, its +y (a left step's outward)
    # is world -x
    stance = Footstep("right", 0.0, 0.0, 0.0, math.pi / 2)
    nominal = Footstep("left", -0.2, 0.3, 0.0, math.pi / 2)
    a = step_adjustment(3, nominal, stance, np.array([-0.25, 0.4, math.pi / 2 + 0.1]))
    assert (a.step, a.side) == (3, "left")
    assert (a.dx, a.dy, a.dyaw) == pytest.approx((-0.05, 0.1, 0.1))
    assert (a.forward, a.outward) == pytest.approx((0.1, 0.05))
    # a right step from a left foot facing +x: outward is world -y; yaw wraps
    stance = Footstep("left", 0.0, 0.1, 0.0, 0.0)
    nominal = Footstep("right", 0.2, -0.1, 0.0, -3.1)
    a = step_adjustment(2, nominal, stance, np.array([0.22, -0.07, 3.1]))
    assert (a.forward, a.outward) == pytest.approx((0.02, -0.03))
    assert a.dyaw == pytest.approx(6.2 - 2 * math.pi)


def test_adjustment_extremes_are_magnitudes_per_direction():
    stance = Footstep("right", 0.0, 0.0, 0.0, 0.0)
    nominal = Footstep("left", 0.2, 0.2, 0.0, 0.0)
    steps = [step_adjustment(1, nominal, stance, np.array([0.19, 0.3, 0.05])),
             step_adjustment(2, nominal, stance, np.array([0.2, 0.18, -0.2]))]
    x = adjustment_extremes(steps)
    assert (x.outward, x.inward, x.forward, x.backward, x.yaw) == pytest.approx(
        (0.1, 0.02, 0.0, 0.01, 0.2))
    assert dc.astuple(adjustment_extremes([])) == (0.0,) * 5


def test_convex_hull_and_signed_distance():
    hull = convex_hull(np.vstack([SQUARE, [[0.5, 0.5], [0.2, 0.7]]]))
    assert len(hull) == 4
    area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
    assert area == pytest.approx(1.0)  # counter-clockwise
    assert signed_distance([0.5, 0.5], hull) == pytest.approx(-0.5)
    assert signed_distance([0.9, 0.3], hull) == pytest.approx(-0.1)
    assert signed_distance([2.0, 0.5], hull) == pytest.approx(1.0)
    assert signed_distance([2.0, 2.0], hull) == pytest.approx(math.sqrt(2.0))
    assert signed_distance([1.0, 0.4], hull) == pytest.approx(0.0)


def test_support_polygons_follow_contacts_and_touchdowns():
    initial = np.array([[0.0, 0.1, 0.0, 0.0], [0.0, -0.1, 0.0, 0.0]])
    t = np.array([0.0, 1.0, 2.0, 3.0])
    contact = np.array([[1, 1], [0, 1], [1, 1], [0, 0]], dtype=float)
    # the left foot touches down 0.3 m ahead at t = 1.5
    polys = support_polygons(t, contact, initial, np.array([1.5]), np.array(["left"]),
                             np.array([[0.3, 0.1, 0.0, 0.0]]), CORNERS)
    assert polys[3] is None
    assert np.ptp(polys[0], axis=0) == pytest.approx([0.2, 0.3])  # both initial feet
    assert np.ptp(polys[1], axis=0) == pytest.approx([0.2, 0.1])  # the right foot alone
    assert polys[2][:, 0].max() == pytest.approx(0.4)  # the left foot's new place
    dcm = np.array([[0.0, 0.0], [0.0, 0.0], [0.2, 0.0], [0.0, 0.0]])
    out = distance_outside(dcm, polys)
    assert out[:3] == pytest.approx([0.0, 0.05, 0.0]) and math.isnan(out[3])
    # the CoP at the right foot's centre: 5 cm inside its sole's edge (alone, or with the
    # left foot beside it); at (0.2, 0) the nearest edge of the staggered stance is the
    # slanted one from the right sole's corner (0.1, -0.15) to the left's (0.4, 0.05)
    margins = margin_inside(np.array([[0.0, -0.1], [0.0, -0.1], [0.2, 0.0], [0.0, 0.0]]), polys)
    assert margins[:3] == pytest.approx([0.05, 0.05, abs(0.3 * 0.15 - 0.2 * 0.1)
                                         / math.hypot(0.3, 0.2)])


def test_capture_margin_at_touchdown():
    initial = np.array([[0.0, 0.1, 0.0, 0.0], [0.0, -0.1, 0.0, 0.0]])
    t = np.array([0.0, 1.0, 2.0])
    dcm = np.array([[0.0, 0.0], [0.2, 0.0], [0.2, 0.5]])
    # touchdown at t = 1 and t = 1.5 (DCM interpolated to (0.2, 0.25))
    margins = capture_margins(t, dcm, initial, np.array([1.0, 1.5]),
                              np.array(["left", "right"]),
                              np.array([[0.3, 0.1, 0.0, 0.0], [0.3, -0.1, 0.0, 0.0]]), CORNERS)
    # first: the hull of the left sole at x = 0.3 and the right one at 0: the DCM (0.2, 0) is
    # inside; its nearest edge is the slanted one from (0.1, -0.15) to (0.4, 0.05)
    expected = abs(0.3 * 0.15 - 0.2 * 0.1) / math.hypot(0.3, 0.2)
    # second: both feet at x = 0.3, the DCM 0.1 m beyond their outer edge y = 0.15
    assert margins == pytest.approx([expected, -0.1])


def test_expected_update_count():
    assert expected_updates(0.0, 0.05) == 0
    assert expected_updates(0.3, 0.05) == 6  # at 0, 0.05, ..., 0.25; the one at 0.3 is after
    assert expected_updates(0.32, 0.05) == 7
    assert expected_updates(10.999999999999977, 0.05) == 220


class _Counter(LeafSystem):
    """Counts its periodic updates (like DcmMpc's update count) and outputs the count."""

    def __init__(self, period):
        super().__init__()
        self._n = self.DeclareDiscreteState(1)
        self.DeclareStateOutputPort("count", self._n)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)

    def _update(self, context, state):
        state.get_mutable_discrete_state(self._n).set_value(
            context.get_discrete_state(self._n).value() + 1)


class _StopAt(LeafSystem):
    """Stops the simulation in a periodic update at `t_stop` (like the fall detector)."""

    def __init__(self, period, t_stop):
        super().__init__()
        self._t_stop = t_stop
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._check)
        self.DeclareVectorOutputPort("dummy", BasicVector(1), lambda c, o: o.SetAtIndex(0, 0.0))

    def _check(self, context, state):
        if context.get_time() >= self._t_stop - 1e-12:
            return EventStatus.ReachedTermination(self, "stop")
        return EventStatus.Succeeded()


@pytest.mark.parametrize(("t_stop", "on_update"), [(0.5, True), (1.15, True), (3.3, True),
                                                   (0.32, False)])
def test_update_count_agrees_when_a_stop_lands_on_an_update(t_stop, on_update):
    builder = DiagramBuilder()
    counter = builder.AddSystem(_Counter(0.05))
    builder.AddSystem(_StopAt(0.01, t_stop))
    logger = LogVectorOutput(counter.get_output_port(), builder, 0.05)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.Initialize()
    simulator.AdvanceTo(5.0)
    root = simulator.get_context()
    t_end = root.get_time()
    assert t_end == pytest.approx(t_stop)
    final = counter.get_output_port().Eval(counter.GetMyContextFromRoot(root))
    data = logger.FindLog(root)
    mpc_t, stats = close_update_log(data.sample_times(), data.data().T, t_end, final)
    assert stats[-1, 0] == expected_updates(t_end, 0.05) == math.ceil(t_stop / 0.05 - 1e-9)
    assert mpc_t[-1] == pytest.approx(t_end)
    # a stop on an update time runs with that update, which never acts on the run: the
    # context's final count is one more; off an update time it is the count
    assert final[0] == stats[-1, 0] + (1 if on_update else 0)


def test_push_label():
    scenario = load_simulation_scenario(REPO_ROOT / "diagrams/fig10_diagonal_push.yaml")
    f = scenario.push.force
    label = push_label(scenario.push)
    assert f"{math.hypot(f[0], f[1]):.0f} N" in label
    assert f"{math.degrees(math.atan2(f[1], f[0])):.0f} deg" in label
    assert label.endswith(f"{scenario.push.duration:g} s")


def test_summary_json_is_the_run_summary(tmp_path):
    """A 1 s MPC walk (no push yet): strict JSON, nulls for the after-push measures, the
    summary's fields, and the update count."""
    scenario = load_simulation_scenario(REPO_ROOT / "diagrams/fig9_lateral_push.yaml")
    scenario.run.duration = 1.0
    scenario.run.figures = False
    summary = run_scenario(scenario, tmp_path, progress=False)

    def no_constant(name):
        raise AssertionError(f"summary.json holds {name}")

    written = json.loads((tmp_path / "summary.json").read_text(), parse_constant=no_constant)
    assert written == summary
    assert list(written) == [f.name for f in dc.fields(RunSummary)]
    assert written["mpc_updates"] == written["mpc_expected_updates"] == 20
    assert written["dcm_error_vs_nominal_after_push_m"] == {"rms": None, "max": None}
    assert written["capture_margin_after_push_min_m"] is None
    assert written["dcm_error_vs_tracker_m"]["rms"] < 0.01
    assert written["dcm_error_vs_nominal_m"]["max"] >= written["dcm_error_vs_nominal_m"]["rms"]
    assert written["steps_taken"] == 0 and written["step_adjustments"] == []
    assert written["cop_margin_min_m"] > 0.0  # double support: the CoP well inside


def test_run_summary_json_has_null_never_nan():
    empty = RunSummary(**{f.name: None for f in dc.fields(RunSummary)})
    summary = dc.replace(empty, t_end=np.float64(2.5), wall_time_s=math.inf,
                         dcm_error_vs_nominal_m=error_stats(np.array([math.nan, 1.0])),
                         capture_margins_m=[0.1, math.nan], mpc_updates=np.int64(3))
    text = summary.to_json()
    assert "NaN" not in text and "Infinity" not in text
    written = json.loads(text)
    assert written["t_end"] == 2.5 and written["wall_time_s"] is None
    assert written["dcm_error_vs_nominal_m"] == {"rms": None, "max": None}
    assert written["capture_margins_m"] == [0.1, None] and written["mpc_updates"] == 3


@pytest.mark.slow
def test_fall_on_an_update_time_counts_the_updates_before_it(tmp_path):
    """fig9's push at 325 N (the MPC falls) ends on an update time, 6.85 s: the update that
    ran with the fall is not counted."""
    scenario = load_simulation_scenario(REPO_ROOT / "diagrams/fig9_lateral_push.yaml")
    scenario.push.force = [0.0, 325.0, 0.0]
    scenario.run.figures = False
    summary = run_scenario(scenario, tmp_path, progress=False)
    assert summary["fell"]
    periods = summary["t_end"] / scenario.mpc.update_period
    assert periods == pytest.approx(round(periods), abs=1e-9)
    assert summary["mpc_updates"] == summary["mpc_expected_updates"] == round(periods)
    # the steps after the fall are not counted; the largest adjustment here is inward
    assert summary["steps_taken"] == len(summary["step_adjustments"]) < 6
    assert summary["adjustment_extremes"]["inward"] > summary["adjustment_extremes"]["outward"]
