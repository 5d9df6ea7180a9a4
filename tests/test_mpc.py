"""DCM-MPC: condensation, global optimality against SCIP, and the behaviour the paper shows."""

import numpy as np
import pytest

from drake_dcm.footsteps import WalkConfig, generate_walk
from drake_dcm.geometry import side_sign
from drake_dcm.mpc.condense import condense
from drake_dcm.mpc.config import WEIGHT_PRESETS, MpcConfig
from drake_dcm.mpc.dcm_mpc import DcmMpcSolver
from drake_dcm.mpc.program import build_program, step_constraints
from drake_dcm.mpc.rotation import PiecewiseSinCos
from drake_dcm.reachability import ReachabilityConfig
from drake_dcm.reference import plan_reference

MASS = 77.5

STRAIGHT = generate_walk(WalkConfig(num_steps=8))  # Fig. 9 gait
TURNING = generate_walk(WalkConfig(num_steps=8, step_length=0.3, total_yaw=0.9,
                                   step_duration=1.0, double_support_duration=0.3))  # Fig. 8
REFS = {id(STRAIGHT): plan_reference(STRAIGHT), id(TURNING): plan_reference(TURNING)}


def pushed_state(plan, t0, force, angle, duration=0.1):
    """Reference DCM state at t0 after an impulsive push of `force` N for `duration` s."""
    s = REFS[id(plan)].dcm.sample(t0)
    dxi = force * duration / MASS / s.omega * np.array([np.cos(angle), np.sin(angle)])
    return np.c_[s.dcm[:2] + dxi, s.dcm_dot[:2] + s.b * dxi]


def random_instances(count, seed):
    rng = np.random.default_rng(seed)
    for k in range(count):
        plan = TURNING if k % 2 else STRAIGHT
        t0 = round(rng.uniform(1.0, 5.0) / 0.05) * 0.05
        yield (plan, t0, pushed_state(plan, t0, rng.uniform(0, 400), rng.uniform(0, 2 * np.pi)),
               int(rng.integers(1, 5)), float(rng.choice([0.01, 0.1, 2.5])))


def test_condensation_equals_direct_kkt_solve():
    """With the steps fixed, the eliminated accelerations solve the full optimality system.

    The normal equations of the full problem have condition number ~1e10 with
    F = 1e7, so the KKT system is solved in its augmented form [[I, J], [Jᵀ, 0]],
    whose condition number is only that of J.
    """
    solver = DcmMpcSolver(MpcConfig(num_steps=2))
    for t0 in (1.5, 3.25, 4.0):
        window = solver.window(STRAIGHT, STRAIGHT, t0, pushed_state(STRAIGHT, t0, 150, 1.0),
                               REFS[id(STRAIGHT)].omega)
        cost = condense(window, solver.weights)
        steps = window.nominal[:, :2] + np.array([[0.02, -0.03], [0.01, 0.04]])
        u = cost.accelerations(steps)
        J, K, k = cost.blocks.J, cost.blocks.K, cost.blocks.k
        rows, n = J.shape
        kkt = np.block([[np.eye(rows), J], [J.T, np.zeros((n, n))]])
        for a in (0, 1):
            c = K @ steps[:, a] + k[:, a]
            sol = np.linalg.solve(kkt, np.concatenate([-c, np.zeros(n)]))
            u_direct = sol[rows:]
            assert np.linalg.norm(u[:, a] - u_direct) <= 1e-8 * np.linalg.norm(u_direct)
            assert np.linalg.cond(J.T @ J) > 1e9  # the normal equations really are that bad
        # and the condensed cost is the full cost at the eliminated accelerations
        v_f = np.c_[steps, window.nominal[:, 2]].reshape(-1)
        full = sum(0.5 * np.sum((J @ u[:, a] + K @ steps[:, a] + k[:, a]) ** 2) for a in (0, 1))
        full += 0.5 * solver.weights.T * np.sum((steps - window.nominal[:, :2]) ** 2)
        assert cost.cost(v_f) == pytest.approx(full, rel=1e-12)


def test_global_optimality_against_scip():
    """Objective matches SCIP on the same condensed program to 1e-6 relative."""
    from drake_dcm.mpc.reference_solvers import solve_with_scip

    away_from_nominal = 0
    for plan, t0, x0, m, V in random_instances(24, seed=11):
        solver = DcmMpcSolver(MpcConfig(num_steps=m, weights={"V": V}))
        sol = solver.solve(plan, plan, t0, x0, REFS[id(plan)].omega)
        assert sol.ok, sol.status
        cons = step_constraints(sol.window, solver.region, solver.config.yaw_range, 5)
        cost = condense(sol.window, solver.weights)
        ref = solve_with_scip(build_program(sol.window, cost, cons, solver.weights).prog)
        assert ref.status == "optimal"
        assert abs(sol.objective - ref.objective) <= 1e-6 * abs(ref.objective), (t0, m, V)
        away_from_nominal += any(p.segment(sol.steps[j, 2]) != p.segment(sol.window.nominal[j, 2])
                                 for j, p in enumerate(cons.pwl))
    assert away_from_nominal >= 4  # the set holds instances whose best yaw left its segment


def test_constraints_hold_on_every_solution():
    for plan, t0, x0, m, V in random_instances(40, seed=5):
        solver = DcmMpcSolver(MpcConfig(num_steps=m, weights={"V": V}))
        sol = solver.solve(plan, plan, t0, x0, REFS[id(plan)].omega)
        cons = step_constraints(sol.window, solver.region, solver.config.yaw_range, 5)
        assert sol.ok
        assert cons.violation(sol.steps) <= 1e-7


def test_huge_step_weights_return_the_nominal_steps():
    solver = DcmMpcSolver(MpcConfig(num_steps=3, weights={"T": 1e9, "V": 1e9}))
    sol = solver.solve(STRAIGHT, STRAIGHT, 3.2, pushed_state(STRAIGHT, 3.2, 200, 1.57),
                       REFS[id(STRAIGHT)].omega)
    assert sol.ok
    assert sol.steps == pytest.approx(sol.window.nominal, abs=1e-6)


def test_lateral_dcm_offset_moves_next_step_outward_monotonically():
    t0 = 4.5  # left foot (steps[2]) swinging
    solver = DcmMpcSolver(MpcConfig(num_steps=2))
    plan = STRAIGHT
    assert plan.phase_at(t0).swing_side == "left"
    outward = side_sign("left")
    adjustments = []
    for offset in (0.0, 0.02, 0.04, 0.06, 0.08, 0.10):
        x0 = pushed_state(plan, t0, 0.0, 0.0)
        x0[1, 0] += outward * offset
        sol = solver.solve(plan, plan, t0, x0, REFS[id(plan)].omega)
        assert sol.ok and sol.window.step_indices[0] == 2
        adjustments.append(outward * (sol.steps[0, 1] - sol.window.nominal[0, 1]))
    # without an offset the optimum already steps slightly inward (less sway, as in Fig. 6);
    # an outward offset moves the step outward from there, more for a larger offset
    assert adjustments[-1] - adjustments[0] > 0.03
    assert np.all(np.diff(adjustments) > 0), adjustments


@pytest.mark.parametrize("lo,hi,L", [(-0.3, 0.3, 5), (0.6, 1.5, 5), (-3.0, 3.0, 8), (0.1, 0.2, 1)])
def test_piecewise_sin_cos_within_error_bound(lo, hi, L):
    pwl = PiecewiseSinCos.uniform(lo, hi, L)
    theta = np.linspace(lo, hi, 5001)
    approx = np.array([pwl.evaluate(t) for t in theta])
    err = np.max(np.abs(approx - np.c_[np.sin(theta), np.cos(theta)]), axis=0)
    assert np.all(err <= pwl.error_bound + 1e-15)
    assert np.max(err) >= 0.5 * pwl.error_bound  # and the bound is not loose
    g_s, h_s, g_c, h_c = pwl.slopes_intercepts()
    for t, (s, c) in zip(theta[::250], approx[::250], strict=True):
        seg = pwl.segment(t)
        assert s == pytest.approx(g_s[seg] * t + h_s[seg]) and c == pytest.approx(
            g_c[seg] * t + h_c[seg])


def test_infeasible_limits_give_a_status_not_an_exception():
    # a left step must turn 0.35-0.4 rad, but its yaw may move only 0.01 rad from the nominal
    config = MpcConfig(num_steps=2, yaw_range=0.01,
                       reachability=ReachabilityConfig(yaw_min=0.35, yaw_max=0.4))
    solver = DcmMpcSolver(config)
    sol = solver.solve(STRAIGHT, STRAIGHT, 1.5, pushed_state(STRAIGHT, 1.5, 0, 0),
                       REFS[id(STRAIGHT)].omega)
    assert sol.status == "infeasible" and not sol.ok
    assert np.all(np.isfinite(sol.dcm))  # the nominal steps still give a DCM plan


def test_weight_presets_are_table_one():
    assert WEIGHT_PRESETS["plan"].F == 1e6 and WEIGHT_PRESETS["plan"].V == 100
    assert WEIGHT_PRESETS["simulation"].F == 1e7 and WEIGHT_PRESETS["simulation"].V == 2.5
    for w in WEIGHT_PRESETS.values():
        assert (w.D, w.Q, w.R, w.T) == (1e-4, 2, 5e-4, 3.5)


def test_scip_backend_solves_the_same_update(monkeypatch):
    """`solver: scip`, the run-time backend, gives the exact solver's optimum, and its outcomes
    as MPC statuses: infeasible limits are infeasible, a missing package an error saying so."""
    import sys

    from drake_dcm.mpc.stats import MpcStatus

    plan, t0 = STRAIGHT, 4.5
    x0, omega = pushed_state(plan, t0, 250.0, 1.2), REFS[id(plan)].omega
    exact = DcmMpcSolver(MpcConfig(num_steps=2)).solve(plan, plan, t0, x0, omega)
    scip = DcmMpcSolver(MpcConfig(num_steps=2, solver="scip"))
    sol = scip.solve(plan, plan, t0, x0, omega)
    assert sol.status is MpcStatus.OPTIMAL and sol.ok and sol.detail == ""
    assert sol.objective == pytest.approx(exact.objective, rel=1e-6)
    np.testing.assert_allclose(sol.steps, exact.steps, atol=1e-3)
    infeasible = DcmMpcSolver(MpcConfig(num_steps=2, yaw_range=0.01, solver="scip",
                                        reachability=ReachabilityConfig(yaw_min=0.35,
                                                                        yaw_max=0.4)))
    assert infeasible.solve(plan, plan, 1.5, pushed_state(plan, 1.5, 0, 0),
                            omega).status is MpcStatus.INFEASIBLE
    monkeypatch.setitem(sys.modules, "pyscipopt", None)  # import now raises ImportError
    failed = scip.solve(plan, plan, t0, x0, omega)
    assert failed.status is MpcStatus.ERROR and failed.detail == "unavailable" and not failed.ok
    np.testing.assert_array_equal(failed.steps, failed.window.current)  # the last good steps
