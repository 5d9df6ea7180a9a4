"""All state lives in the Context: contexts of one diagram do not interfere.

Two simulators on one diagram, advanced in turns, log what one alone logs,
and a context cloned mid-run reproduces the rest of the run, with fixed
footsteps and with the MPC. Only the wall-clock timings (the WBC's tick time
in "solver_stats", the MPC's solve time in "mpc_stats") may differ.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import InitializeParams, Simulator

from drake_dcm.diagram import build_diagram
from drake_dcm.mpc.stats import STATS
from drake_dcm.robot.config import REPO_ROOT
from drake_dcm.scenario import load_simulation_scenario
from drake_dcm.wbc.stats import WbcStats

DURATION = 1.6  # s: standing, the first lift-off and part of the first swing
WALL_CLOCK = {"solver_stats": WbcStats.get_fields().index("tick_s"),
              "mpc_stats": STATS.index("solve_ms")}  # rows of timings


@pytest.fixture(scope="module", params=["walk_fixed", "fig9_lateral_push", "fig9_recovery"])
def rig(request):
    scenario = load_simulation_scenario(REPO_ROOT / "diagrams" / f"{request.param}.yaml")
    scenario.run.duration = DURATION
    return build_diagram(scenario)


def _simulator(diagram, handles, context=None, base_velocity: float = 0.0) -> Simulator:
    """A simulator from the standing pose (moving forward at `base_velocity`, m/s), or from a
    clone of a running `context`."""
    if context is not None:  # a clone of a running context: its initialization is done
        simulator = Simulator(diagram, context)
        simulator.Initialize(InitializeParams(suppress_initialization_events=True))
        return simulator
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    plant_context = handles.plant.GetMyMutableContextFromRoot(root)
    handles.plant.SetPositions(plant_context, handles.q0)
    v = np.zeros(handles.plant.num_velocities())
    v[3] = base_velocity  # the floating base's translational velocity along x (world)
    handles.plant.SetVelocities(plant_context, v)
    simulator.Initialize()
    return simulator


def _logs(handles, simulator) -> dict[str, np.ndarray]:
    context = simulator.get_context()
    logs = {name: logger.FindLog(context).data().copy()
            for name, logger in handles.loggers.items()}
    for name, row in WALL_CLOCK.items():
        if name in logs:
            logs[name] = np.delete(logs[name], row, axis=0)
    logs["time"] = handles.loggers["com"].FindLog(context).sample_times().copy()
    return logs


def _assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.fixture(scope="module")
def alone(rig):
    diagram, handles = rig
    simulator = _simulator(diagram, handles)
    simulator.AdvanceTo(DURATION)
    logs = _logs(handles, simulator)
    assert logs["contact"].min() == 0.0  # a foot swings: the sequencer and swing are exercised
    return logs


def test_two_contexts_advanced_in_turns(rig, alone):
    diagram, handles = rig
    a, b = _simulator(diagram, handles), _simulator(diagram, handles)
    for t in np.arange(0.1, DURATION + 1e-9, 0.1):
        a.AdvanceTo(min(t, DURATION))
        b.AdvanceTo(min(t + 0.05, DURATION))  # b runs ahead of a, never at the same time
    b.AdvanceTo(DURATION)
    _assert_same(_logs(handles, a), alone)
    _assert_same(_logs(handles, b), alone)


def test_a_context_beside_another_run(rig, alone):
    """The other context starts moving (another DCM, other MPC programs all along): what the
    systems keep between calls is per call, or in the Context."""
    diagram, handles = rig
    a, b = _simulator(diagram, handles), _simulator(diagram, handles, base_velocity=0.05)
    for t in np.arange(0.05, DURATION + 1e-9, 0.05):
        b.AdvanceTo(min(t, DURATION))
        a.AdvanceTo(min(t, DURATION))
    logs_b = _logs(handles, b)
    assert np.abs(logs_b["com"] - alone["com"]).max() > 1e-3  # b's run is another one
    _assert_same(_logs(handles, a), alone)


def test_cloned_context_reproduces_the_run(rig, alone):
    diagram, handles = rig
    first = _simulator(diagram, handles)
    first.AdvanceTo(0.735)  # off the log grid (a new simulator publishes at its start)
    clone = _simulator(diagram, handles, first.get_context().Clone())
    first.AdvanceTo(DURATION)
    clone.AdvanceTo(DURATION)
    _assert_same(_logs(handles, clone), alone)
    _assert_same(_logs(handles, first), alone)
