"""Benchmarks of the robot stack: `drake-dcm bench wbc` and `drake-dcm bench sim`.

These measure wall time on the current machine; they are not tests.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_dcm.diagram import build_diagram
from drake_dcm.geometry import Side
from drake_dcm.robot import PlantConfig, RobotConfig, add_robot_plant, nominal_posture
from drake_dcm.robot.config import REPO_ROOT
from drake_dcm.runner import simulate
from drake_dcm.scenario import load_simulation_scenario
from drake_dcm.wbc.config import WbcConfig
from drake_dcm.wbc.controller import WholeBodyControl
from drake_dcm.wbc.qp import DAQP_INF
from drake_dcm.wbc.stats import WbcStats
from drake_dcm.wbc.tasks import FootTarget, WbcReference, make_command

DEFAULT_SCENARIO = str(REPO_ROOT / "diagrams" / "walk_fixed.yaml")
#: `bench sim` by default: the fixed-footstep walk and the fig9 push scenario.
DEFAULT_SIM_SCENARIOS = (DEFAULT_SCENARIO, str(REPO_ROOT / "diagrams" / "fig9_lateral_push.yaml"))


def _stats_ms(seconds: np.ndarray) -> dict:
    ms = 1e3 * np.asarray(seconds)
    return {"median": float(np.median(ms)), "p90": float(np.percentile(ms, 90)),
            "p99": float(np.percentile(ms, 99)), "max": float(ms.max()), "n": len(ms)}


def bench_wbc(scenario_path: str = DEFAULT_SCENARIO, duration: float = 4.0) -> dict:
    """WBC tick wall time (ms) over a closed-loop run (standing, then single and double support).

    The tick is the whole control update: one kinematics evaluation, the task
    laws, the QP assembly and the DAQP solve, and the torque computation.
    """
    scenario = load_simulation_scenario(scenario_path)
    scenario.run.duration = duration
    scenario.run.log_period = scenario.control.period
    diagram, handles = build_diagram(scenario)
    result = simulate(diagram, handles, progress=False)
    stats = WbcStats(handles.loggers["solver_stats"].FindLog(result["context"]).data())
    ticks = stats.tick_s[1:]  # the first sample is the initialisation solve
    return {"scenario": scenario.name, "sim_time_s": float(result["t_end"]),
            "wbc_tick_ms": _stats_ms(ticks),
            "daqp_iterations_median": float(np.median(stats.iterations)),
            "wbc_failures": int(stats.failures[-1])}


def compare_qp_solvers(n: int = 200) -> dict:
    """Solve the same WBC QPs with DAQP (ours), OSQP used directly, and Drake's OSQP/Clarabel.

    The QPs come from the nominal posture with random velocities and
    momentum-rate commands, half in double support and half with the right
    foot swinging. OSQP direct reuses its workspace (fixed sparsity, values
    updated, warm start); Drake's solvers get a program built once whose
    costs and constraints are updated in place. Reported: median solve time
    (ms) and the worst constraint violation and relative cost gap to DAQP.
    """
    import osqp
    import scipy.sparse as sp

    robot = add_robot_plant(DiagramBuilder(), RobotConfig(), PlantConfig()).robot
    q = nominal_posture(robot)
    control = WholeBodyControl(robot, WbcConfig())
    qp = control.qp
    rng = np.random.default_rng(0)
    problems = []
    for k in range(n):
        single = k >= n // 2
        swing = {Side.RIGHT: FootTarget(np.array([0.05, -0.125, 0.05]), np.eye(3),
                                        np.array([0.0, 0, 0, 0.3, 0, 0.1]))} if single else {}
        ref = WbcReference(rng.normal(size=3) * 20, {Side.LEFT: True, Side.RIGHT: not single},
                           swing, np.eye(3), np.eye(3), q[robot.joint_q])
        x = np.concatenate([q, rng.normal(size=robot.nv) * 0.05])
        kin = control.evaluator.evaluate(control.evaluator.at_state(x))
        terms = qp.terms(kin, make_command(robot, kin, ref, control.config))
        data = qp.dense(terms)
        # One dense form with the same rows for every problem: l <= A x <= u; a swinging
        # foot's contact rows are kept with infinite bounds.
        bounds = np.zeros((qp.nf, qp.n))
        bounds[:, :qp.nf] = np.eye(qp.nf)
        swing_rows = np.zeros((6, qp.n))
        swing_rows[:, qp.nf:] = kin.foot(Side.RIGHT).J
        free = np.full(6, np.inf) if single else np.zeros(0)
        A = np.vstack([data.A_eq, swing_rows[:len(free)], bounds, data.A_in])
        lo = np.concatenate([data.b_eq, -free, data.x_lo, data.l_in])
        hi = np.concatenate([data.b_eq, free, data.x_hi, data.u_in])
        lo[lo <= -DAQP_INF] = -np.inf
        hi[hi >= DAQP_INF] = np.inf
        problems.append((data, A, lo, hi, terms))

    def cost(data, x):
        return 0.5 * x @ data.P @ x + data.q @ x

    def violation(A, lo, hi, x):
        g = A @ x
        return float(max(np.max(lo - g), np.max(g - hi), 0.0))

    results = {}
    times, xs = [], []
    for *_, terms in problems:
        t = time.perf_counter()
        x, _ = qp.solve_terms(terms)
        times.append(time.perf_counter() - t)
        xs.append(x)
    results["daqp_screened"] = {"median_ms": 1e3 * float(np.median(times))}

    def report(name, times, sols):
        gaps = [abs(cost(p[0], x) - cost(p[0], x0)) / max(abs(cost(p[0], x0)), 1e-9)
                for p, x, x0 in zip(problems, sols, xs, strict=True)]
        viol = [violation(p[1], p[2], p[3], x) for p, x in zip(problems, sols, strict=True)]
        results[name] = {"median_ms": 1e3 * float(np.median(times)),
                         "max_violation": float(np.max(viol)),
                         "max_rel_cost_gap": float(np.max(gaps))}

    # OSQP direct: the union sparsity pattern over all problems, values updated per solve.
    pattern_P = sp.csc_matrix(np.triu(sum(np.abs(p[0].P) > 0 for p in problems)) > 0)
    pattern_A = sp.csc_matrix(sum(np.abs(p[1]) > 0 for p in problems) > 0)
    idx_P = (pattern_P.indices, np.repeat(np.arange(qp.n), np.diff(pattern_P.indptr)))
    idx_A = (pattern_A.indices, np.repeat(np.arange(qp.n), np.diff(pattern_A.indptr)))
    solver = osqp.OSQP()
    d0, A0, lo0, hi0, _ = problems[0]
    solver.setup(sp.csc_matrix((d0.P[idx_P], pattern_P.indices, pattern_P.indptr)), d0.q,
                 sp.csc_matrix((A0[idx_A], pattern_A.indices, pattern_A.indptr), shape=A0.shape),
                 lo0, hi0, verbose=False, eps_abs=1e-4, eps_rel=1e-4, polishing=False,
                 warm_starting=True)
    times, sols = [], []
    for data, A, lo, hi, _ in problems:
        t = time.perf_counter()
        solver.update(q=data.q, l=lo, u=hi, Px=data.P[idx_P], Ax=A[idx_A])
        sols.append(solver.solve().x.copy())
        times.append(time.perf_counter() - t)
    report("osqp_direct", times, sols)

    prog = MathematicalProgram()
    x_var = prog.NewContinuousVariables(qp.n)
    quad = prog.AddQuadraticCost(d0.P, d0.q, x_var, is_convex=True)
    lin = prog.AddLinearConstraint(A0, lo0, hi0, x_var)
    for name, drake_solver in (("drake_osqp", OsqpSolver()), ("drake_clarabel", ClarabelSolver())):
        times, sols = [], []
        for data, A, lo, hi, _ in problems:
            t = time.perf_counter()
            quad.evaluator().UpdateCoefficients(data.P, data.q)
            lin.evaluator().UpdateCoefficients(A, lo, hi)
            sols.append(drake_solver.Solve(prog).GetSolution(x_var))
            times.append(time.perf_counter() - t)
        report(name, times, sols)
    return {"problems": n, "variables": qp.n, "rows": len(problems[0][1]),
            "solvers": results}


#: s simulated by each plant-only yardstick run
YARDSTICK_DURATION = 5.0
#: repetitions of each measurement in `bench sim`; the medians are reported
REPEATS = 3


def plant_only_rtf(scenario_path: str = DEFAULT_SCENARIO,
                   duration: float = YARDSTICK_DURATION) -> float:
    """Real-time factor of the same plant standing under a C++ joint PD controller.

    A yardstick for how fast this machine is at the moment: the closed loop
    cannot beat it, and the closed loop's RTF divided by it is the share of
    the plant's own speed that the Python controller leaves.
    """
    scenario = load_simulation_scenario(scenario_path)
    builder = DiagramBuilder()
    rp = add_robot_plant(builder, scenario.robot_config(), scenario.plant)
    robot, plant = rp.robot, rp.plant
    q0 = nominal_posture(robot)
    nu = robot.nu
    select = np.zeros((2 * nu, robot.nq + robot.nv))
    select[np.arange(nu), robot.actuated_q] = 1.0
    select[nu + np.arange(nu), robot.nq + robot.actuated_v] = 1.0
    pid = builder.AddSystem(PidController(select, np.eye(nu), np.full(nu, 2000.0),
                                          np.zeros(nu), np.full(nu, 50.0)))
    desired = builder.AddSystem(ConstantVectorSource(np.concatenate([q0[robot.actuated_q],
                                                                     np.zeros(nu)])))
    builder.Connect(plant.get_state_output_port(), pid.get_input_port_estimated_state())
    builder.Connect(desired.get_output_port(), pid.get_input_port_desired_state())
    builder.Connect(pid.get_output_port_control(), plant.get_actuation_input_port())
    simulator = Simulator(builder.Build())
    plant.SetPositions(plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()), q0)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    return duration / (time.perf_counter() - start)


def _sim_run(scenario) -> dict:
    diagram, handles = build_diagram(scenario)
    result = simulate(diagram, handles, progress=False)
    return {"sim_time_s": float(result["t_end"]), "wall_time_s": float(result["wall_time"]),
            "real_time_factor": float(result["t_end"] / result["wall_time"]),
            "fell": result["fall"].time is not None}


def _median_run(runs: list[dict], yardsticks: list[float]) -> dict:
    """The median real-time factor and ratio to the yardstick over repetitions."""
    rtf = [run["real_time_factor"] for run in runs]
    ratios = [r / y for r, y in zip(rtf, yardsticks, strict=True)]
    return {"real_time_factor": float(np.median(rtf)),
            "ratio_to_plant_only": float(np.median(ratios)),
            "real_time_factors": rtf, "ratios": ratios, "yardsticks": yardsticks,
            "sim_time_s": runs[0]["sim_time_s"], "fell": any(run["fell"] for run in runs)}


def bench_sim(scenario_path: str = DEFAULT_SCENARIO, repeats: int = REPEATS) -> dict:
    """Real-time factor of a closed-loop scenario (default walk_fixed) at its control rate,
    and its ratio to the plant-only yardstick (`plant_only_rtf`).

    Each of `repeats` rounds runs the scenario as configured and, when it has
    the MPC, without it (the fixed-footstep baseline, as `--no-mpc`), with a
    yardstick before the first run, between the runs and after the last: each
    run's ratio is to the mean of the two yardsticks around it, so that the
    host's load drifting during a run moves both. Reported: the medians
    (`runs`: with and without the MPC) and every round's numbers.
    """
    scenario = load_simulation_scenario(scenario_path)
    scenario.run.figures = False
    modes = [scenario.mpc.enabled] + ([False] if scenario.mpc.enabled else [])
    measured, runs, around = [], {mode: [] for mode in modes}, {mode: [] for mode in modes}
    for _ in range(repeats):
        before = plant_only_rtf(scenario_path)
        measured.append(before)
        for mode in modes:
            scenario.mpc.enabled = mode
            runs[mode].append(_sim_run(scenario))
            after = plant_only_rtf(scenario_path)
            measured.append(after)
            around[mode].append(0.5 * (before + after))
            before = after
    results = [{"mpc_enabled": mode, **_median_run(runs[mode], around[mode])} for mode in modes]
    return {"scenario": scenario.name, "control_period_s": scenario.control.period,
            "repeats": repeats, **results[0], "runs": results,
            "plant_only_real_time_factor": float(np.median(measured)),
            "plant_only_real_time_factors": measured,
            "plant_only_duration_s": YARDSTICK_DURATION}
