"""`drake-dcm bench mpc`: solve-time and optimality benchmark of the DCM-MPC.

Instances: DCM states along a Fig. 9-style plan (1.5 s steps, 0.45 s double
support, 0.2 m steps), each hit by an impulsive push of random size (0-350 N
for 0.1 s) and direction. For each m, our exact solver and the reference
solvers (SCIP; Gurobi where its licence allows) solve the same condensed
programs in the same run.
"""

from __future__ import annotations

import platform
import time
from pathlib import Path

import numpy as np

from drake_dcm.footsteps import WalkConfig, generate_walk
from drake_dcm.json_output import write_json
from drake_dcm.mpc.condense import condense
from drake_dcm.mpc.config import MpcConfig
from drake_dcm.mpc.dcm_mpc import DcmMpcSolver
from drake_dcm.mpc.program import build_program, step_constraints
from drake_dcm.reference import DcmReference, plan_reference

ROBOT_MASS = 77.5  # kg, for converting a push into a DCM jump


def pushed_dcm_state(ref: DcmReference, t0: float, force: np.ndarray, duration: float = 0.1,
                     mass: float = ROBOT_MASS) -> np.ndarray:
    """Reference DCM state (2, 2) at t0 right after a horizontal push `force` (N) of `duration` s.

    The impulse changes the CoM velocity by F dt / m and so the DCM by
    dxi = dv / omega (eq. 2) and its rate by b dxi (eq. 3).
    """
    s = ref.sample(t0)
    dxi = np.asarray(force, dtype=float) * duration / mass / s.omega
    return np.c_[s.dcm[:2] + dxi, s.dcm_dot[:2] + s.b * dxi]


def _stats(values: list[float]) -> dict[str, float]:
    v = np.asarray(values, dtype=float)
    return {"median_ms": float(np.median(v)), "p90_ms": float(np.percentile(v, 90)),
            "p99_ms": float(np.percentile(v, 99)), "max_ms": float(np.max(v))}


def _constrained(ours: list[float], nodes: list[int]) -> dict:
    """Times of the instances whose unconstrained optimum was infeasible (B&B ran)."""
    times = [t for t, n in zip(ours, nodes, strict=True) if n > 0]
    return {"count": len(times), **(_stats(times) if times else {})}


def run_mpc_bench(out_dir: Path, *, horizons=(1, 2, 3, 4, 6), solves: int = 200,
                  quick: bool = False, seed: int = 0, use_gurobi: bool = True) -> dict:
    """Run the benchmark, write `out_dir/bench.json`, and return its content."""
    from drake_dcm.mpc import reference_solvers as rs

    plan = generate_walk(WalkConfig(num_steps=14, step_length=0.2, step_duration=1.5,
                                    double_support_duration=0.45))
    ref = plan_reference(plan)
    rng = np.random.default_rng(seed)
    results = {}
    for m in horizons:
        solver = DcmMpcSolver(MpcConfig(num_steps=m))
        t_max = plan.liftoff_time(plan.num_steps - m - 2)  # m steps ahead stay in the plan
        times = np.round(rng.uniform(0.5, t_max, solves) / 0.05) * 0.05
        forces = rng.uniform(0.0, 350.0, solves)
        angles = rng.uniform(0.0, 2 * np.pi, solves)
        # warm-up: builds the node program for this m
        solver.solve(plan, plan, 1.0, pushed_dcm_state(ref.dcm, 1.0, np.zeros(2)), ref.omega)
        ours, windows, nodes, gaps, scip_ms, gurobi_ms, statuses = [], [], [], [], [], [], {}
        gurobi_status: dict[str, int] = {}
        for t0, f, a in zip(times, forces, angles, strict=True):
            x0 = pushed_dcm_state(ref.dcm, float(t0), f * np.array([np.cos(a), np.sin(a)]))
            sol = solver.solve(plan, plan, float(t0), x0, ref.omega)
            statuses[sol.status] = statuses.get(sol.status, 0) + 1
            ours.append(sol.solve_ms)
            windows.append(sol.window_ms)
            nodes.append(sol.nodes)
            cost = condense(sol.window, solver.weights)
            cons = step_constraints(sol.window, solver.region, solver.config.yaw_range,
                                    solver.config.num_segments)
            prog = build_program(sol.window, cost, cons, solver.weights).prog
            scip = rs.solve_with_scip(prog)
            scip_ms.append(scip.solve_ms)
            if scip.status == "optimal" and sol.ok:
                gaps.append(abs(sol.objective - scip.objective) / abs(scip.objective))
            else:
                gaps.append(np.inf)
            if use_gurobi:
                grb = rs.solve_with_gurobi(prog)
                gurobi_status[grb.status] = gurobi_status.get(grb.status, 0) + 1
                if grb.status == "optimal":
                    gurobi_ms.append(grb.solve_ms)
        entry = {"m": m, "solves": solves, **_stats(ours),
                 "max_rel_gap": float(np.max(gaps)),
                 "window_median_ms": float(np.median(windows)),
                 "nodes_median": float(np.median(nodes)), "nodes_max": int(np.max(nodes)),
                 "shortcut_fraction": float(np.mean(np.asarray(nodes) == 0)),
                 "branch_and_bound": _constrained(ours, nodes),
                 "status": statuses,
                 "scip_median_ms": float(np.median(scip_ms)),
                 "speedup_vs_scip": float(np.median(scip_ms) / np.median(ours))}
        if use_gurobi:
            entry["gurobi_status"] = gurobi_status
            entry["gurobi_median_ms"] = float(np.median(gurobi_ms)) if gurobi_ms else None
        results[str(m)] = entry
    report = {
        "benchmark": "mpc",
        "quick": quick,
        "plan": "fig9 gait, 14 steps: 1.5 s steps, 0.45 s DS, 0.2 m",
        "pushes": "0-350 N for 0.1 s, uniform direction",
        "dt": 0.05,
        "solve_ms": "condensation + mixed-integer solve (window building reported apart)",
        "reference": "SCIP (and Gurobi) on the same condensed program, same instances",
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
        "timestamp": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "per_m": results,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json(out_dir / "bench.json", report)
    return report


def format_table(report: dict) -> str:
    """The per-m table of a report, as text."""
    head = (f"{'m':>2} {'solves':>6} {'median':>8} {'p90':>8} {'p99':>8} {'max':>8} "
            f"{'max_rel_gap':>11} {'scip_med':>9} {'gurobi_med':>10} {'nodes':>9}")
    lines = [head, "-" * len(head)]
    for e in report["per_m"].values():
        grb = e.get("gurobi_median_ms")
        grb = "-" if grb is None else f"{grb:.1f}"
        lines.append(
            f"{e['m']:>2} {e['solves']:>6} {e['median_ms']:>8.2f} {e['p90_ms']:>8.2f} "
            f"{e['p99_ms']:>8.2f} {e['max_ms']:>8.2f} {e['max_rel_gap']:>11.1e} "
            f"{e['scip_median_ms']:>9.1f} {grb:>10} "
            f"{e['nodes_median']:>4.0f}/{e['nodes_max']:<4d}")
    lines.append("times in ms; nodes = median/max relaxations solved")
    lines.append("instances that needed branch and bound (the rest: unconstrained optimum):")
    for e in report["per_m"].values():
        b = e["branch_and_bound"]
        if b["count"]:
            lines.append(f"  m={e['m']}: {b['count']} of {e['solves']}, median {b['median_ms']:.2f}"
                         f" ms, p99 {b['p99_ms']:.2f} ms, max {b['max_ms']:.2f} ms")
    return "\n".join(lines)
