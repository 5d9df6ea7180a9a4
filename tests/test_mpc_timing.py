"""Step timing adaptation in the MPC: a pushed DCM shortens the swing, the pruned search is
the brute-force optimum over the candidates, and with timing off nothing changes."""

import dataclasses as dc

import numpy as np
import pytest

from drake_dcm.bench.mpc import pushed_dcm_state
from drake_dcm.mpc.config import MpcConfig, MpcTimingConfig
from drake_dcm.mpc.dcm_mpc import DcmMpcSolver
from drake_dcm.mpc.timing import search_timing, timing_candidates
from drake_dcm.reference import plan_reference

OMEGA = 3.2566  # rad/s, sqrt(g / 0.925)


def solver(**timing):
    return DcmMpcSolver(MpcConfig(num_steps=2, timing=MpcTimingConfig(enabled=True, **timing)))


def state(ref, t0, dy=0.0, dx=0.0):
    """Reference DCM state at t0 moved by (dx, dy) m, its rate by omega times that."""
    s = ref.dcm.sample(t0)
    d = np.array([dx, dy])
    return np.c_[s.dcm[:2] + d, s.dcm_dot[:2] + OMEGA * d]


def test_unpushed_keeps_the_nominal_timing(fig9_gait):
    plan, ref, omega_of = fig9_gait
    t0 = plan.liftoff_time(2) + 0.5
    r = search_timing(solver(), plan, plan, t0, state(ref, t0), omega_of)
    assert r.solution.ok and r.candidate.single_support == pytest.approx(1.05)
    assert r.plan.step_durations == plan.step_durations


@pytest.mark.parametrize("dx,dy", [(0.0, 0.08), (0.0, 0.10), (0.08, 0.0)])
def test_pushed_dcm_shortens_the_swing(fig9_gait, dx, dy):
    plan, ref, omega_of = fig9_gait
    t0 = plan.liftoff_time(2) + 0.5  # mid swing of step 3 (left foot)
    r = search_timing(solver(), plan, plan, t0, state(ref, t0, dy, dx), omega_of)
    assert r.solution.ok
    assert r.candidate.single_support <= 1.05 - 0.1 - 1e-9
    assert r.plan.touchdown_time(2) < plan.touchdown_time(2) - 0.1
    # and the retimed solution beats the nominal timing's MPC objective
    nominal = solver().solve(plan, plan, t0, state(ref, t0, dy, dx), omega_of(plan))
    assert r.objective < nominal.objective


@pytest.mark.parametrize("adapt_next", [False, True])
@pytest.mark.parametrize("force,angle,t_off", [(0.0, 0.0, 0.3), (150.0, 90.0, 0.5),
                                               (300.0, 90.0, 0.4), (250.0, 200.0, 0.6),
                                               (300.0, 0.0, 0.2)])
def test_search_equals_brute_force(fig9_gait, adapt_next, force, angle, t_off):
    plan, ref, omega_of = fig9_gait
    t0 = plan.liftoff_time(2) + t_off
    a = np.radians(angle)
    x0 = pushed_dcm_state(ref.dcm, t0, force * np.array([np.cos(a), np.sin(a)]))
    s = solver(adapt_next=adapt_next, weight=0.3)
    fast = search_timing(s, plan, plan, t0, x0, omega_of)
    brute = search_timing(s, plan, plan, t0, x0, omega_of, exhaustive=True)
    assert brute.solved == brute.candidates == len(
        timing_candidates(plan, plan, t0, s.config.timing, s.config.freeze_time))
    assert fast.objective == pytest.approx(brute.objective, rel=1e-7, abs=1e-10)
    assert fast.candidate == brute.candidate
    np.testing.assert_allclose(fast.solution.steps, brute.solution.steps, atol=1e-6)
    assert fast.solved <= brute.solved


def test_candidates_respect_min_remaining_and_grid(fig9_gait):
    plan, _, _ = fig9_gait
    cfg = MpcTimingConfig(enabled=True, min_single_support=0.5, grid=0.05, min_remaining=0.15)
    t0 = plan.liftoff_time(2) + 0.6
    c = timing_candidates(plan, plan, t0, cfg, freeze_time=0.05)
    durations = sorted(x.single_support for x in c)
    # touchdown at or after t0 + 0.15: single support >= 0.75, up to the nominal 1.05
    np.testing.assert_allclose(durations, np.arange(0.75, 1.051, 0.05))
    assert c[0].single_support == pytest.approx(1.05) and c[0].timing_cost == 0.0
    both = timing_candidates(plan, plan, t0, dc.replace(cfg, adapt_next=True), 0.05)
    assert len(both) == len(c) * 12  # the next step: 1.05 down to 0.5


def test_no_adaptation_in_double_support_or_frozen_swing(fig9_gait):
    plan, ref, omega_of = fig9_gait
    cfg = MpcTimingConfig(enabled=True)
    ds = plan.touchdown_time(1) + 0.2
    frozen = plan.touchdown_time(2) - 0.03
    for t0 in (ds, frozen, 0.5):
        assert timing_candidates(plan, plan, t0, cfg, freeze_time=0.05) == []
        s = solver()
        r = search_timing(s, plan, plan, t0, state(ref, t0, 0.1), omega_of)
        direct = s.solve(plan, plan, t0, state(ref, t0, 0.1), omega_of(plan))
        assert r.candidate is None and r.plan is plan
        np.testing.assert_array_equal(r.solution.steps, direct.steps)
        np.testing.assert_array_equal(r.solution.dcm, direct.dcm)


def test_a_retimed_plan_in_effect_stays_a_candidate_when_late(fig9_gait):
    plan, ref, omega_of = fig9_gait
    short = plan.retimed(2, 0.75)
    t0 = short.touchdown_time(2) - 0.1  # 0.1 s left: no earlier candidate, the current one stays
    c = timing_candidates(plan, short, t0, MpcTimingConfig(enabled=True), 0.05)
    assert min(x.single_support for x in c) == pytest.approx(0.75)
    r = search_timing(solver(), plan, short, t0, state(ref, t0, 0.05), omega_of)
    assert r.solution.ok and r.candidate.single_support >= 0.75 - 1e-9


def _mpc_diagram(plan, ref, timing, dcm_offset, t_dcm):
    """DcmMpc fed a constant DCM state; with timing on omega follows the adjusted plan."""
    from pydrake.common.value import Value
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

    from drake_dcm.systems.dcm_mpc import DcmMpc
    from drake_dcm.systems.omega_planner import OmegaPlanner

    b = DiagramBuilder()
    source = b.AddSystem(ConstantValueSource(Value[object](plan)))
    omega = b.AddSystem(OmegaPlanner(plan, 0.925))
    config = MpcConfig(num_steps=2, timing=MpcTimingConfig(enabled=timing))
    mpc = b.AddSystem(DcmMpc(config, ref, omega_of=omega.plan if timing else None))
    s = ref.dcm.sample(t_dcm)
    dcm = b.AddSystem(ConstantVectorSource(s.dcm + np.r_[dcm_offset, 0.0]))
    dcm_dot = b.AddSystem(ConstantVectorSource(s.dcm_dot + OMEGA * np.r_[dcm_offset, 0.0]))
    b.Connect((mpc.GetOutputPort("adjusted_plan") if timing else source.get_output_port()),
              omega.get_input_port())
    b.Connect(source.get_output_port(), mpc.GetInputPort("footstep_plan"))
    b.Connect(omega.get_output_port(), mpc.GetInputPort("omega"))
    b.Connect(dcm.get_output_port(), mpc.GetInputPort("dcm"))
    b.Connect(dcm_dot.get_output_port(), mpc.GetInputPort("dcm_dot"))
    return b.Build(), mpc, omega


def _run_updates(diagram, t_start, t_end):
    from pydrake.systems.analysis import Simulator

    sim = Simulator(diagram)
    sim.get_mutable_context().SetTime(t_start)
    sim.Initialize()
    sim.AdvanceTo(t_end)
    return sim.get_context()


def test_system_with_timing_off_is_the_plain_solver(fig9_gait):
    plan, _, _ = fig9_gait
    ref = plan_reference(plan)
    t0 = plan.liftoff_time(2) + 0.5
    diagram, mpc, _ = _mpc_diagram(plan, ref, False, (0.0, 0.08), t0)
    ctx = _run_updates(diagram, t0, t0 + 0.001)  # the update at t0
    out = mpc.GetOutputPort("adjusted_plan").Eval(mpc.GetMyContextFromRoot(ctx))
    s = ref.dcm.sample(t0)
    d = np.array([0.0, 0.08])
    x0 = np.c_[s.dcm[:2] + d, s.dcm_dot[:2] + OMEGA * d]
    direct = DcmMpcSolver(MpcConfig(num_steps=2)).solve(plan, plan, t0, x0, ref.omega)
    assert out.step_durations == plan.step_durations
    for row, j in zip(direct.steps, direct.window.step_indices, strict=True):
        assert [out.steps[j].x, out.steps[j].y, out.steps[j].yaw] == list(row)


def test_system_with_timing_on_outputs_the_retimed_plan_and_its_reference(fig9_gait):
    plan, _, _ = fig9_gait
    ref = plan_reference(plan)
    t0 = plan.liftoff_time(2) + 0.5
    diagram, mpc, omega = _mpc_diagram(plan, ref, True, (0.0, 0.08), t0)
    ctx = _run_updates(diagram, t0, t0 + 0.101)  # updates at t0, t0 + 0.05, t0 + 0.1
    mctx = mpc.GetMyContextFromRoot(ctx)
    out = mpc.GetOutputPort("adjusted_plan").Eval(mctx)
    assert out.touchdown_time(2) < plan.touchdown_time(2) - 0.1
    assert out.step_durations[:2] == plan.step_durations[:2]
    reference = mpc.GetOutputPort("dcm_reference").Eval(mctx)
    assert reference.t[0] == pytest.approx(t0 + 0.1)
    # the omega planner follows the adjusted plan (constant on flat ground)
    w = omega.get_output_port().Eval(omega.GetMyContextFromRoot(ctx))
    np.testing.assert_allclose(w.omega, OMEGA, atol=1e-4)


@pytest.mark.parametrize("t_off,force,angle", [(0.5, 250.0, 90.0), (0.4, 320.0, 200.0),
                                               (0.7, 300.0, 0.0), (1.25, 250.0, 270.0)])
def test_recovery_search_equals_brute_force(fig9_gait, t_off, force, angle):
    """The fig9_recovery form (the CoP rows, double-support retiming): the search with the
    relaxation's probes and bounds finds the brute-force optimum (t_off 1.25: in the double
    support after step 3)."""
    from drake_dcm.mpc.config import FeasibilityConfig
    from drake_dcm.mpc.feasibility import SoleRectangle

    plan, ref, omega_of = fig9_gait
    t0 = plan.liftoff_time(2) + t_off
    a = np.radians(angle)
    x0 = pushed_dcm_state(ref.dcm, t0, force * np.array([np.cos(a), np.sin(a)]))
    config = MpcConfig(num_steps=2, time_limit=60.0, timing=MpcTimingConfig(
        enabled=True, adapt_double_support=True), feasibility=FeasibilityConfig(
        cop_constraints=True))
    fast = search_timing(DcmMpcSolver(config, sole=SoleRectangle(0.125, 0.07)), plan, plan, t0,
                         x0, omega_of)
    brute = search_timing(DcmMpcSolver(config, sole=SoleRectangle(0.125, 0.07)), plan, plan,
                          t0, x0, omega_of, exhaustive=True)
    assert brute.candidates > 1 and brute.solved == brute.candidates
    assert fast.solution.ok and brute.solution.ok
    assert fast.objective == pytest.approx(brute.objective, rel=1e-7)
    assert fast.candidate == brute.candidate
    np.testing.assert_allclose(fast.solution.steps, brute.solution.steps, atol=1e-5)
    assert fast.solved < brute.solved
