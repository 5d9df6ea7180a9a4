"""Closed-loop walks on terrain (diagrams/stairs.yaml, step_down.yaml), from summary.json."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from drake_dcm.geometry import GRAVITY
from drake_dcm.robot.config import REPO_ROOT
from drake_dcm.runner import run_scenario
from drake_dcm.scenario import load_simulation_scenario
from drake_dcm.terrain import footprint_heights

DIAGRAMS = REPO_ROOT / "diagrams"
SOLE = (0.135, 0.08)  # half length and width of the humanoid's sole, corner spheres included (m)
MARGIN = 0.035  # m of tread around every nominal sole, for the MPC's step adjustments


@pytest.mark.parametrize("name", ["stairs", "step_down"])
def test_every_planned_sole_has_room_on_one_level(name):
    """Each nominal step lies, grown by MARGIN on every side, on terrain of its own height."""
    scenario = load_simulation_scenario(DIAGRAMS / f"{name}.yaml")
    plan = scenario.plan.build()
    grown = (SOLE[0] + MARGIN, SOLE[1] + MARGIN)
    for i, step in enumerate([plan.initial_left, plan.initial_right, *plan.steps]):
        lo, hi = footprint_heights(scenario.plant.terrain, step.xy, step.yaw, grown)
        assert lo == pytest.approx(step.z) and hi == pytest.approx(step.z), (i, lo, hi)
    assert len({s.z for s in plan.steps}) >= 2  # the plan does change level


def run(name, out, mpc=True):
    scenario = load_simulation_scenario(DIAGRAMS / f"{name}.yaml")
    scenario.mpc.enabled = mpc
    summary = run_scenario(scenario, out, progress=False)
    assert summary == json.loads((out / "summary.json").read_text())
    return scenario, summary, np.load(out / "log.npz")


def assert_walked_on_the_treads(scenario, summary, log, max_touchdown_error):
    assert not summary["fell"], summary["fall_reason"]
    assert summary["steps_taken"] == summary["steps_planned"]
    assert summary["max_touchdown_error_m"] < max_touchdown_error
    # every foot landed flat on the level it was planned on, off the tread edges
    for i, foot in zip(log["touchdown_step"], log["touchdown_feet"], strict=True):
        lo, hi = footprint_heights(scenario.plant.terrain, foot[:2], foot[3], SOLE)
        planned = log["planned_feet"][i, 2]
        assert lo == pytest.approx(planned) and hi == pytest.approx(planned), (i, lo, hi)
        assert foot[2] == pytest.approx(planned, abs=0.005)
    # omega(t) follows the height changes, around sqrt(g / dz) on level ground
    level = math.sqrt(GRAVITY / scenario.reference.com_height)
    low, high = summary["omega_range_rad_s"]
    assert low < level - 0.1 and high > level + 0.1


def test_stairs_with_the_mpc(tmp_path):
    scenario, summary, log = run("stairs", tmp_path)
    assert_walked_on_the_treads(scenario, summary, log, max_touchdown_error=0.01)
    assert summary["mpc_enabled"] and summary["mpc_failures"] == 0
    assert summary["wbc_failures"] == 0
    assert summary["mpc_updates"] == summary["mpc_expected_updates"]
    assert summary["dcm_error_vs_tracker_m"]["rms"] < 0.01
    assert log["com"][:, 2].max() > 0.85 + 0.2 - 0.01  # the CoM climbed both stairs
    for png in ("dcm.png", "footsteps.png", "com.png"):
        assert (tmp_path / png).stat().st_size > 10_000


@pytest.mark.slow
def test_stairs_without_the_mpc(tmp_path):
    scenario, summary, log = run("stairs", tmp_path, mpc=False)
    assert not summary["mpc_enabled"]
    assert_walked_on_the_treads(scenario, summary, log, max_touchdown_error=0.01)


@pytest.mark.slow
@pytest.mark.parametrize("mpc", [True, False])
def test_step_down(tmp_path, mpc):
    scenario, summary, log = run("step_down", tmp_path, mpc=mpc)
    assert_walked_on_the_treads(scenario, summary, log, max_touchdown_error=0.01)
    assert summary["dcm_error_vs_tracker_m"]["rms"] < 0.02
