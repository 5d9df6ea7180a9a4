"""MPC feasibility features: the VRP on the soles, the swing reach, the paper form unchanged,
SCIP on the program with the CoP rows, the narrowest step beside the stance foot on the
collision geometry."""


import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from drake_dcm.footsteps import WalkConfig, generate_walk
from drake_dcm.geometry import convex_hull, polygon_halfplanes, rot2
from drake_dcm.mpc import reference_solvers as rs
from drake_dcm.mpc.condense import full_cost_matrices
from drake_dcm.mpc.config import FeasibilityConfig, MpcConfig
from drake_dcm.mpc.dcm_mpc import DcmMpcSolver
from drake_dcm.mpc.feasibility import SoleRectangle, sole_corners, vrp_constraints
from drake_dcm.mpc.program import build_program
from drake_dcm.reachability import ReachabilityConfig, swing_reach_interval
from drake_dcm.reference import plan_reference
from drake_dcm.robot.config import RobotConfig
from drake_dcm.robot.plant import PlantConfig, add_robot_plant
from drake_dcm.robot.posture import nominal_posture
from drake_dcm.runner import run_scenario
from drake_dcm.scenario import load_simulation_scenario
from drake_dcm.validation import ConfigError

MASS = 77.5
PLAN = generate_walk(WalkConfig(num_steps=8, step_length=0.2, step_duration=1.5,
                                double_support_duration=0.45))  # the fig9 gait
REF = plan_reference(PLAN)
SOLE = SoleRectangle(0.125, 0.07)  # models/humanoid.sdf's contact points
COP = FeasibilityConfig(cop_constraints=True)
HULL = FeasibilityConfig(cop_constraints=True, double_support_hull=True)


def pushed(t0, force, angle_deg):
    s = REF.dcm.sample(t0)
    a = np.radians(angle_deg)
    dxi = force * 0.1 / MASS / s.omega * np.array([np.cos(a), np.sin(a)])
    return np.c_[s.dcm[:2] + dxi, s.dcm_dot[:2] + s.b * dxi]


def mid_swing(step, phase=0.5):
    return PLAN.liftoff_time(step) + phase * PLAN.single_support_duration(step)


def test_sole_from_the_robot_contact_points():
    robot = add_robot_plant(DiagramBuilder(), RobotConfig(), PlantConfig()).robot
    assert SoleRectangle.from_corners(robot.corners) == SOLE


def test_features_off_give_the_paper_form_bit_for_bit():
    """Disabled features with other settings, a swing foot given: identical arrays."""
    paper = DcmMpcSolver(MpcConfig(num_steps=2))
    off = DcmMpcSolver(MpcConfig(num_steps=2, feasibility=FeasibilityConfig(
        cop_margin=0.03, swing_max_acc=1.0, sole_size=[0.2, 0.1], double_support_hull=True)),
        sole=SOLE)
    for t0, f, a in ((mid_swing(2), 250, 90), (mid_swing(3, 0.2), 300, 200), (3.0, 0, 0),
                     (mid_swing(2, 0.9), 150, 270)):
        x0 = pushed(t0, f, a)
        s1 = paper.solve(PLAN, PLAN, t0, x0, REF.omega)
        s2 = off.solve(PLAN, PLAN, t0, x0, REF.omega, swing_foot=np.zeros((2, 2)))
        for field in ("steps", "dcm", "dcm_dot", "u", "vrp", "vrp_steps"):
            assert np.array_equal(getattr(s1, field), getattr(s2, field)), field
        assert s1.objective == s2.objective and s1.nodes == s2.nodes


def test_feasible_paper_optimum_is_returned_unchanged():
    """Without a push the paper's plan keeps the CoP on the soles: the same plan, bit for bit."""
    paper = DcmMpcSolver(MpcConfig(num_steps=2))
    new = DcmMpcSolver(MpcConfig(num_steps=2, feasibility=COP), sole=SOLE)
    for t0 in (2.0, mid_swing(2), PLAN.touchdown_time(3) + 0.1):
        x0 = pushed(t0, 0.0, 0.0)
        s1, s2 = (s.solve(PLAN, PLAN, t0, x0, REF.omega) for s in (paper, new))
        _, _, vrp = new.programs(s1.window)
        assert vrp.residual(s1.steps.reshape(-1), s1.vrp).max() <= 0.0
        assert np.array_equal(s1.steps, s2.steps) and np.array_equal(s1.u, s2.u)


@pytest.mark.parametrize("m,force,angle", [(1, 300, 180), (2, 120, 270), (2, 250, 60)])
def test_cut_form_objective_is_eq20_plus_the_rows_excess(m, force, angle):
    """The solver works in (e, steps) with the rows added as violated: its objective and
    its DCM accelerations must be eq. 20 over (u, steps), uncondensed, plus the L1 excess."""
    solver = DcmMpcSolver(MpcConfig(num_steps=m, feasibility=COP, time_limit=60.0), sole=SOLE)
    t0 = mid_swing(2)
    sol = solver.solve(PLAN, PLAN, t0, pushed(t0, force, angle), REF.omega)
    assert sol.ok and sol.nodes > 0 and sol.u is not None, sol.status  # the rows bound
    cost, _, vrp = solver.programs(sol.window)
    Hf, gf, cf = full_cost_matrices(cost, sol.window, solver.weights)
    x = np.concatenate([sol.u[:, 0], sol.u[:, 1], sol.steps.reshape(-1)])
    excess = np.maximum(vrp.residual(sol.steps.reshape(-1), sol.vrp), 0.0)
    value = 0.5 * x @ Hf @ x + gf @ x + cf + vrp.penalty * excess.sum()
    assert abs(value - sol.objective) <= 1e-6 * abs(sol.objective)
    # and no other u does better for these steps (the rows as penalties, u free): perturb it
    rng = np.random.default_rng(0)
    for _ in range(5):
        du = 1e-3 * rng.standard_normal(sol.u.shape)
        u = sol.u + du
        x2 = np.concatenate([u[:, 0], u[:, 1], sol.steps.reshape(-1)])
        ops = cost.blocks.ops
        y = ops.Y0 @ sol.window.x0.T + ops.Yu @ u
        ex2 = np.maximum(vrp.residual(sol.steps.reshape(-1), y), 0.0)
        assert 0.5 * x2 @ Hf @ x2 + gf @ x2 + cf + vrp.penalty * ex2.sum() >= value - 1e-9


@pytest.mark.parametrize("t0,force,angle,binds", [
    (mid_swing(2), 300, 180, True), (mid_swing(2), 100, 90, False),
    (mid_swing(2), 120, 270, True), (mid_swing(3, 0.3), 150, 0, False),
    (PLAN.touchdown_time(2) + 0.2, 100, 135, False)])
def test_returned_plans_keep_the_vrp_on_the_soles(t0, force, angle, binds):
    """At every sample: on the stance sole in single support, in the hull of both in double."""
    solver = DcmMpcSolver(MpcConfig(num_steps=2, feasibility=COP), sole=SOLE)
    paper = DcmMpcSolver(MpcConfig(num_steps=2))
    x0 = pushed(t0, force, angle)
    sol = solver.solve(PLAN, PLAN, t0, x0, REF.omega)
    assert sol.ok
    w = sol.window
    feet = w.feet.copy()
    feet[list(w.decision_cols), :2] = sol.steps[:, :2]
    a, b = SOLE.inner(COP.cop_margin)
    worst = -np.inf
    for k in range(w.num_samples):
        support = np.flatnonzero(w.feet_weights[k] > 1e-9)
        centre = w.feet_weights[k] @ feet[:, :2]
        for f in support:  # the offset from the weighted feet lies in every support sole
            d = rot2(feet[f, 2]).T @ (sol.vrp[k] - centre)
            worst = max(worst, abs(d[0]) - a, abs(d[1]) - b)
    assert worst <= 1e-6
    # the paper form leaves the soles (by mm to cm) for the pushed cases: the rows did something
    if binds:
        ps = paper.solve(PLAN, PLAN, t0, x0, REF.omega)
        _, _, vrp = solver.programs(ps.window)
        assert vrp.residual(ps.steps.reshape(-1), ps.vrp).max() > 1e-3


def test_swing_reach_interval_is_bang_bang():
    for p0, v0, T, acc in ((0.1, 0.0, 0.3, 10.0), (0.0, 0.5, 0.2, 8.0), (0.0, -0.4, 0.5, 4.0)):
        lo, hi = swing_reach_interval(p0, v0, T, acc)
        for end, sign in ((hi, 1.0), (lo, -1.0)):  # accelerate toward the end, then brake
            t1 = 0.5 * (T - sign * v0 / acc)
            ts = np.linspace(0.0, T, 20001)
            a = np.where(ts < t1, sign * acc, -sign * acc)
            v = v0 + np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(ts))])
            p = p0 + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(ts))])
            assert abs(v[-1]) < 1e-3 and abs(p[-1] - end) < 1e-4
        assert lo < p0 + v0 * T < hi
    lo, hi = swing_reach_interval(0.0, 2.0, 0.1, 10.0)  # cannot stop: full braking
    assert lo == hi == pytest.approx(2.0 * 0.1 - 0.5 * 10.0 * 0.01)


def test_late_push_stays_within_the_swing_reach():
    """A push at phase 0.9: the step lands where the swing can stop, not where the paper puts it."""
    t0 = mid_swing(2, 0.9)
    x0 = pushed(t0, 300, 90)
    reach = FeasibilityConfig(swing_reach=True, swing_max_acc=10.0)
    solver = DcmMpcSolver(MpcConfig(num_steps=2, feasibility=reach))
    paper = DcmMpcSolver(MpcConfig(num_steps=2))
    window = solver.window(PLAN, PLAN, t0, x0, REF.omega)
    target = window.current[0, :2]
    foot = np.c_[target - np.array([0.01, 0.0]), [0.1, 0.0]]  # nearly there, moving forward
    sol = solver.solve(PLAN, PLAN, t0, x0, REF.omega, swing_foot=foot)
    assert sol.ok
    T = window.swing_time_left
    assert T == pytest.approx(0.1 * PLAN.single_support_duration(2))
    for a in (0, 1):
        lo, hi = swing_reach_interval(foot[a, 0], foot[a, 1], T, 10.0)
        lo, hi = min(lo, target[a]), max(hi, target[a])
        assert lo - 1e-7 <= sol.steps[0, a] <= hi + 1e-7
    free = paper.solve(PLAN, PLAN, t0, x0, REF.omega)
    hi_y = max(swing_reach_interval(foot[1, 0], foot[1, 1], T, 10.0)[1], target[1])
    assert free.steps[0, 1] > hi_y + 0.02  # the paper form asks for more than the swing can do
    # a retimed plan: the time left is what the solver is given
    late = solver.solve(PLAN, PLAN, t0, x0, REF.omega, swing_foot=foot, swing_time_left=0.5)
    assert late.steps[0, 1] > sol.steps[0, 1] + 0.01


@pytest.mark.parametrize("m,force,angle", [(1, 150, 45), (2, 200, 90)])
def test_scip_agrees_on_the_new_program(m, force, angle):
    solver = DcmMpcSolver(MpcConfig(num_steps=m, feasibility=COP), sole=SOLE)
    t0 = mid_swing(2)
    sol = solver.solve(PLAN, PLAN, t0, pushed(t0, force, angle), REF.omega)
    assert sol.ok and sol.u is not None
    cost, cons, vrp = solver.programs(sol.window)
    mp = build_program(sol.window, cost, cons, solver.weights, vrp=vrp)
    out = rs.solve_with_scip(mp.prog, rel_gap=1e-9, abs_gap=1e-9, feas_tol=1e-7,
                             params={"presolving/maxrounds": 0})
    assert out.status == "optimal"
    assert abs(sol.objective - out.objective) <= 1e-6 * abs(out.objective)


@pytest.mark.parametrize("field,value,name", [
    ("cop_margin", -0.01, "mpc.feasibility.cop_margin"),
    ("swing_max_acc", 0.0, "mpc.feasibility.swing_max_acc"),
    ("cop_penalty", 0.0, "mpc.feasibility.cop_penalty"),
    ("sole_size", [0.2], "mpc.feasibility.sole_size"),
    ("step_cop_margin", 0.06, "mpc.feasibility.step_cop_margin"),
])
def test_config_errors_name_the_field(field, value, name):
    with pytest.raises(ConfigError, match=name.replace(".", r"\.")):
        MpcConfig(feasibility=FeasibilityConfig(**{field: value})).validate()


def leg_clearance(width: float) -> float:
    """Smallest signed distance (m) between the legs' collision geometries, feet `width` apart."""
    config = RobotConfig(nominal_step_width=width,
                         reachability=ReachabilityConfig(y_min=min(width, 0.175)))
    builder = DiagramBuilder()
    rp = add_robot_plant(builder, config, PlantConfig())
    diagram = builder.Build()
    plant = rp.plant
    context = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), nominal_posture(rp.robot))
    query = rp.scene_graph.get_query_output_port().Eval(
        rp.scene_graph.GetMyContextFromRoot(context))

    def geometries(side):
        hip = plant.GetJointByName(f"{side[0]}_hip_yaw").index()
        return [g for body in plant.GetBodiesKinematicallyAffectedBy([hip])
                for g in plant.GetCollisionGeometriesForBody(plant.get_body(body))]

    return min(query.ComputeSignedDistancePairClosestPoints(a, b).distance
               for a in geometries("left") for b in geometries("right"))


def test_fig9_recovery_narrowest_step_keeps_the_legs_clear():
    """fig9_recovery's y_min: the legs 1 cm apart; 1.5 cm narrower they would collide."""
    scenario = load_simulation_scenario("diagrams/fig9_recovery.yaml")
    y_min = scenario.mpc.reachability.y_min
    assert y_min < ReachabilityConfig().y_min
    assert leg_clearance(y_min) >= 0.009
    assert leg_clearance(y_min - 0.015) < 0.0
    assert scenario.mpc.feasibility.cop_constraints and scenario.mpc.feasibility.swing_reach
    assert scenario.mpc.num_steps == 2


def test_fig9_recovery_survives_its_push_with_the_features_on(tmp_path):
    """fig9_recovery in closed loop: 200 N lateral at mid swing of step 3, m = 2."""
    scenario = load_simulation_scenario("diagrams/fig9_recovery.yaml")
    summary = run_scenario(scenario, tmp_path, progress=False)
    assert not summary["fell"], summary["fall_reason"]
    assert summary["steps_taken"] == 6 and summary["wbc_failures"] == 0
    assert summary["mpc_failures"] == 0
    # step 3 lands outward (10 cm, yawed 0.3 rad: with the timing weight 20 the step does
    # most of the catching)
    assert summary["step_adjustments"][2]["outward"] > 0.05


def test_seeded_rows_and_cutoff_keep_the_optimum():
    """A solve seeded with the rows that bound at another optimum, and one with a cutoff,
    give the same optimum as a fresh solver; a cutoff at or below it ends as "cutoff"."""
    t0 = mid_swing(2)
    x0 = pushed(t0, 250, 60)
    fresh = DcmMpcSolver(MpcConfig(num_steps=2, feasibility=COP, time_limit=60.0), sole=SOLE)
    window = fresh.window(PLAN, PLAN, t0, x0, REF.omega)
    ref_sol = fresh.solve_window(window)
    assert ref_sol.ok and ref_sol.nodes > 0
    seeded = DcmMpcSolver(MpcConfig(num_steps=2, feasibility=COP, time_limit=60.0), sole=SOLE)
    seeded.solve(PLAN, PLAN, t0, pushed(t0, 300, 80), REF.omega)  # another push: other rows
    again = seeded.solve_window(window)
    assert again.ok and again.objective == pytest.approx(ref_sol.objective, rel=1e-8)
    np.testing.assert_allclose(again.steps, ref_sol.steps, atol=1e-6)
    above = fresh.solve_window(window, cutoff=ref_sol.objective * (1 + 1e-3))
    assert above.ok and above.objective == pytest.approx(ref_sol.objective, rel=1e-8)
    below = fresh.solve_window(window, cutoff=ref_sol.objective * (1 - 1e-3))
    assert below.status == "cutoff" and not below.ok


@pytest.mark.parametrize("t0,force,angle", [
    (mid_swing(2), 300, 180), (mid_swing(2), 250, 60), (mid_swing(2), 350, 90),
    (mid_swing(3, 0.3), 350, 270), (PLAN.touchdown_time(2) + 0.2, 300, 135),
    (mid_swing(2), 150, 0)])
def test_probe_gives_the_optimum_or_a_bound_below_it(t0, force, angle):
    """cutoff=-inf (the timing search's probe): the relaxation of the rows either settles the
    program (the same optimum as the branch and bound) or gives a lower bound of it."""
    window = DcmMpcSolver(MpcConfig(num_steps=2)).window(PLAN, PLAN, t0, pushed(t0, force, angle),
                                                         REF.omega)

    def fresh():
        return DcmMpcSolver(MpcConfig(num_steps=2, feasibility=COP, time_limit=60.0), sole=SOLE)

    probe = fresh().solve_window(window, cutoff=-np.inf)
    full = fresh().solve_window(window)
    assert full.ok
    if probe.ok:
        assert probe.objective == pytest.approx(full.objective, rel=1e-7)
        np.testing.assert_allclose(probe.steps, full.steps, atol=1e-5)
    else:
        assert probe.status == "cutoff"
        assert probe.objective <= full.objective * (1 + 1e-9)


def test_hull_halfplanes_of_two_soles():
    """Side by side and parallel: the box around both; turned and apart: every corner inside,
    every edge through two corners, and the same edges as scipy's hull."""
    from scipy.spatial import ConvexHull

    a, b = SOLE.inner(0.01)
    left, right = np.array([0.6, 0.125, 0.0]), np.array([0.4, -0.125, 0.0])
    pts = np.vstack([sole_corners(left, a, b), sole_corners(right, a, b)])
    normals, offsets = polygon_halfplanes(convex_hull(pts))
    box = {(1, 0): 0.6 + a, (-1, 0): -(0.4 - a), (0, 1): 0.125 + b, (0, -1): 0.125 + b}
    axis = {(round(n[0]), round(n[1])): h for n, h in zip(normals, offsets, strict=True)
            if abs(abs(n[0]) + abs(n[1]) - 1) < 1e-12}
    assert axis == pytest.approx(box) and len(normals) == 6  # and the two diagonals
    rng = np.random.default_rng(1)
    for _ in range(20):
        feet = np.c_[rng.uniform(-0.3, 0.3, (2, 2)), rng.uniform(-1.0, 1.0, 2)]
        pts = np.vstack([sole_corners(f, a, b) for f in feet])
        normals, offsets = polygon_halfplanes(convex_hull(pts))
        assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
        res = pts @ normals.T - offsets
        assert res.max() <= 1e-12 and np.all((res > -1e-12).sum(axis=0) >= 2)
        eq = ConvexHull(pts).equations  # n @ x + c <= 0
        assert len(eq) == len(normals)
        for n, h in zip(normals, offsets, strict=True):
            assert np.min(np.abs(eq[:, :2] - n).sum(axis=1) + np.abs(-eq[:, 2] - h)) < 1e-9


def ds_window(solver, t0, x0):
    """A window in the double support after step 3 and the samples on its two placed feet."""
    w = solver.window(PLAN, PLAN, t0, x0, REF.omega)
    support = w.feet_weights > 1e-9
    placed = np.flatnonzero((support.sum(axis=1) == 2) & ~support[:, list(w.decision_cols)]
                            .any(axis=1))
    return w, placed


def test_double_support_hull_rows_widen_only_the_placed_double_support():
    """The hull rows: every point of the weighted rectangle and of both soles is inside, a
    point beyond the new stance sole's outer edge is not; other samples keep their rows."""
    solver = DcmMpcSolver(MpcConfig(num_steps=2, feasibility=HULL), sole=SOLE)
    t0 = PLAN.touchdown_time(2) + 0.05
    w, placed = ds_window(solver, t0, pushed(t0, 300, 90))
    assert placed.size >= 5  # the rest of this double support (0.4 s)
    rect = vrp_constraints(w, SOLE, HULL.cop_margin, 0.3)
    hull = vrp_constraints(w, SOLE, HULL.cop_margin, 0.3, double_support_hull=True)
    v = np.zeros(3 * w.num_steps)

    def worst(rows, k, point):
        vrp = np.tile(point, (w.num_samples, 1))
        return rows.residual(v, vrp)[rows.sample == k].max()

    a, b = SOLE.inner(HULL.cop_margin)
    left, right = w.feet[2 + 2], w.feet[2 + 1]  # steps 3 (left, just placed) and 2 (right)
    rng = np.random.default_rng(2)
    for k in placed:
        for p in np.vstack([sole_corners(left, a, b), sole_corners(right, a, b)]):
            assert worst(hull, k, p) <= 1e-12
        centre = w.feet_weights[k] @ w.feet[:, :2]
        for d in rng.uniform(-1, 1, (10, 2)) * [a, b]:
            assert worst(rect, k, centre + d) <= 1e-12 and worst(hull, k, centre + d) <= 1e-12
        assert worst(hull, k, left[:2] + np.array([0.0, b + 1e-3])) > 0.0
    early = placed[0]  # the rectangle still sits near the trailing foot
    assert worst(rect, early, left[:2] + np.array([0.0, b])) > 0.05
    keep_r, keep_h = ~np.isin(rect.sample, placed), ~np.isin(hull.sample, placed)
    assert keep_r.sum() > 100
    for field in ("A_y", "A_p", "ub", "keys"):
        assert np.array_equal(getattr(rect, field)[keep_r], getattr(hull, field)[keep_h])
    assert not hull.A_p[np.isin(hull.sample, placed)].any()  # no decision step in these rows


def test_pushed_double_support_is_caught_in_the_hull():
    """A DCM pushed toward the new stance foot early in the double support: the rectangle
    rows make the plan leave them (the excess is paid in the objective), the hull keeps
    every sample inside, and the VRP is on the new stance sole's side."""
    t0 = PLAN.touchdown_time(2) + 0.05
    x0 = pushed(t0, 300, 90)
    rect = DcmMpcSolver(MpcConfig(num_steps=2, feasibility=COP), sole=SOLE)
    hull = DcmMpcSolver(MpcConfig(num_steps=2, feasibility=HULL), sole=SOLE)
    s_rect, s_hull = (s.solve(PLAN, PLAN, t0, x0, REF.omega) for s in (rect, hull))
    assert s_rect.ok and s_hull.ok
    _, _, rows_rect = rect.programs(s_rect.window)
    _, _, rows_hull = hull.programs(s_hull.window)
    assert np.maximum(rows_rect.residual(s_rect.steps.reshape(-1), s_rect.vrp), 0).sum() > 0.1
    assert rows_hull.residual(s_hull.steps.reshape(-1), s_hull.vrp).max() <= 1e-6
    assert s_hull.objective < 0.01 * s_rect.objective
    _, placed = ds_window(hull, t0, x0)
    assert np.all(s_hull.vrp[placed[:3], 1] > 0.08)  # the CoP on the left sole right away


def test_step_cop_margin_applies_to_the_decision_steps_only():
    """Rows of a sample on a decision step move out by the margins' difference (their bound
    is the yaw-robust half size); rows on fixed feet keep `cop_margin`."""
    solver = DcmMpcSolver(MpcConfig(num_steps=2, feasibility=COP), sole=SOLE)
    t0 = mid_swing(2)
    w = solver.window(PLAN, PLAN, t0, pushed(t0, 0, 0), REF.omega)
    same = vrp_constraints(w, SOLE, 0.02, 0.3)
    split = vrp_constraints(w, SOLE, 0.02, 0.3, step_margin=0.01)
    assert np.array_equal(same.A_y, split.A_y) and np.array_equal(same.A_p, split.A_p)
    support = w.feet_weights > 1e-9
    on_step = support[:, list(w.decision_cols)].any(axis=1)[split.sample]
    only_step = on_step & (support.sum(axis=1) == 1)[split.sample]
    np.testing.assert_array_equal(split.ub[~on_step], same.ub[~on_step])
    (a2, b2), (a1, b1) = SOLE.inner(0.02, 0.3), SOLE.inner(0.01, 0.3)
    gain = split.ub - same.ub
    assert only_step.sum() > 20 and gain[on_step].min() >= -1e-12  # double support: tightest
    assert set(np.round(gain[only_step], 12)) == {round(a1 - a2, 12), round(b1 - b2, 12)}
    assert np.array_equal(vrp_constraints(w, SOLE, 0.02, 0.3, step_margin=0.02).ub, same.ub)


@pytest.mark.parametrize("n,rank", [(12, 12), (30, 10), (40, 40)])
def test_box_qp_ends_at_its_optimality_conditions(n, rank):
    """The relaxation's box QP (Q positive semidefinite, some bounds infinite): in the box,
    zero gradient on free entries, pushing outwards on bound ones."""
    from drake_dcm.mpc.solver import _box_qp

    rng = np.random.default_rng(n + rank)
    A = rng.normal(size=(n, rank))
    Q, lin = A @ A.T, 3.0 * rng.normal(size=n)
    ub = np.where(rng.random(n) < 0.7, 2.0, np.inf)
    x = _box_qp(Q, lin, rng.uniform(0.0, 1.0, n), ub)
    g = Q @ x + lin
    assert np.all(x >= 0.0) and np.all(x <= ub)
    lo, hi = x <= 0.0, x >= ub
    tol = 1e-8 * max(1.0, np.abs(lin).max())
    assert np.all(g[lo] >= -tol) and np.all(g[hi] <= tol)
    assert np.all(np.abs(g[~lo & ~hi]) <= tol)


def test_a_probe_stopped_at_a_target_resumes_to_the_same_relaxation_and_optimum():
    """The timing search's probes run the relaxation of the rows up to a target bound: one
    stopped there and resumed ends exactly where one run ends, and the solve after it has
    the optimum of a fresh solver; a cutoff result has no trajectories."""
    from drake_dcm.mpc.solver import _CopRelaxation, _VrpCuts

    t0 = mid_swing(2)
    config = MpcConfig(num_steps=2, feasibility=COP, time_limit=60.0)
    solver = DcmMpcSolver(config, sole=SOLE)
    window = solver.window(PLAN, PLAN, t0, pushed(t0, 300, 180), REF.omega)
    programs = solver.programs(window)
    cost, cons, vrp = programs

    def relaxation():
        return _CopRelaxation(cost, _VrpCuts(cost, vrp, window.x0.T), cons, config.rel_gap)

    straight = relaxation().solve()
    unconstrained = cost.c + 0.5 * cost.g @ np.linalg.solve(cost.H, -cost.g)
    target = 0.5 * (unconstrained + straight.bound)
    resumed = relaxation()
    first = resumed.solve(target)
    assert target <= first.bound < straight.bound
    last = resumed.solve()
    assert last.bound == straight.bound
    assert np.array_equal(last.mu, straight.mu) and np.array_equal(last.v, straight.v)

    probe = solver.solve_window(window, programs=programs, cutoff=-np.inf, target=target)
    assert probe.status == "cutoff" and target <= probe.objective <= straight.bound
    assert probe.t.size == 0 and probe.dcm.size == 0
    sol = solver.solve_window(window, programs=programs)
    full = DcmMpcSolver(config, sole=SOLE).solve_window(window)
    assert sol.ok and full.ok and sol.objective == pytest.approx(full.objective, rel=1e-8)
    np.testing.assert_allclose(sol.steps, full.steps, atol=1e-6)
