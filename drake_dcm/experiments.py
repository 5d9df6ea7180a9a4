"""Experiment sweeps over scenarios: push magnitudes with and without the MPC.

`drake-dcm push-sweep FILE.yaml --forces N... --out DIR` reruns a push scenario
with the push scaled to each magnitude (same direction, body, timing and
duration), once with the MPC and once with fixed footsteps, and reports which
survive. Runs are independent and deterministic, so they run in parallel.
"""

from __future__ import annotations

import dataclasses as dc
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from drake_dcm.json_output import write_json
from drake_dcm.systems.push import MAX_PUSH_FORCE
from drake_dcm.validation import ConfigError, check_range


def _run_one(job: tuple[str, float, bool, str]) -> dict:
    from drake_dcm.simulation import load_simulation_scenario, run_scenario

    path, magnitude, mpc, out = job
    scenario = load_simulation_scenario(path)
    direction = np.array(scenario.push.force, dtype=float)
    scenario.push.force = list(magnitude * direction / np.linalg.norm(direction))
    scenario.mpc.enabled = mpc
    scenario.run.figures = False
    s = run_scenario(scenario, out, progress=False)
    return {"force_N": magnitude, "mpc": mpc, "fell": s["fell"], "fall_reason": s["fall_reason"],
            "steps_taken": s["steps_taken"], "max_outward_adjust_m": s["max_outward_adjust_m"],
            "max_forward_adjust_m": s["max_forward_adjust_m"],
            "mpc_solve_ms_max": (s["mpc_solve_ms"] or {}).get("max"),
            "real_time_factor": s["real_time_factor"], "out": out}


def push_sweep(path: str, magnitudes: list[float], out_dir: Path, jobs: int = 2) -> dict:
    """Run the sweep, write `out_dir/sweep.json`, and return it."""
    from drake_dcm.simulation import load_simulation_scenario

    scenario = load_simulation_scenario(path, "push-sweep")
    if not magnitudes:
        raise ConfigError("--forces: give one or more magnitudes (N)")
    for i, f in enumerate(magnitudes):
        check_range(f"--forces[{i}]", f, 0.0, MAX_PUSH_FORCE, lo_open=True, unit="N")
    runs = [(path, float(f), mpc, str(out_dir / f"{'mpc' if mpc else 'fixed'}_{f:g}N"))
            for f in sorted(magnitudes) for mpc in (True, False)]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        results = list(pool.map(_run_one, runs))
    survived = {mpc: [r["force_N"] for r in results if r["mpc"] == mpc and not r["fell"]]
                for mpc in (True, False)}
    fell = {mpc: [r["force_N"] for r in results if r["mpc"] == mpc and r["fell"]]
            for mpc in (True, False)}
    only_mpc = sorted(set(survived[True]) & set(fell[False]))
    report = {
        "scenario": scenario.name,
        "direction": list(np.array(scenario.push.force) / np.linalg.norm(scenario.push.force)),
        "duration_s": scenario.push.duration,
        "push": dc.asdict(scenario.push),
        "runs": results,
        "largest_survived_mpc_N": max(survived[True], default=None),
        "largest_survived_fixed_N": max(survived[False], default=None),
        "smallest_failed_fixed_survived_mpc_N": only_mpc[0] if only_mpc else None,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json(out_dir / "sweep.json", report)
    return report


def format_sweep(report: dict) -> str:
    rows = {}
    for r in report["runs"]:
        rows.setdefault(r["force_N"], {})[r["mpc"]] = r
    lines = [f"{report['scenario']}: push direction {np.round(report['direction'], 3).tolist()}, "
             f"{report['duration_s']} s", f"{'force N':>8} {'MPC':>12} {'fixed steps':>12} "
             f"{'outward m':>10}"]
    for f, pair in sorted(rows.items()):
        lines.append(f"{f:>8g} {'survived' if not pair[True]['fell'] else 'fell':>12} "
                     f"{'survived' if not pair[False]['fell'] else 'fell':>12} "
                     f"{pair[True]['max_outward_adjust_m']:>10.3f}")
    lines.append(f"smallest push the fixed steps fail and the MPC survives: "
                 f"{report['smallest_failed_fixed_survived_mpc_N']} N")
    return "\n".join(lines)
