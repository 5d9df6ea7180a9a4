"""Closed loop with step timing adaptation (diagrams/fig9_timing.yaml): the swing lands
earlier after a push, and the whole loop follows the retimed plan."""

import numpy as np
import pytest

from drake_dcm.robot.config import REPO_ROOT
from drake_dcm.runner import run_scenario
from drake_dcm.scenario import load_simulation_scenario

DIAGRAMS = REPO_ROOT / "diagrams"


def run(name, out, force=None, timing=None):
    scenario = load_simulation_scenario(DIAGRAMS / f"{name}.yaml")
    if force is not None:
        scenario.push.force = list(force)
    if timing is not None:
        scenario.mpc.timing.enabled = timing
    return scenario, run_scenario(scenario, out, progress=False), np.load(out / "log.npz")


def early_touchdowns(scenario, log):
    """How much earlier (s) than the nominal plan each step was detected landing."""
    plan = scenario.plan.build()
    return {int(i): plan.touchdown_time(int(i)) - t
            for i, t in zip(log["touchdown_step"], log["touchdown_time"], strict=True)}


def test_fig9_with_timing_lands_the_pushed_step_earlier(tmp_path):
    scenario, summary, log = run("fig9_timing", tmp_path)
    assert not summary["fell"], summary["fall_reason"]
    assert summary["steps_taken"] == 6 and summary["mpc_failures"] == 0
    assert summary["mpc_updates"] == summary["mpc_expected_updates"]
    early = early_touchdowns(scenario, log)
    # before the push the timing stays nominal (touchdown detection lands them ~0.06 s early);
    # the pushed step 3 lands at least 0.1 s earlier than that, and the later steps follow
    assert early[0] < 0.1 and early[1] < 0.1
    assert early[2] > early[1] + 0.1
    assert all(early[j] > early[1] + 0.1 for j in (3, 4, 5))
    # the step lands where the sequencer aimed it (the retimed swing reached its target)
    assert summary["max_touchdown_error_m"] < 0.01
    assert summary["step_adjustments"][2]["dy"] > 0.03


@pytest.mark.slow
def test_backward_push_survived_only_with_timing(tmp_path):
    force = [-400.0, 0.0, 0.0]
    _, with_timing, _ = run("fig9_timing", tmp_path / "timing", force=force)
    assert not with_timing["fell"], with_timing["fall_reason"]
    assert with_timing["steps_taken"] == 6
    _, fixed_timing, _ = run("fig9_timing", tmp_path / "fixed", force=force, timing=False)
    assert fixed_timing["fell"]
