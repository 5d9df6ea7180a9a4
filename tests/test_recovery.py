"""Push recovery (diagrams/fig9_recovery.yaml): double-support retiming in the timing search,
and closed-loop pushes toward the stance side and late in the swing."""

import dataclasses as dc

import numpy as np
import pytest

from drake_dcm.bench.mpc import pushed_dcm_state
from drake_dcm.mpc.config import FeasibilityConfig, MpcConfig, MpcTimingConfig
from drake_dcm.mpc.dcm_mpc import DcmMpcSolver
from drake_dcm.mpc.feasibility import SoleRectangle
from drake_dcm.mpc.timing import search_timing, timing_candidates, trailing_reach_deadline
from drake_dcm.robot.config import REPO_ROOT
from drake_dcm.runner import run_scenario
from drake_dcm.scenario import load_simulation_scenario
from drake_dcm.validation import ConfigError

DS_TIMING = dict(enabled=True, adapt_double_support=True, min_double_support=0.1,
                 max_double_support=1.0)


def test_retimed_double_support_shifts_every_later_phase(fig9_gait):
    plan, _, _ = fig9_gait
    new = plan.retimed(2, double_support=0.2)
    assert new.double_support_durations[2] == pytest.approx(0.2)
    assert new.single_support_duration(2) == pytest.approx(plan.single_support_duration(2))
    assert new.touchdown_time(2) == pytest.approx(plan.touchdown_time(2))
    for j in range(3, plan.num_steps):
        assert new.liftoff_time(j) == pytest.approx(plan.liftoff_time(j) - 0.25)
    both = plan.retimed(2, 0.8, 0.9, 0.3)
    assert both.single_support_duration(2) == pytest.approx(0.8)
    assert both.double_support_durations[2] == pytest.approx(0.3)
    assert both.single_support_duration(3) == pytest.approx(0.9)
    assert plan.retimed(2, double_support=0.45).step_durations == plan.step_durations
    with pytest.raises(ConfigError, match="double support after step 2"):
        plan.retimed(2, double_support=0.0)


def test_double_support_candidates_respect_grid_and_min_remaining(fig9_gait):
    plan, _, _ = fig9_gait
    cfg = MpcTimingConfig(**DS_TIMING)
    t0 = plan.touchdown_time(2) + 0.1
    c = timing_candidates(plan, plan, t0, cfg, freeze_time=0.05)
    ds = sorted(x.double_support for x in c)
    # the double support ends at or after t0 + 0.15: 0.25 s up to 1.0 s
    np.testing.assert_allclose(ds, np.arange(0.25, 1.001, 0.05))
    assert c[0].double_support == pytest.approx(0.45) and c[0].timing_cost == 0.0
    assert all(x.single_support is None for x in c)
    # off: no adaptation in double support; the initial and the last double support neither
    assert timing_candidates(plan, plan, t0, dc.replace(cfg, adapt_double_support=False),
                             0.05) == []
    assert timing_candidates(plan, plan, 0.5, cfg, 0.05) == []
    assert timing_candidates(plan, plan, plan.touchdown_time(5) + 0.1, cfg, 0.05) == []
    assert timing_candidates(plan, plan, plan.end_of_double_support(2) - 0.03, cfg, 0.05) == []


@pytest.mark.parametrize("force,angle", [(0.0, 0.0), (250.0, 90.0), (250.0, 270.0)])
def test_double_support_search_equals_brute_force(fig9_gait, force, angle):
    plan, ref, omega_of = fig9_gait
    t0 = plan.touchdown_time(2) + 0.15
    a = np.radians(angle)
    x0 = pushed_dcm_state(ref.dcm, t0, force * np.array([np.cos(a), np.sin(a)]))
    s = DcmMpcSolver(MpcConfig(num_steps=2, timing=MpcTimingConfig(**DS_TIMING)))
    fast = search_timing(s, plan, plan, t0, x0, omega_of)
    brute = search_timing(s, plan, plan, t0, x0, omega_of, exhaustive=True)
    assert brute.solved == brute.candidates > 1
    assert fast.objective == pytest.approx(brute.objective, rel=1e-7, abs=1e-10)
    assert fast.candidate == brute.candidate
    assert fast.plan.liftoff_time(3) == pytest.approx(
        plan.touchdown_time(2) + fast.candidate.double_support)
    if force == 0.0:
        assert fast.candidate.double_support == pytest.approx(0.45)


def test_trailing_reach_deadline_is_when_the_com_leaves_the_reach():
    sole = np.array([-0.1, 0.0])
    # d = 0.1 m ahead, 0.5 m/s away from the sole: 0.3 m at 0.4 s
    assert trailing_reach_deadline([0.0, 0.0], [0.5, 0.0], sole, 0.3) == pytest.approx(0.4)
    # toward the sole: it passes over it and is 0.3 m beyond at 0.8 s
    assert trailing_reach_deadline([0.0, 0.0], [-0.5, 0.0], sole, 0.3) == pytest.approx(0.8)
    # sideways, from 0.1 m ahead: |(0.1, 0.5 t)| = 0.3 at t = sqrt(0.08) / 0.5
    assert trailing_reach_deadline([0.0, 0.0], [0.0, 0.5], sole, 0.3) == pytest.approx(
        np.sqrt(0.08) / 0.5)
    assert trailing_reach_deadline([0.25, 0.0], [0.5, 0.0], sole, 0.3) == 0.0  # beyond already
    assert trailing_reach_deadline([0.0, 0.0], [0.0, 0.0], sole, 0.3) == np.inf


def test_double_support_candidates_end_within_the_trailing_reach(fig9_gait):
    plan, _, _ = fig9_gait
    cfg = MpcTimingConfig(**DS_TIMING)
    start = plan.touchdown_time(2)
    t0 = start + 0.1
    # longer than the nominal 0.45 s only up to the deadline; the nominal and shorter stay
    c = timing_candidates(plan, plan, t0, cfg, 0.05, latest_liftoff=start + 0.6)
    np.testing.assert_allclose(sorted(x.double_support for x in c), np.arange(0.25, 0.601, 0.05))
    now = timing_candidates(plan, plan, t0, cfg, 0.05, latest_liftoff=t0)
    np.testing.assert_allclose(sorted(x.double_support for x in now),
                               np.arange(0.25, 0.451, 0.05))
    # a double support already longer than nominal, past the deadline: the earliest end stays
    long = plan.retimed(2, double_support=0.8)
    t1 = start + 0.6
    late = timing_candidates(plan, long, t1, cfg, 0.05, latest_liftoff=t1)
    assert [x.double_support for x in late] == [pytest.approx(0.75)]
    assert timing_candidates(plan, plan, t0, cfg, 0.05, latest_liftoff=np.inf) == \
        timing_candidates(plan, plan, t0, cfg, 0.05)


@pytest.mark.parametrize("field,value", [("min_double_support", 0.0),
                                         ("max_double_support", 0.05),
                                         ("trailing_reach", -0.1), ("trailing_reach", np.nan)])
def test_double_support_fields_are_validated(field, value):
    with pytest.raises(ConfigError, match=f"mpc.timing.{field}"):
        MpcConfig(timing=MpcTimingConfig(**{**DS_TIMING, field: value})).validate()


def test_double_support_rows_on_the_hull_do_not_reward_a_short_double_support(fig9_gait):
    """Just after step 3 lands, the DCM pushed 0.16 m toward it. On the rectangle about the
    reference weight transfer the CoP may not stay under the DCM, and the excess grows with
    the double support's duration, so the timing search cuts it as short as it may; on the
    hull of both soles no candidate leaves the support region."""
    plan, ref, omega_of = fig9_gait
    t0 = plan.touchdown_time(2) + 0.01
    x0 = pushed_dcm_state(ref.dcm, t0, np.array([0.0, 400.0]))
    excess = {}
    for hull in (False, True):
        feas = FeasibilityConfig(cop_constraints=True, double_support_hull=hull)
        s = DcmMpcSolver(MpcConfig(num_steps=2, timing=MpcTimingConfig(**DS_TIMING),
                                   feasibility=feas), sole=SoleRectangle(0.125, 0.07))
        cands = sorted(timing_candidates(plan, plan, t0, s.config.timing, 0.05),
                       key=lambda c: c.double_support)
        out = []
        for c in cands:
            retimed = c.apply(plan)
            sol = s.solve(retimed, retimed, t0, x0, omega_of(retimed))
            _, _, rows = s.programs(sol.window)
            out.append(np.maximum(rows.residual(sol.steps.reshape(-1), sol.vrp), 0.0).sum())
        excess[hull] = np.array(out)
        best = search_timing(s, plan, plan, t0, x0, omega_of).candidate.double_support
        if not hull:
            assert best == pytest.approx(cands[0].double_support)  # the shortest
    assert np.all(np.diff(excess[False]) > 0.0) and excess[False][0] > 0.01
    assert excess[True].max() <= 1e-6


# -- closed loop on diagrams/fig9_recovery.yaml (0.1 s torso pushes on step 3) ---------------


def run_recovery(out, force, phase=0.5, mpc=True, duration=0.0, strategy=True):
    scenario = load_simulation_scenario(REPO_ROOT / "diagrams" / "fig9_recovery.yaml")
    scenario.push.force = list(force)
    scenario.push.phase = phase
    scenario.mpc.enabled = mpc
    scenario.run.figures = False
    scenario.run.duration = duration
    if not strategy:
        scenario.control.wbc.cmp_max_offset = 0.0
    return run_scenario(scenario, out, progress=False)


def test_fig9_recovery_survives_twice_the_paper_push_at_mid_swing(tmp_path):
    summary = run_recovery(tmp_path, [0.0, 400.0, 0.0])
    assert not summary["fell"], summary["fall_reason"]
    assert summary["steps_taken"] == 6 and summary["mpc_failures"] == 0
    assert summary["step_adjustments"][2]["outward"] > 0.04  # 5.0 cm


def test_stance_side_push_is_caught_by_the_angular_momentum_strategy(tmp_path):
    """300 N toward the stance foot at mid swing: without the angular momentum strategy the DCM
    leaves the stance sole's outer edge, where no step can reach it (6.5 cm out by 5.35 s), and
    the robot falls in the next swing (5.9 s); with it the CMP leaves the sole instead and the
    DCM stays on it, through the double support after the inward step (to 5.4 s)."""
    summary = run_recovery(tmp_path, [0.0, -300.0, 0.0], duration=5.4)
    assert not summary["fell"], summary["fall_reason"]
    assert summary["steps_taken"] == 3 and summary["wbc_failures"] == 0
    assert summary["dcm_outside_support_after_push_max_m"] < 0.01


@pytest.mark.slow
def test_stance_side_push_falls_without_the_angular_momentum_strategy(tmp_path):
    short = run_recovery(tmp_path / "short", [0.0, -300.0, 0.0], duration=5.4, strategy=False)
    assert short["dcm_outside_support_after_push_max_m"] > 0.03
    assert run_recovery(tmp_path / "long", [0.0, -300.0, 0.0], duration=6.3, strategy=False)["fell"]


@pytest.mark.slow
def test_stance_side_push_at_mid_swing_is_survived(tmp_path):
    summary = run_recovery(tmp_path, [0.0, -300.0, 0.0])
    assert not summary["fell"], summary["fall_reason"]
    assert summary["steps_taken"] == 6 and summary["mpc_failures"] == 0


@pytest.mark.slow
def test_early_stance_side_push_is_survived(tmp_path):
    summary = run_recovery(tmp_path, [0.0, -250.0, 0.0], phase=0.1)
    assert not summary["fell"], summary["fall_reason"]
    assert summary["steps_taken"] == 6


@pytest.mark.slow
def test_late_push_that_fixed_steps_survive_is_survived(tmp_path):
    """+y 450 N at phase 0.9 of step 3: the fixed steps walk through it, and so does the MPC
    (with the double support's rows on the hull of both soles; on the rectangle about the
    reference weight transfer it cut the double support short and fell)."""
    fixed = run_recovery(tmp_path / "fixed", [0.0, 450.0, 0.0], phase=0.9, mpc=False)
    assert not fixed["fell"], fixed["fall_reason"]
    summary = run_recovery(tmp_path / "mpc", [0.0, 450.0, 0.0], phase=0.9)
    assert not summary["fell"], summary["fall_reason"]
    assert summary["steps_taken"] == 6 and summary["mpc_failures"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig8_turning_walk", "fig10_diagonal_push"])
def test_paper_experiments_with_the_recovery_mpc(tmp_path, name):
    """Figs. 8 and 10 with fig9_recovery's MPC section (timing, CoP, swing reach, T = 20)."""
    scenario = load_simulation_scenario(REPO_ROOT / "diagrams" / f"{name}.yaml")
    recovery = load_simulation_scenario(REPO_ROOT / "diagrams" / "fig9_recovery.yaml")
    scenario.mpc, scenario.robot.reachability = recovery.mpc, recovery.robot.reachability
    scenario.run.figures = False
    summary = run_scenario(scenario, tmp_path, progress=False)
    assert not summary["fell"], summary["fall_reason"]
    assert summary["steps_taken"] == 6 and summary["mpc_failures"] == 0
    if name == "fig8_turning_walk":
        assert summary["final_yaw_rad"] == pytest.approx(0.9, abs=0.05)


def fast_walk(force: tuple[float, float], phase: float = 0.5):
    """fig9_recovery at Fig. 7's pace (0.35 m, 1.0 s steps, 0.3 s double support) with a
    horizontal push `force` (N, world) at `phase` of step 3's single support."""
    return load_simulation_scenario(
        REPO_ROOT / "diagrams" / "fig9_recovery.yaml",
        scenario_text="{plan: {walk: {step_length: 0.35, step_duration: 1.0, "
                      "double_support_duration: 0.3}}, "
                      f"push: {{force: [{force[0]}, {force[1]}, 0.0], phase: {phase}}}, "
                      "run: {figures: false}}")


def fast_walk_survives_only_with(tmp_path, force: tuple[float, float], switch_off) -> None:
    """`fast_walk(force)` is survived, and with `switch_off(scenario)` applied it falls."""
    scenario = fast_walk(force)
    summary = run_scenario(scenario, tmp_path / "on", progress=False)
    assert not summary["fell"], summary["fall_reason"]
    assert summary["steps_taken"] == 6 and summary["mpc_failures"] == 0
    switch_off(scenario)
    assert run_scenario(scenario, tmp_path / "off", progress=False)["fell"]


@pytest.mark.slow
def test_fast_walk_forward_push_is_survived_within_the_trailing_reach(tmp_path):
    """450 N forward: without the trailing reach (double supports longer than nominal only
    while the CoM is within the trailing sole's reach) it falls."""
    fast_walk_survives_only_with(
        tmp_path, (450.0, 0.0), lambda s: setattr(s.mpc.timing, "trailing_reach", 0.0))


@pytest.mark.slow
def test_fast_walk_forward_push_needs_the_swinging_legs_posture_weight(tmp_path):
    """300 N forward (fixed steps survive it): the trailing leg is stretched straight by
    lift-off, where its Jacobian loses the direction along the leg. With the swinging leg's
    posture weighted as the legs' default 1e-3 nothing bends the knee again: the leg swings
    stiff-kneed, its foot drags and lands short, and the robot falls; with fig9_recovery's 0.1
    the knee bends and the step lands."""
    fast_walk_survives_only_with(
        tmp_path, (300.0, 0.0), lambda s: setattr(s.control.wbc, "w_posture_swing_leg", 0.0))


def liftoff_lead(scenario, out) -> np.ndarray:
    """How much earlier than planned (s) each foot of a run of `scenario` lifted off (the
    sequencer's contact flags, logged every 0.01 s: a lift-off on time shows 0-0.01 s late)."""
    run_scenario(scenario, out, progress=False)
    log = np.load(out / "log.npz")
    lifted = (log["contact"][:-1] == 1.0) & (log["contact"][1:] == 0.0)
    observed = log["t"][1:][lifted.any(axis=1)]
    plan = scenario.plan.build()
    return np.array([plan.liftoff_time(i) for i in range(len(observed))]) - observed


@pytest.mark.slow
def test_fast_walk_without_a_push_keeps_the_nominal_timing(tmp_path):
    """With fig9_recovery's timing weight (20 s^-2) the unpushed walk lifts every foot when
    planned; with the solver's default 0.5 the DCM's tracking error makes shorter phases a
    little cheaper, and the walk gains 0.05 s on its plan at every step from the second on."""
    scenario = fast_walk((0.0, 0.0))
    lead = liftoff_lead(scenario, tmp_path / "tuned")
    assert len(lead) == 6 and np.all((lead <= 1e-9) & (lead > -0.011)), lead
    scenario.mpc.timing.weight = 0.5
    assert liftoff_lead(scenario, tmp_path / "default").max() > 0.04


@pytest.mark.slow
def test_fast_walk_late_forward_push_that_fixed_steps_survive_is_survived(tmp_path):
    """400 N forward at phase 0.9 of step 3: the fixed steps walk through it, and so does the
    MPC (with the timing weight 0.5 the walk ran ahead of its plan, the push came at the end
    of the next double support instead, and the robot fell two steps later)."""
    scenario = fast_walk((400.0, 0.0), phase=0.9)
    scenario.mpc.enabled = False
    fixed = run_scenario(scenario, tmp_path / "fixed", progress=False)
    assert not fixed["fell"], fixed["fall_reason"]
    scenario.mpc.enabled = True
    summary = run_scenario(scenario, tmp_path / "mpc", progress=False)
    assert not summary["fell"], summary["fall_reason"]
    assert summary["steps_taken"] == 6 and summary["mpc_failures"] == 0


def test_recovery_form_solves_at_the_end_of_the_plan():
    """In the last double support no step is left to adjust; with the CoP rows, a pushed DCM
    still gets a plan (the node programs have no yaw bounds to set)."""
    from drake_dcm.bench.mpc import recovery_config
    from drake_dcm.footsteps import WalkConfig, generate_walk
    from drake_dcm.mpc.feasibility import default_sole
    from drake_dcm.mpc.timing import OmegaForTiming
    from drake_dcm.reference import plan_reference

    plan = generate_walk(WalkConfig(num_steps=6, step_length=0.35, step_duration=1.0,
                                    double_support_duration=0.3))
    ref = plan_reference(plan)
    s = DcmMpcSolver(recovery_config(2), sole=default_sole())
    omega_of = OmegaForTiming(lambda _: ref.omega)
    assert plan.touchdown_time(plan.num_steps - 1) == pytest.approx(6.7)
    for t0 in (6.65, 6.7, 6.8):  # the last swing is frozen, then the last double support
        for angle in (90.0, 270.0):
            a = np.radians(angle)
            x0 = pushed_dcm_state(ref.dcm, t0, 100.0 * np.array([np.cos(a), np.sin(a)]))
            r = search_timing(s, plan, plan, t0, x0, omega_of)
            assert r.solution.ok and r.solution.steps.size == 0
