"""The active-set node relaxations of the VRP rows (`solver._CutNode._solve_active_set`) equal
the cut program's (Clarabel over the rows and e) wherever they settle."""

import numpy as np
import pytest

from drake_dcm.bench.mpc import pushed_dcm_state, recovery_config
from drake_dcm.footsteps import WalkConfig, generate_walk
from drake_dcm.mpc.dcm_mpc import DcmMpcSolver
from drake_dcm.mpc.feasibility import default_sole
from drake_dcm.mpc.solver import _CutNode, _VrpCuts
from drake_dcm.reference import plan_reference


@pytest.fixture(scope="module")
def recovery():
    plan = generate_walk(WalkConfig(num_steps=8, step_length=0.2, step_duration=1.5,
                                    double_support_duration=0.45))
    return plan, plan_reference(plan), DcmMpcSolver(recovery_config(2), sole=default_sole())


def _nodes(solver, plan, ref, t0, force, angle):
    """A cut node of the window at t0 after a push, its rows seeded as the solver seeds them
    (the unconstrained minimiser's violated rows), and the root and some children."""
    x0 = pushed_dcm_state(ref.dcm, t0, force * np.array([np.cos(angle), np.sin(angle)]))
    window = solver.window(plan, plan, t0, x0, ref.omega)
    cost, cons, vrp = solver.programs(window)
    cuts = _VrpCuts(cost, vrp, window.x0.T)
    cuts.add(np.linalg.solve(cost.H, -cost.g), np.zeros(2 * window.num_samples))
    L = cons.pwl[0].num_segments
    node = _CutNode(solver._exact, 2, L, False, cost, cons, cuts)
    return node, [[(0, L - 1)], [(0, 1)], [(2, L - 1)], [(2, 2)], [(L - 1, L - 1)]]


def test_active_set_nodes_equal_the_cut_programs(recovery):
    plan, ref, solver = recovery
    settled = 0
    for t0, force, angle in [(1.15, 300.0, 1.2), (2.7, 320.0, 4.4), (4.0, 280.0, 1.9),
                             (5.85, 300.0, 5.0), (7.05, 340.0, 1.0)]:
        node, children = _nodes(solver, plan, ref, t0, force, np.pi / 2 + angle)
        for ranges in children:
            fast = node._solve_active_set(ranges)
            ref_ok, ref_val, ref_x, _ = node._solve(ranges)
            if fast is None:
                continue
            settled += 1
            ok, val, x, lam = fast
            assert ok == ref_ok
            # the cut program's interior-point optimum is accurate to about 1e-7 (its
            # reported value is sometimes above its own point's): the active set's, from
            # its KKT conditions, is not above it by more
            assert val == pytest.approx(ref_val, rel=2e-7)
            assert val <= ref_val * (1 + 1e-9) + 1e-12
            assert np.max(np.abs(x[:6] - ref_x[:6])) < 1e-3
            assert _node_violation(node._cons, x[:6], lam, ranges) < 1e-8
            # every row holds at the active set's point (or is paid for in `val`)
            v, e = x[:6], x[6:]
            res = node.cuts.C @ e + node.cuts.B @ v - node.cuts.h
            cost = node._cost.cost(v) + 0.5 * e @ e + node.cuts.penalty * np.maximum(res, 0).sum()
            assert cost == pytest.approx(val, rel=1e-12)
    assert settled >= 10


def _node_violation(cons, v, lam, ranges):
    """Largest violation (m, rad) of the node relaxation's constraints: the reach circles with
    (cos, sin) of step 0's yaw the convex combination lam of the breakpoints of its segments
    ranges[0], lam's simplex, and the yaw it combines."""
    st = v.reshape(-1, 3)
    phi = cons.pwl[0].breakpoints
    a, b = ranges[0]
    outside = np.delete(lam[0], np.arange(a, b + 2))
    c, s = lam[0] @ np.cos(phi), lam[0] @ np.sin(phi)
    centers1 = st[0, :2] + cons.offsets[1] @ np.array([[c, -s], [s, c]]).T
    return max(np.max(np.linalg.norm(st[0, :2] - cons.stance_centers, axis=1)) - cons.radius,
               np.max(np.linalg.norm(st[1, :2] - centers1, axis=1)) - cons.radius,
               abs(lam[0] @ phi - st[0, 2]), abs(lam[0].sum() - 1.0), -lam[0].min(),
               np.abs(outside).max(initial=0.0))
