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


@pytest.fixture(scope="module", params=["walk_fixed", "fig9_lateral_push"])
def rig(request):
    scenario = load_simulation_scenario(REPO_ROOT / "diagrams" / f"{request.param}.yaml")
    scenario.run.duration = DURATION
    return build_diagram(scenario)


def _simulator(diagram, handles, context=None) -> Simulator:
    if context is not None:  # a clone of a running context: its initialization is done
        simulator = Simulator(diagram, context)
        simulator.Initialize(InitializeParams(suppress_initialization_events=True))
        return simulator
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    handles.plant.SetPositions(handles.plant.GetMyMutableContextFromRoot(root), handles.q0)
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


def test_cloned_context_reproduces_the_run(rig, alone):
    diagram, handles = rig
    first = _simulator(diagram, handles)
    first.AdvanceTo(0.735)  # off the log grid (a new simulator publishes at its start)
    clone = _simulator(diagram, handles, first.get_context().Clone())
    first.AdvanceTo(DURATION)
    clone.AdvanceTo(DURATION)
    _assert_same(_logs(handles, clone), alone)
    _assert_same(_logs(handles, first), alone)
