import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def plan(tmp_path, name):
    proc = subprocess.run([sys.executable, "-m", "drake_dcm.cli", "plan", f"diagrams/{name}.yaml",
                           "--out", str(tmp_path)], capture_output=True, text=True, cwd=ROOT,
                          check=False)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "plan.png").stat().st_size > 10_000
    return json.loads((tmp_path / "plan.json").read_text())


def test_fig5_adjusts_the_two_optimised_steps_only(tmp_path):
    out = plan(tmp_path, "fig5_turn_plan")
    assert out["status"] == "optimal" and out["gap"] <= 1e-6 and out["solve_ms"] > 0
    assert out["optimised_steps"] == [0, 1]
    nominal, adjusted = np.array(out["nominal_steps"]), np.array(out["adjusted_steps"])
    assert nominal.shape == adjusted.shape == (4, 3)
    assert nominal[-1, 2] == pytest.approx(0.6)
    moved = np.linalg.norm(adjusted[:, :2] - nominal[:, :2], axis=1)
    assert moved[:2].max() > 0.005 and np.all(moved[2:] == 0.0)


def test_fig6_low_step_weight_adjusts_all_steps_inward(tmp_path):
    out = plan(tmp_path, "fig6_six_step_plan")
    assert out["status"] == "optimal" and out["optimised_steps"] == list(range(6))
    nominal, adjusted = np.array(out["nominal_steps"]), np.array(out["adjusted_steps"])
    # inward = toward the walking line, measured across each nominal step's heading
    sides = [1, -1, 1, -1, 1, -1]  # left, right, ...
    lateral = []
    for j, s in enumerate(sides):
        normal = np.array([-np.sin(nominal[j, 2]), np.cos(nominal[j, 2])])
        lateral.append(s * (adjusted[j, :2] - nominal[j, :2]) @ normal)
    assert sum(d < -0.005 for d in lateral) >= 4, lateral
