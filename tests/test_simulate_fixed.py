"""Closed-loop scenarios on fixed footsteps, asserted from their summary.json."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest
from pydrake.common.value import Value
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.systems.primitives import ConstantValueSource

from drake_dcm.cli import cmd_simulate
from drake_dcm.diagram import build_diagram
from drake_dcm.robot.config import REPO_ROOT
from drake_dcm.runner import run_scenario, simulate
from drake_dcm.scenario import load_simulation_scenario
from drake_dcm.sim_output import collect_log
from drake_dcm.validation import ConfigError

DIAGRAMS = REPO_ROOT / "diagrams"


def _run(name: str, out) -> dict:
    scenario = load_simulation_scenario(DIAGRAMS / f"{name}.yaml")
    summary = run_scenario(scenario, out, progress=False)
    assert json.loads((out / "summary.json").read_text()) == summary
    return summary


@pytest.fixture(scope="module")
def stand(tmp_path_factory):
    out = tmp_path_factory.mktemp("stand")
    return _run("stand", out), out


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    out = tmp_path_factory.mktemp("walk_fixed")
    return _run("walk_fixed", out), out


def test_stand_ten_seconds(stand):
    summary, _ = stand
    assert not summary["fell"]
    assert summary["t_end"] == pytest.approx(10.0)
    assert summary["com_xy_drift_m"] < 0.005
    assert summary["wbc_failures"] == 0
    assert (summary["robot_mass_kg"], summary["nq"], summary["nv"]) == (77.5, 39, 38)


def test_walk_fixed_fig9_gait(walk):
    summary, _ = walk
    assert not summary["fell"]
    assert summary["steps_taken"] == summary["steps_planned"] == 6
    assert len(summary["touchdown_errors_m"]) == 6
    assert max(summary["touchdown_errors_m"]) < 0.01
    assert summary["dcm_error_vs_tracker_m"]["rms"] < 0.03
    assert summary["wbc_failures"] == 0


def test_walk_fixed_outputs(walk):
    summary, out = walk
    for name in ("log.npz", "summary.json", "dcm.png", "com.png", "footsteps.png"):
        assert (out / name).is_file()
    log = np.load(out / "log.npz")
    for key in ("t", "com", "dcm", "dcm_ref", "ldot_d", "cop", "tau", "planned_feet",
                "touchdown_feet", "touchdown_targets"):
        assert key in log.files
    n = len(log["t"])
    assert log["com"].shape == (n, 3) and log["tau"].shape == (n, 32)
    assert log["planned_feet"].shape == (6, 4) and log["touchdown_feet"].shape == (6, 4)
    # The robot ends standing at the final feet, 1 m ahead.
    assert log["com"][-1, 0] == pytest.approx(1.0, abs=0.03)
    for key in ("scenario", "fell", "t_end", "steps_taken", "touchdown_errors_m",
                "dcm_error_vs_tracker_m", "dcm_error_vs_nominal_m", "real_time_factor",
                "robot_mass_kg", "nq", "nv"):
        assert key in summary


def test_walk_fixed_fast_fig7_gait(tmp_path):
    summary = _run("walk_fixed_fast", tmp_path)
    assert not summary["fell"]
    assert summary["steps_taken"] == 6


def _plant_inputs(diagram, plant) -> dict:
    """Connected plant input ports (index -> source system), besides the geometry query."""
    query = plant.get_geometry_query_input_port().get_index()
    return {port: src for (system, port), (src, _) in diagram.connection_map().items()
            if system is plant and port != query}


def test_torque_only_and_free_base():
    scenario = load_simulation_scenario(DIAGRAMS / "walk_fixed.yaml")
    diagram, handles = build_diagram(scenario)
    plant = handles.plant
    driven = _plant_inputs(diagram, plant)
    actuation = plant.get_actuation_input_port().get_index()
    assert driven == {actuation: handles.wbc}  # no applied forces, no generalized forces
    assert plant.GetFloatingBaseBodies() == {handles.robot.pelvis.index()}
    assert plant.num_actuated_dofs() == plant.num_velocities() - 6

    def push_source(builder, robot, plan):
        forces = Value[list[ExternallyAppliedSpatialForce_[float]]]([])
        return builder.AddSystem(ConstantValueSource(forces)).get_output_port()

    diagram, handles = build_diagram(scenario, push_source=push_source)
    driven = _plant_inputs(diagram, handles.plant)
    forces = handles.plant.get_applied_spatial_force_input_port().get_index()
    assert set(driven) == {actuation, forces}
    assert isinstance(driven[forces], ConstantValueSource)


def test_deterministic(tmp_path):
    scenario = load_simulation_scenario(DIAGRAMS / "walk_fixed.yaml")
    scenario.run.duration = 1.3
    logs = []
    for _ in range(2):
        diagram, handles = build_diagram(scenario)
        logs.append(collect_log(handles, simulate(diagram, handles, progress=False)))
    for key in logs[0]:
        if key != "wbc_tick_s":
            np.testing.assert_array_equal(logs[0][key], logs[1][key])


def test_cmd_simulate_short(tmp_path, capsys):
    args = argparse.Namespace(file=str(DIAGRAMS / "stand.yaml"), out=str(tmp_path),
                              scenario_text="{run: {duration: 0.5}}",
                              no_figures=True, quiet=True)
    assert cmd_simulate(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["t_end"] == pytest.approx(0.5) and not summary["fell"]
    assert (tmp_path / "log.npz").is_file() and not (tmp_path / "dcm.png").exists()


@pytest.mark.parametrize("text, field", [
    ("run:\n  duration: -1.0\n", "run.duration"),
    ("control:\n  period: 0.5\n", "control.period"),
    ("control:\n  wbc:\n    mu: 0.0\n", "control.wbc.mu"),
    ("plant:\n  multibody:\n    time_step: 0.1\n", "plant.multibody.time_step"),
    ("plant:\n  multibody:\n    time_stp: 0.1\n", "plant.multibody.time_stp"),
    ("robot:\n  nominal_com_height: 9.0\n", "robot.nominal_com_height"),
])
def test_scenario_errors_name_the_field(text, field):
    from drake_dcm.scenario import SimulationScenario
    from drake_dcm.yaml_input import load_yaml

    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_yaml(SimulationScenario, text="name: bad\n" + text)


def test_walk_torques_within_limits(walk):
    _, out = walk
    log = np.load(out / "log.npz")
    from pydrake.systems.framework import DiagramBuilder

    from drake_dcm.robot import PlantConfig, RobotConfig, add_robot_plant

    limits = add_robot_plant(DiagramBuilder(), RobotConfig(), PlantConfig()).robot.effort_limits
    assert np.all(np.abs(log["tau"]) <= limits + 1e-9)


def test_solver_failures_are_counted_not_fatal(tmp_path):
    """Every solve fails (test-only switch): the WBC holds its torques and counts, no crash."""
    scenario = load_simulation_scenario(DIAGRAMS / "stand.yaml")
    scenario.run.duration = 0.3
    scenario.run.figures = False
    scenario.run.stop_on_fall = False
    scenario.control.wbc.force_failure = True
    summary = run_scenario(scenario, tmp_path, progress=False)
    assert summary["t_end"] == pytest.approx(0.3)
    # One failure per control tick, including the initialisation solve (sampled at 0.3 s).
    assert summary["wbc_failures"] == pytest.approx(300, abs=2)


def test_fall_is_detected_and_ends_the_run(tmp_path):
    """Without torques (every solve fails, zero torques held) the robot collapses: the run stops."""
    scenario = load_simulation_scenario(DIAGRAMS / "stand.yaml")
    scenario.run.duration = 3.0
    scenario.run.figures = False
    scenario.control.wbc.force_failure = True
    summary = run_scenario(scenario, tmp_path, progress=False)
    assert summary["fell"] and summary["fall_reason"]
    assert summary["t_end"] < 3.0
    assert summary["fall_time"] == pytest.approx(summary["t_end"], abs=0.011)
