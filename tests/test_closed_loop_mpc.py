"""The paper's closed-loop experiments (Figs. 7-10) with the MPC in the loop, from summary.json."""

import json
import subprocess
import sys

import numpy as np
import pytest

from drake_dcm.diagram import build_diagram
from drake_dcm.robot.config import REPO_ROOT
from drake_dcm.runner import run_scenario
from drake_dcm.scenario import load_simulation_scenario
from drake_dcm.systems.dcm_mpc import DcmMpc
from drake_dcm.systems.push import PushSource

DIAGRAMS = REPO_ROOT / "diagrams"


def run(name, out, **changes):
    scenario = load_simulation_scenario(DIAGRAMS / f"{name}.yaml")
    for key, value in changes.items():
        section, field = key.split("__")
        setattr(getattr(scenario, section), field, value)
    summary = run_scenario(scenario, out, progress=False)
    return summary, np.load(out / "log.npz")


@pytest.fixture(scope="module")
def fig9(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig9")
    return (*run("fig9_lateral_push", out), out)


def assert_walked_with_mpc(summary):
    assert not summary["fell"], summary["fall_reason"]
    assert summary["steps_taken"] == summary["steps_planned"] == 6
    assert summary["mpc_enabled"] and summary["mpc_failures"] == 0
    # the MPC ran at every 0.05 s update of the run
    assert summary["mpc_updates"] == summary["mpc_expected_updates"]
    assert summary["mpc_updates"] >= round(summary["t_end"] / 0.05) - 1


def test_fig7_fast_walk(tmp_path):
    summary, _ = run("fig7_fast_walk", tmp_path)
    assert_walked_with_mpc(summary)


def test_fig8_turning_walk(tmp_path):
    summary, _ = run("fig8_turning_walk", tmp_path)
    assert_walked_with_mpc(summary)
    assert summary["final_yaw_rad"] == pytest.approx(0.9, abs=0.05)


def test_fig9_lateral_push_outward_step_then_back_to_nominal(fig9):
    summary, log, _ = fig9
    assert_walked_with_mpc(summary)
    assert summary["push"]["force_N"] == [0.0, 200.0, 0.0] and summary["push"]["step"] == 3
    # the push comes midway through step 3 (index 2): that step lands outward
    adjust = summary["step_adjustments"]
    assert [a["step"] for a in adjust] == [1, 2, 3, 4, 5, 6]
    assert adjust[2]["outward"] > 0.05 and adjust[2]["side"] == "left"
    # a left step on a straight walk along +x: outward is +y in both frames
    assert adjust[2]["dy"] == pytest.approx(adjust[2]["outward"])
    assert summary["adjustment_extremes"]["outward"] == pytest.approx(adjust[2]["outward"])
    # the MPC narrows the unpushed steps: the largest inward adjustment is a positive number
    inward = max(-a["outward"] for a in adjust)
    assert summary["adjustment_extremes"]["inward"] == pytest.approx(inward) and inward > 0
    # a comparable capturability measure: after the push the DCM still lands inside the
    # double support at every touchdown
    assert summary["capture_margin_after_push_min_m"] > 0.0
    assert summary["dcm_error_vs_nominal_after_push_m"]["max"] > 0.05
    # within two steps of the push the touchdowns are back within 2 cm of the nominal plan
    after = [e for i, e in zip(log["touchdown_step"], summary["touchdown_errors_vs_nominal_m"],
                               strict=True) if i >= 4]
    assert len(after) == 2 and max(after) < 0.02


def test_fig9_logs(fig9):
    summary, log, out = fig9
    n = 6
    assert log["steps_nominal"].shape == (n, 3)
    assert log["steps_adjusted"].shape[1:] == (n, 3) and len(log["steps_adjusted"]) > 100
    assert len(log["mpc_solve_ms"]) == len(log["mpc_status"]) >= summary["mpc_updates"] - 1
    assert np.all(log["mpc_status"] == 0)
    pushed = np.linalg.norm(log["push_force"], axis=1) > 0
    t_push = log["t"][pushed]
    assert t_push[0] == pytest.approx(summary["push"]["start_s"], abs=0.011)
    assert t_push[-1] - t_push[0] == pytest.approx(0.1, abs=0.011)
    header = (out / "signals.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["t", "com_x", "com_y", "com_z"] and "push_force_y" in header
    assert (out / "mpc.csv").read_text().startswith("t,updates,failures,solve_ms,status")
    for png in ("dcm.png", "footsteps.png", "com.png"):
        assert (out / png).stat().st_size > 10_000


def test_fig10_diagonal_push_outward_and_forward(tmp_path):
    summary, _ = run("fig10_diagonal_push", tmp_path)
    assert_walked_with_mpc(summary)
    adjust = summary["step_adjustments"][2]
    assert adjust["outward"] > 0.03 and adjust["forward"] > 0.02


def test_forced_solver_failure_walks_on_the_nominal_plan(tmp_path):
    summary, log = run("fig7_fast_walk", tmp_path, mpc__force_failure=True)
    assert not summary["fell"] and summary["steps_taken"] == 6
    assert summary["mpc_failures"] == summary["mpc_updates"] > 100
    assert all(a[k] == 0.0 for a in summary["step_adjustments"]
               for k in ("dx", "dy", "dyaw", "forward", "outward"))
    assert max(summary["touchdown_errors_vs_nominal_m"]) < 0.01
    assert np.all(log["mpc_status"] == 3)


def test_only_the_push_and_the_wbc_drive_the_plant():
    scenario = load_simulation_scenario(DIAGRAMS / "fig9_lateral_push.yaml")
    diagram, handles = build_diagram(scenario)
    plant = handles.plant
    query = plant.get_geometry_query_input_port().get_index()
    driven = {port: src for (system, port), (src, _) in diagram.connection_map().items()
              if system is plant and port != query}
    assert driven == {plant.get_actuation_input_port().get_index(): handles.wbc,
                      plant.get_applied_spatial_force_input_port().get_index():
                      diagram.GetSubsystemByName("push")}
    assert isinstance(diagram.GetSubsystemByName("push"), PushSource)
    assert isinstance(handles.mpc, DcmMpc)


def test_no_mpc_flag_gives_the_fixed_footstep_baseline(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "drake_dcm.cli", "simulate", "diagrams/fig9_lateral_push.yaml",
         "--out", str(tmp_path), "--no-mpc", "--scenario-text", "{run: {duration: 2.0}}",
         "--no-figures", "--quiet"],
        capture_output=True, text=True, cwd=REPO_ROOT, check=False)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert not summary["mpc_enabled"] and summary["mpc_updates"] == 0
    assert summary["mpc_solve_ms"] is None


def test_diagram_command_writes_graphviz(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "drake_dcm.cli", "diagram", "diagrams/fig9_lateral_push.yaml",
         "--out", str(tmp_path)], capture_output=True, text=True, cwd=REPO_ROOT, check=False)
    assert proc.returncode == 0, proc.stderr
    dot = (tmp_path / "fig9_lateral_push.dot").read_text()
    for name in ("dcm_mpc", "omega_planner", "dcm_tracker", "wbc", "estimator", "push", "plant"):
        assert f"name={name}" in dot


def test_mpc_runs_are_deterministic():
    """Same scenario, same logs: all but the wall-clock timings (WBC tick, MPC solve)."""
    from drake_dcm.mpc.stats import STATS
    from drake_dcm.runner import simulate
    from drake_dcm.sim_output import collect_log

    scenario = load_simulation_scenario(DIAGRAMS / "fig9_lateral_push.yaml")
    scenario.run.duration = 4.8  # through the push at 4.525 s
    logs = []
    for _ in range(2):
        diagram, handles = build_diagram(scenario)
        logs.append(collect_log(handles, simulate(diagram, handles, progress=False)))
    timing = STATS.index("solve_ms")
    for key in logs[0]:
        a, b = logs[0][key], logs[1][key]
        if key in ("wbc_tick_s", "mpc_solve_ms"):
            continue
        if key == "mpc_stats":
            a, b = np.delete(a, timing, axis=1), np.delete(b, timing, axis=1)
        np.testing.assert_array_equal(a, b, err_msg=key)
