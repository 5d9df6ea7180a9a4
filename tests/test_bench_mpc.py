import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_bench_mpc_quick_writes_json_and_table(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "drake_dcm.cli", "bench", "mpc", "--out", str(tmp_path), "--quick",
         "--solves", "4", "--m", "1", "2", "--no-gurobi"],
        capture_output=True, text=True, cwd=ROOT, check=False)
    assert proc.returncode == 0, proc.stderr
    report = json.loads((tmp_path / "bench.json").read_text())
    assert report["quick"] is True
    for m in ("1", "2"):
        e = report["per_m"][m]
        assert e["solves"] == 4 and e["status"] == {"optimal": 4}
        for key in ("median_ms", "p90_ms", "p99_ms", "max_ms", "scip_median_ms"):
            assert e[key] > 0
        assert e["max_rel_gap"] <= 1e-6
        c = report["per_m_cop"][m]
        assert c["solves"] == 4 and c["status"] == {"optimal": 4}
        assert c["with_window"]["median_ms"] >= c["median_ms"] > 0
        assert c["max_rel_gap"] is None or c["max_rel_gap"] <= 1e-6
        r = report["per_m_recovery"][m]
        assert r["solves"] == 4 and r["status"] == {"optimal": 4}
        assert r["median_ms"] >= r["without_windows"]["median_ms"] > 0
        assert r["process"]["max_ms"] >= r["process"]["median_ms"] > 0
        assert r["solved_max"] >= 1
        assert r["max_rel_gap"] is None or r["max_rel_gap"] <= 1e-6
    assert "max_rel_gap" in proc.stdout and "CoP form" in proc.stdout
    assert "recovery form" in proc.stdout and "process time median" in proc.stdout
