import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "drake_dcm.cli", *args], capture_output=True,
                          text=True, cwd=ROOT, check=False)


def test_reference_command_writes_npz_and_png(tmp_path):
    proc = run_cli("reference", "diagrams/reference_walk.yaml", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["num_steps"] == 6
    data = np.load(tmp_path / "reference.npz")
    assert data["dcm"].shape == data["vrp"].shape == (len(data["t"]), 3)
    assert np.allclose(data["omega"], np.sqrt(9.81 / 0.925), atol=1e-12)
    # the DCM ends at rest on the final VRP, midway between the last two feet
    assert np.allclose(data["dcm"][-1], data["vrp"][-1])
    assert data["footsteps"].shape == (6, 4)
    assert (tmp_path / "reference.png").stat().st_size > 10_000


def test_bad_scenario_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("plan:\n  walk:\n    step_duration: -1\n")
    proc = run_cli("reference", str(bad), "--out", str(tmp_path))
    assert proc.returncode == 2
    assert "plan.walk.step_duration = -1.0 s: must be in (0, 10] s" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_help_lists_subcommands():
    proc = run_cli("--help")
    assert proc.returncode == 0 and "reference" in proc.stdout


def test_reference_and_plan_read_simulation_scenarios(tmp_path):
    """One schema: a closed-loop scenario (robot, push, run sections) plans too."""
    proc = run_cli("reference", "diagrams/fig9_lateral_push.yaml", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["scenario"] == "fig9_lateral_push"
    proc = run_cli("plan", "diagrams/small_walk.yaml", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "plan.json").read_text())["status"] == "optimal"
