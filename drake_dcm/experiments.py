"""Experiment sweeps over scenarios: push magnitudes with and without the MPC.

`drake-dcm push-sweep FILE.yaml --forces N... --out DIR [--scenario-text YAML]` reruns a push
scenario (the file, with the YAML layered over it)
with the push scaled to each magnitude (same direction, body, timing and
duration), once with the MPC and once with fixed footsteps, and reports which
survive. The runs go to the engine (`drake_dcm.engine`: Dask, a local cluster
or `--scheduler`) and its cache in `DIR/runs/`, so a rerun reuses them.
"""

from __future__ import annotations

import copy
import dataclasses as dc
from pathlib import Path

import numpy as np

from drake_dcm.engine import Engine, Outcome, Run, run_job
from drake_dcm.json_output import write_json
from drake_dcm.scenario import load_simulation_scenario
from drake_dcm.systems.push import MAX_PUSH_FORCE
from drake_dcm.validation import ConfigError, check_range


def _sweep_scenario(base, magnitude: float, mpc: bool):
    scenario = copy.deepcopy(base)
    direction = np.array(base.push.force, dtype=float)
    scenario.push.force = list(magnitude * direction / np.linalg.norm(direction))
    scenario.mpc.enabled = mpc
    return scenario


def _record(magnitude: float, mpc: bool, outcome: Outcome) -> dict:
    s = outcome.summary or {}
    return {"force_N": magnitude, "mpc": mpc, "fell": s.get("fell"),
            "fall_reason": s.get("fall_reason"), "steps_taken": s.get("steps_taken"),
            "adjustment_extremes": s.get("adjustment_extremes"),
            "mpc_solve_ms_max": (s.get("mpc_solve_ms") or {}).get("max"),
            "real_time_factor": s.get("real_time_factor"), "out": outcome.out,
            "error": outcome.error}


def push_sweep(path: str, magnitudes: list[float], out_dir: Path,
               scheduler: str | None = None, workers: int | None = None,
               progress: bool = True, job=run_job, scenario_text: str | None = None) -> dict:
    """Run the sweep on the engine, write `out_dir/sweep.json`, and return it.
    `scenario_text`: YAML layered over the file (`--scenario-text`)."""
    scenario = load_simulation_scenario(path, "push-sweep", scenario_text=scenario_text)
    if scenario.push is None or not np.any(scenario.push.force):
        raise ConfigError(f"{path}: push-sweep needs a scenario with a non-zero push")
    if not magnitudes:
        raise ConfigError("--forces: give one or more magnitudes (N)")
    for i, f in enumerate(magnitudes):
        check_range(f"--forces[{i}]", f, 0.0, MAX_PUSH_FORCE, lo_open=True, unit="N")
    cases = [(float(f), mpc) for f in sorted(magnitudes) for mpc in (True, False)]
    runs = [Run.of(_sweep_scenario(scenario, f, mpc)) for f, mpc in cases]
    with Engine(Path(out_dir) / "runs", scheduler, workers, job) as engine:
        outcomes = engine.run_all(runs, "push-sweep", progress)
        info = engine.info()
    results = [_record(f, mpc, o) for (f, mpc), o in zip(cases, outcomes, strict=True)]
    survived = {mpc: [r["force_N"] for r in results if r["mpc"] == mpc and r["fell"] is False]
                for mpc in (True, False)}
    fell = {mpc: [r["force_N"] for r in results if r["mpc"] == mpc and r["fell"]]
            for mpc in (True, False)}
    only_mpc = sorted(set(survived[True]) & set(fell[False]))
    report = {
        "scenario": scenario.name,
        "scenario_text": scenario_text,
        "direction": list(np.array(scenario.push.force) / np.linalg.norm(scenario.push.force)),
        "duration_s": scenario.push.duration,
        "push": dc.asdict(scenario.push),
        "engine": info,
        "runs": results,
        "largest_survived_mpc_N": max(survived[True], default=None),
        "largest_survived_fixed_N": max(survived[False], default=None),
        "smallest_failed_fixed_survived_mpc_N": only_mpc[0] if only_mpc else None,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json(out_dir / "sweep.json", report)
    return report


def _cell(r: dict) -> str:
    return "error" if r["error"] else "fell" if r["fell"] else "survived"


def format_sweep(report: dict) -> str:
    rows = {}
    for r in report["runs"]:
        rows.setdefault(r["force_N"], {})[r["mpc"]] = r
    lines = [f"{report['scenario']}: push direction {np.round(report['direction'], 3).tolist()}, "
             f"{report['duration_s']} s", f"{'force N':>8} {'MPC':>12} {'fixed steps':>12} "
             f"{'outward m':>10}"]
    for f, pair in sorted(rows.items()):
        outward = (pair[True]["adjustment_extremes"] or {}).get("outward")
        lines.append(f"{f:>8g} {_cell(pair[True]):>12} {_cell(pair[False]):>12} "
                     f"{'-' if outward is None else format(outward, '.3f'):>10}")
    lines.append(f"smallest push the fixed steps fail and the MPC survives: "
                 f"{report['smallest_failed_fixed_survived_mpc_N']} N")
    return "\n".join(lines)
