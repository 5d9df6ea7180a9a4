"""`drake-dcm bench mpc`: solve-time and optimality benchmark of the DCM-MPC.

Instances: DCM states along a Fig. 9-style plan (1.5 s steps, 0.45 s double
support, 0.2 m steps), each hit by an impulsive push of random size (0-350 N
for 0.1 s) and direction. For each m, our exact solver and the reference
solvers (SCIP; Gurobi where its licence allows) solve the same condensed
programs in the same run; ours solve to their optimum (`TIME_LIMIT`, not
the runtime's 1 s). The timing form (`mpc.timing` enabled, its
defaults) runs the candidate search of `mpc.timing` on the same instances.

The paper's form (eq. 20 with unconstrained DCM accelerations), the form
with the CoP on the soles (`mpc.feasibility.cop_constraints`) and the
recovery form (the CoP on the soles and the timing candidates with
double-support retiming: fig9_recovery's MPC section without the swing reach,
which needs a swing foot state) are solved on the same instances side by side. SCIP solves the new
form's whole program (DCM states as variables) on the first
`cop_scip_checks` instances of each m; for the recovery form, the program of
the candidate that the search chose.
"""

from __future__ import annotations

import dataclasses as dc
import platform
import time
from pathlib import Path

import numpy as np

from drake_dcm.footsteps import WalkConfig, generate_walk
from drake_dcm.json_output import write_json
from drake_dcm.mpc import reference_solvers as rs
from drake_dcm.mpc.condense import condense
from drake_dcm.mpc.config import FeasibilityConfig, MpcConfig, MpcTimingConfig
from drake_dcm.mpc.dcm_mpc import DcmMpcSolver
from drake_dcm.mpc.feasibility import default_sole
from drake_dcm.mpc.program import build_program, step_constraints
from drake_dcm.mpc.timing import OmegaForTiming, search_timing
from drake_dcm.reference import DcmReference, plan_reference
from drake_dcm.robot.config import REPO_ROOT
from drake_dcm.scenario import load_simulation_scenario

ROBOT_MASS = 77.5  # kg, for converting a push into a DCM jump
#: s per solve: the bench times solves to their optimum (the runtime's limit is 1 s of wall
#: time, which a loaded machine can reach)
TIME_LIMIT = 60.0
RECOVERY_SCENARIO = "diagrams/fig9_recovery.yaml"  # the recovery form's MPC section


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


def _timing_entry(m: int, plan, ref, instances) -> dict:
    """The same instances with step timing adaptation (mpc.timing defaults, enabled): the
    whole candidate search, and the search without its window building."""
    solver = DcmMpcSolver(MpcConfig(num_steps=m, timing=MpcTimingConfig(enabled=True),
                                    time_limit=TIME_LIMIT))
    omega_of = OmegaForTiming(lambda _: ref.omega)  # flat ground: omega is one constant
    total, no_windows, solved, bounded, retimed = [], [], [], [], 0
    for t0, x0 in instances:
        r = search_timing(solver, plan, plan, t0, x0, omega_of)
        total.append(r.search_ms)
        no_windows.append(r.search_ms - r.window_ms)
        solved.append(r.solved)
        bounded.append(r.bounded)
        retimed += r.candidate is not None and r.candidate.timing_cost > 0.0
    return {**_stats(total), "without_windows": _stats(no_windows),
            "solved_median": float(np.median(solved)), "solved_max": int(np.max(solved)),
            "bounded_median": float(np.median(bounded)), "bounded_max": int(np.max(bounded)),
            "retimed_fraction": retimed / len(instances)}


def _cop_form(m: int, instances: list, plan, ref, scip_checks: int) -> dict:
    """The CoP form on the paper form's instances: times, status, and the gap to SCIP."""
    solver = DcmMpcSolver(MpcConfig(num_steps=m, time_limit=TIME_LIMIT,
                                    feasibility=FeasibilityConfig(cop_constraints=True)),
                          sole=default_sole())
    solver.solve(plan, plan, 1.0, pushed_dcm_state(ref.dcm, 1.0, np.zeros(2)), ref.omega)
    ours, total, nodes, statuses = [], [], [], {}
    checks = _ScipChecks()
    for i, (t0, x0) in enumerate(instances):
        sol = solver.solve(plan, plan, t0, x0, ref.omega)
        statuses[sol.status] = statuses.get(sol.status, 0) + 1
        ours.append(sol.solve_ms)
        total.append(sol.solve_ms + sol.window_ms)
        nodes.append(sol.nodes)
        if i < scip_checks and sol.ok:
            checks.add(solver, sol)
    return {"m": m, "solves": len(instances), **_stats(ours),
            "with_window": _stats(total),
            "nodes_median": float(np.median(nodes)), "nodes_max": int(np.max(nodes)),
            "shortcut_fraction": float(np.mean(np.asarray(nodes) == 0)),
            "branch_and_bound": _constrained(ours, nodes), "status": statuses,
            **checks.entry()}


def recovery_config(m: int) -> MpcConfig:
    """fig9_recovery's MPC section (timing with double-support retiming, the CoP rows, its
    weights and reach) for m steps, without the swing reach (it needs a swing foot state)."""
    mpc = load_simulation_scenario(REPO_ROOT / RECOVERY_SCENARIO).mpc
    return dc.replace(mpc, num_steps=m, time_limit=TIME_LIMIT,
                      feasibility=dc.replace(mpc.feasibility, swing_reach=False))


def _recovery_form(m: int, instances: list, plan, ref, scip_checks: int) -> dict:
    """The CoP on the soles with the timing candidates (search_timing) on the same instances:
    the whole search, without its window building, its process time (CPU, less inflated than
    the wall time by other load on a shared machine), and SCIP on the chosen candidate."""
    solver = DcmMpcSolver(recovery_config(m), sole=default_sole())
    omega_of = OmegaForTiming(lambda _: ref.omega)  # flat ground: omega is one constant
    search_timing(solver, plan, plan, 1.0, pushed_dcm_state(ref.dcm, 1.0, np.zeros(2)),
                  omega_of)
    total, no_windows, cpu, solved, bounded, statuses = [], [], [], [], [], {}
    checks = _ScipChecks()
    for i, (t0, x0) in enumerate(instances):
        cpu_start = time.process_time()
        r = search_timing(solver, plan, plan, t0, x0, omega_of)
        cpu.append(1e3 * (time.process_time() - cpu_start))
        sol = r.solution
        statuses[sol.status] = statuses.get(sol.status, 0) + 1
        total.append(r.search_ms)
        no_windows.append(r.search_ms - r.window_ms)
        solved.append(r.solved)
        bounded.append(r.bounded)
        if i < scip_checks and sol.ok:
            checks.add(solver, sol)
    return {"m": m, "solves": len(instances), **_stats(total),
            "without_windows": _stats(no_windows), "process": _stats(cpu), "status": statuses,
            "solved_median": float(np.median(solved)), "solved_max": int(np.max(solved)),
            "bounded_median": float(np.median(bounded)), "bounded_max": int(np.max(bounded)),
            **checks.entry()}


def _scip_gap(solver: DcmMpcSolver, sol) -> tuple[float | None, str | None, float | None]:
    """SCIP on the whole program of a solution's window with the VRP rows: (how much ours is
    above SCIP's objective, relative, negative when SCIP's is the higher one; SCIP's status;
    the violation (m, rad) of the step constraints by SCIP's optimum); Nones when no row
    applies (the paper form's bench checks that program)."""
    cost, cons, vrp = solver.programs(sol.window)
    if vrp is None or not vrp.num_rows:
        return None, None, None
    mp = build_program(sol.window, cost, cons, solver.weights, vrp=vrp)
    scip = rs.solve_with_scip(mp.prog, rel_gap=1e-9, abs_gap=1e-9, feas_tol=1e-7,
                              time_limit_s=SCIP_COP_TIME_LIMIT,
                              params={"presolving/maxrounds": 0})
    if scip.status == "optimal":
        steps = scip.x[[mp.prog.FindDecisionVariableIndex(v) for v in mp.steps.reshape(-1)]]
        return ((sol.objective - scip.objective) / abs(scip.objective), scip.status,
                max(0.0, cons.violation(steps)))
    if scip.status == "time_limit" and np.isfinite(scip.objective):
        # SCIP's incumbent can only confirm that it found nothing better than ours
        return max(0.0, (sol.objective - scip.objective) / abs(scip.objective)), scip.status, None
    return None, scip.status, None


class _ScipChecks:
    """SCIP on the first instances of a form (`_scip_gap`), gathered into the report's entry."""

    def __init__(self) -> None:
        self.gaps: list[float] = []
        self.violations: list[float] = []
        self.status: dict[str, int] = {}

    def add(self, solver: DcmMpcSolver, sol) -> None:
        gap, status, violation = _scip_gap(solver, sol)
        if status is not None:
            self.status[status] = self.status.get(status, 0) + 1
        if gap is not None:
            self.gaps.append(gap)
        if violation is not None:
            self.violations.append(violation)

    def entry(self) -> dict:
        """scip_checks, scip_status; max_rel_gap: how much ours is above SCIP at most (0 if
        never); max_rel_diff: the largest relative difference either way (SCIP above ours: its
        tolerances); scip_max_violation: the largest violation of the reachability cones and
        yaw limits by SCIP's optima (within its feasibility tolerance, it can buy a lower
        objective)."""
        out = {"scip_checks": sum(self.status.values()), "scip_status": self.status,
               "scip_max_violation": max(self.violations, default=None),
               "max_rel_gap": None, "max_rel_diff": None}
        if self.gaps:
            g = np.asarray(self.gaps)
            out |= {"max_rel_gap": float(max(0.0, g.max())),
                    "max_rel_diff": float(np.abs(g).max())}
        return out


SCIP_COP_TIME_LIMIT = 30.0  # s per SCIP check of the CoP form


def run_mpc_bench(out_dir: Path, *, horizons=(1, 2, 3, 4, 6), solves: int = 200,
                  quick: bool = False, seed: int = 0, use_gurobi: bool = True,
                  forms: tuple[str, ...] = ("paper", "cop", "recovery"),
                  cop_scip_checks: int = 20) -> dict:
    """Run the benchmark, write `out_dir/bench.json`, and return its content."""
    plan = generate_walk(WalkConfig(num_steps=14, step_length=0.2, step_duration=1.5,
                                    double_support_duration=0.45))
    ref = plan_reference(plan)
    rng = np.random.default_rng(seed)
    results, results_cop, results_rec = {}, {}, {}
    for m in horizons:
        solver = DcmMpcSolver(MpcConfig(num_steps=m, time_limit=TIME_LIMIT))
        t_max = plan.liftoff_time(plan.num_steps - m - 2)  # m steps ahead stay in the plan
        times = np.round(rng.uniform(0.5, t_max, solves) / 0.05) * 0.05
        forces = rng.uniform(0.0, 350.0, solves)
        angles = rng.uniform(0.0, 2 * np.pi, solves)
        # warm-up: builds the node program for this m
        solver.solve(plan, plan, 1.0, pushed_dcm_state(ref.dcm, 1.0, np.zeros(2)), ref.omega)
        instances = [(float(t0), pushed_dcm_state(ref.dcm, float(t0),
                                                  f * np.array([np.cos(a), np.sin(a)])))
                     for t0, f, a in zip(times, forces, angles, strict=True)]
        if "cop" in forms:
            results_cop[str(m)] = _cop_form(m, instances, plan, ref, cop_scip_checks)
        if "recovery" in forms:
            results_rec[str(m)] = _recovery_form(m, instances, plan, ref, cop_scip_checks)
        if "paper" not in forms:
            continue
        ours, windows, nodes, gaps, scip_ms, gurobi_ms, statuses = [], [], [], [], [], [], {}
        gurobi_status: dict[str, int] = {}
        for t0, x0 in instances:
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
                 "with_window": _stats([a + b for a, b in zip(ours, windows, strict=True)]),
                 "nodes_median": float(np.median(nodes)), "nodes_max": int(np.max(nodes)),
                 "shortcut_fraction": float(np.mean(np.asarray(nodes) == 0)),
                 "branch_and_bound": _constrained(ours, nodes),
                 "status": statuses,
                 "scip_median_ms": float(np.median(scip_ms)),
                 "speedup_vs_scip": float(np.median(scip_ms) / np.median(ours))}
        entry["timing"] = _timing_entry(m, plan, ref, instances)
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
        "timing": "mpc.timing defaults enabled: the whole candidate search, and without windows",
        "reference": "SCIP (and Gurobi) on the same condensed program, same instances",
        "machine": {"python": platform.python_version(), "processor": platform.machine()},
        "timestamp": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "per_m": results,
        "cop_form": "mpc.feasibility.cop_constraints: true (1 cm margin), same instances",
        "per_m_cop": results_cop,
        "recovery_form": "fig9_recovery's MPC section (CoP rows, timing with double-support "
                         "retiming) without the swing reach, same instances: the whole "
                         "search, and without windows",
        "per_m_recovery": results_rec,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json(out_dir / "bench.json", report)
    return report


def format_table(report: dict) -> str:
    """The per-m tables of a report (paper form, CoP form, recovery form), as text."""
    lines = [_paper_table(report)] if report["per_m"] else []
    if report.get("per_m_cop"):
        lines += _form_table("CoP form (CoP on the soles):", report["per_m_cop"],
                             ("with_window", "+window"), ("nodes", "nodes"))
        lines.append("scip: checks where SCIP proved optimality; max_rel_gap: how much ours is "
                     "above SCIP's objective at most (SCIP incumbents at its time limit too)")
        for e in report["per_m_cop"].values():
            if e.get("scip_max_violation") is not None:
                lines.append(f"  m={e['m']}: SCIP's optima violate the step constraints by up to "
                             f"{e['scip_max_violation']:.1e} m (its feasibility tolerance)")
    if report.get("per_m_recovery"):
        lines += _form_table("recovery form (CoP on the soles and timing candidates, windows "
                             "included):", report["per_m_recovery"],
                             ("without_windows", "-window"), ("solved", "solved"))
        lines.append("solved: median/max candidates solved in full; gap: SCIP on the chosen "
                     "candidate's program")
        for e in report["per_m_recovery"].values():
            if "process" in e:
                p = e["process"]
                lines.append(f"  m={e['m']}: process time median {p['median_ms']:.2f} p90 "
                             f"{p['p90_ms']:.2f} p99 {p['p99_ms']:.2f} ms")
    return "\n".join(lines)


def _form_table(title: str, entries: dict, window: tuple[str, str],
                count: tuple[str, str]) -> list[str]:
    """Rows of the CoP or recovery form's entries: times, the times `window` = (entry key,
    column label) with or without the windows, the gap to SCIP, and the median/max of `count`
    = (entry key prefix, column label)."""
    (wkey, wlabel), (ckey, clabel) = window, count
    head = (f"{'m':>2} {'solves':>6} {'median':>8} {'p99':>8} {'max':>8} {wlabel + ' med':>11} "
            f"{wlabel + ' p99':>11} {'max_rel_gap':>11} {'scip':>12} {clabel:>9}")
    lines = [title, head, "-" * len(head)]
    for e in entries.values():
        w = e[wkey]
        gap = "-" if e["max_rel_gap"] is None else f"{e['max_rel_gap']:.1e}"
        scip = f"{e['scip_status'].get('optimal', 0)}/{e['scip_checks']} opt"
        lines.append(
            f"{e['m']:>2} {e['solves']:>6} {e['median_ms']:>8.2f} {e['p99_ms']:>8.2f} "
            f"{e['max_ms']:>8.2f} {w['median_ms']:>11.2f} {w['p99_ms']:>11.2f} {gap:>11} "
            f"{scip:>12} {e[ckey + '_median']:>4.0f}/{e[ckey + '_max']:<4d}")
    return lines


def _paper_table(report: dict) -> str:
    """The per-m table of the paper form, as text."""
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
    lines.append("with step timing adaptation (same instances; whole search | without windows):")
    for e in report["per_m"].values():
        tm = e.get("timing")
        if tm:
            w = tm["without_windows"]
            lines.append(f"  m={e['m']}: median {tm['median_ms']:.2f} p99 {tm['p99_ms']:.2f} max "
                         f"{tm['max_ms']:.2f} | median {w['median_ms']:.2f} p99 {w['p99_ms']:.2f}"
                         f" max {w['max_ms']:.2f}; solves {tm['solved_median']:.0f}/"
                         f"{tm['solved_max']}, bounds {tm['bounded_median']:.0f}/"
                         f"{tm['bounded_max']}, retimed {tm['retimed_fraction']:.0%}")
    lines.append("instances that needed branch and bound (the rest: unconstrained optimum):")
    for e in report["per_m"].values():
        b = e["branch_and_bound"]
        if b["count"]:
            lines.append(f"  m={e['m']}: {b['count']} of {e['solves']}, median {b['median_ms']:.2f}"
                         f" ms, p99 {b['p99_ms']:.2f} ms, max {b['max_ms']:.2f} ms")
    return "\n".join(lines)
