"""The DcmMpc and OmegaPlanner LeafSystems on their own, in small diagrams."""

import numpy as np
import pytest
from pydrake.common.value import Value
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource, LogVectorOutput

from drake_dcm.footsteps import WalkConfig, generate_walk
from drake_dcm.mpc.config import MpcConfig
from drake_dcm.mpc.stats import STATS, STATUS_CODES
from drake_dcm.mpc.window import first_adjustable_step
from drake_dcm.reachability import ReachabilityConfig
from drake_dcm.reference import plan_reference
from drake_dcm.systems.dcm_mpc import DcmMpc
from drake_dcm.systems.omega_planner import OmegaPlanner

PLAN = generate_walk(WalkConfig(num_steps=6))
NOMINAL = plan_reference(PLAN)


def build(config, dcm_offset=(0.0, 0.0), t_dcm=3.0):
    """MPC fed a constant DCM state: the reference at t_dcm shifted by dcm_offset (m)."""
    b = DiagramBuilder()
    plan = b.AddSystem(ConstantValueSource(Value[object](PLAN)))
    omega = b.AddSystem(OmegaPlanner(PLAN, 0.925))
    s = NOMINAL.dcm.sample(t_dcm)
    dcm = b.AddSystem(ConstantVectorSource(s.dcm + np.r_[dcm_offset, 0.0]))
    dcm_dot = b.AddSystem(ConstantVectorSource(s.dcm_dot))
    mpc = b.AddSystem(DcmMpc(config, NOMINAL))
    b.Connect(plan.get_output_port(), omega.get_input_port())
    b.Connect(plan.get_output_port(), mpc.GetInputPort("footstep_plan"))
    b.Connect(omega.get_output_port(), mpc.GetInputPort("omega"))
    b.Connect(dcm.get_output_port(), mpc.GetInputPort("dcm"))
    b.Connect(dcm_dot.get_output_port(), mpc.GetInputPort("dcm_dot"))
    steps_log = LogVectorOutput(mpc.GetOutputPort("steps"), b, publish_period=0.05)
    stats_log = LogVectorOutput(mpc.GetOutputPort("mpc_stats"), b, publish_period=0.05)
    diagram = b.Build()
    return diagram, mpc, steps_log, stats_log


def run(diagram, t_start, t_end):
    sim = Simulator(diagram)
    sim.get_mutable_context().SetTime(t_start)
    sim.Initialize()
    sim.AdvanceTo(t_end)
    return sim


def stats_of(diagram, mpc, sim):
    ctx = mpc.GetMyContextFromRoot(sim.get_context())
    return dict(zip(STATS, mpc.GetOutputPort("mpc_stats").Eval(ctx), strict=True))


def test_updates_every_period_and_moves_steps_outward_after_a_lateral_offset():
    diagram, mpc, _, _ = build(MpcConfig(), dcm_offset=(0.0, 0.08), t_dcm=4.2)
    sim = run(diagram, 4.2, 4.5)
    stats = stats_of(diagram, mpc, sim)
    assert stats["updates"] == 6 and stats["failures"] == 0  # t = 4.20, ..., 4.45
    assert stats["status"] == STATUS_CODES["optimal"] and stats["solve_ms"] > 0
    plan = mpc.GetOutputPort("adjusted_plan").Eval(mpc.GetMyContextFromRoot(sim.get_context()))
    # step 2 (left) swings at t = 4.2; the DCM is 8 cm to the left: it lands further left
    assert plan.steps[2].y > PLAN.steps[2].y + 0.01
    reference = mpc.GetOutputPort("dcm_reference").Eval(
        mpc.GetMyContextFromRoot(sim.get_context()))
    assert reference.t[0] == pytest.approx(4.45) and reference.dcm.shape[1] == 3
    start = NOMINAL.dcm.sample(4.2).dcm[:2] + np.array([0, 0.08])
    assert reference.dcm[0, :2] == pytest.approx(start)


def test_swing_step_freezes_for_the_last_period_of_single_support():
    touchdown = PLAN.touchdown_time(2)
    assert first_adjustable_step(PLAN, touchdown - 0.06, 0.05) == 2
    assert first_adjustable_step(PLAN, touchdown - 0.05, 0.05) == 3
    assert first_adjustable_step(PLAN, touchdown - 0.01, 0.05) == 3
    diagram, _, steps_log, _ = build(MpcConfig(), dcm_offset=(0.0, 0.1), t_dcm=4.2)
    sim = run(diagram, touchdown - 0.3, touchdown + 0.2)
    log = steps_log.FindLog(sim.get_context())
    y2 = log.data()[3 * 2 + 1]  # y of steps[2]
    t = log.sample_times()
    moving, frozen = y2[t < touchdown - 0.1], y2[t > touchdown - 0.05 + 1e-6]
    assert np.ptp(moving) > 1e-3  # it was being adjusted while it swung
    assert np.ptp(frozen) == 0.0 and frozen[0] != PLAN.steps[2].y  # then it froze, adjusted


def test_infeasible_setup_reports_a_status_and_keeps_the_nominal_plan():
    config = MpcConfig(yaw_range=0.01, reachability=ReachabilityConfig(yaw_min=0.35, yaw_max=0.4))
    diagram, mpc, _, _ = build(config, t_dcm=1.2)
    sim = run(diagram, 1.2, 1.4)
    stats = stats_of(diagram, mpc, sim)
    assert stats["status"] == STATUS_CODES["infeasible"]
    assert stats["failures"] == stats["updates"] == 4
    plan = mpc.GetOutputPort("adjusted_plan").Eval(mpc.GetMyContextFromRoot(sim.get_context()))
    assert plan.steps == PLAN.steps


def test_forced_failure_keeps_the_nominal_reference():
    diagram, mpc, _, _ = build(MpcConfig(force_failure=True), dcm_offset=(0.0, 0.1), t_dcm=2.0)
    sim = run(diagram, 2.0, 2.2)
    stats = stats_of(diagram, mpc, sim)
    assert stats["failures"] == stats["updates"] == 4
    assert stats["status"] == STATUS_CODES["error"]
    ctx = mpc.GetMyContextFromRoot(sim.get_context())
    reference = mpc.GetOutputPort("dcm_reference").Eval(ctx)
    assert np.array_equal(reference.t, NOMINAL.dcm.t)
    assert np.array_equal(reference.dcm, NOMINAL.dcm.dcm)
    assert mpc.GetOutputPort("adjusted_plan").Eval(ctx).steps == PLAN.steps


def test_omega_planner_outputs_the_reverse_time_plan():
    planner = OmegaPlanner(PLAN, 0.925)
    ctx = planner.CreateDefaultContext()
    planner.get_input_port().FixValue(ctx, Value[object](PLAN))
    omega = planner.get_output_port().Eval(ctx)
    assert omega.sample(3.0).omega[0] == pytest.approx(np.sqrt(9.81 / 0.925), abs=1e-12)
