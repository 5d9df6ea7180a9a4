import dataclasses as dc
import math

import numpy as np
import pytest

from drake_dcm.cop_reference import build_cop_reference
from drake_dcm.footsteps import WalkConfig, generate_walk
from drake_dcm.geometry import GRAVITY
from drake_dcm.omega import ComHeightPlan, OmegaTrajectory, plan_omega
from drake_dcm.validation import ConfigError


def stair_plan(heights):
    plan = generate_walk(WalkConfig(num_steps=len(heights), step_length=0.25))
    return plan.with_steps([dc.replace(s, z=z) for s, z in zip(plan.steps, heights, strict=True)])


UP_AND_DOWN = [0.15, 0.15, 0.0, 0.0, -0.15, -0.15]


@pytest.mark.parametrize("dz", [0.6, 0.925, 1.1])
def test_flat_ground_gives_constant_omega(dz):
    cop = build_cop_reference(generate_walk(WalkConfig(num_steps=4)))
    omega = plan_omega(ComHeightPlan(cop, dz))
    expected = math.sqrt(GRAVITY / dz)
    t = np.linspace(-1.0, cop.duration + 1.0, 3001)
    s = omega.sample(t)
    assert np.max(np.abs(s.omega - expected)) < 1e-12
    assert np.max(np.abs(s.omega_dot)) < 1e-12
    assert np.max(np.abs(s.b - expected)) < 1e-12
    if dz == 0.925:
        assert expected == pytest.approx(3.2566, abs=1e-4)


def test_varying_height_reproduces_planned_vertical_acceleration():
    height = ComHeightPlan(build_cop_reference(stair_plan(UP_AND_DOWN)), 0.925)
    omega = plan_omega(height, dt=0.005)
    t = np.linspace(0.0, height.t_end, 5001)
    w, h = omega.sample(t), height.sample(t)
    assert np.ptp(h.z) == pytest.approx(0.30)  # the plan really goes up and down
    assert np.ptp(w.omega) > 0.3  # and omega really varies
    residual = h.zddot + GRAVITY - (w.omega**2 - w.omega_dot) * (h.z - h.z_ecmp)
    # between the 5 ms RK4 nodes the Hermite interpolant carries the error
    assert np.max(np.abs(residual)) < 1e-4


def test_omega_converges_at_fourth_order_to_a_fine_solution():
    height = ComHeightPlan(build_cop_reference(stair_plan(UP_AND_DOWN)), 0.925)
    fine = plan_omega(height, dt=1e-4)
    t = np.linspace(0.0, height.t_end, 101)  # Hermite interpolation is 4th order too
    errs = [np.max(np.abs(plan_omega(height, dt=dt).sample(t).omega - fine.sample(t).omega))
            for dt in (0.04, 0.02, 0.01)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.5), (errs, orders)


def test_height_not_above_ground_is_rejected():
    cop = build_cop_reference(generate_walk(WalkConfig(num_steps=2)))
    with pytest.raises(ConfigError, match=r"com_height = -0.1 m: must be in \(0, inf\) m"):
        ComHeightPlan(cop, -0.1)


def test_constant_trajectory():
    w = OmegaTrajectory.constant(3.0).sample(np.array([0.0, 5.0]))
    assert np.all(w.omega == 3.0) and np.all(w.b == 3.0)


@pytest.mark.parametrize("g", [GRAVITY, 1.62, 24.8])
def test_gravity_scales_omega_and_keeps_the_vrp_at_com_height(g):
    """On flat ground omega = sqrt(g / h) and the VRP's height above the eCMP,
    g / (omega^2 - omegadot), is the CoM height h for any g; the reference, the standing
    reference and the OmegaPlanner take the same g; on stairs omega(t) still solves
    omega^2 - omegadot = (zddot + g) / (z - z_ecmp)."""
    from drake_dcm.reference import ReferenceConfig, plan_reference, standing_reference
    from drake_dcm.systems.omega_planner import OmegaPlanner

    plan = generate_walk(WalkConfig(num_steps=4))
    ref = plan_reference(plan, ReferenceConfig(com_height=0.9), gravity=g)
    w = ref.omega.sample(ref.dcm.t)
    np.testing.assert_allclose(w.omega, math.sqrt(g / 0.9), rtol=1e-12)
    np.testing.assert_allclose(w.vrp_height(g), 0.9, rtol=1e-12)
    np.testing.assert_allclose(ref.dcm.vrp[:, 2] - ref.cop.sample(ref.dcm.t)[:, 2], 0.9,
                               atol=1e-12)
    stand = standing_reference(plan, 0.9, 3.0, gravity=g)
    assert stand.omega.sample(1.0).omega[0] == pytest.approx(math.sqrt(g / 0.9), rel=1e-12)
    planner = OmegaPlanner(plan, 0.9, gravity=g)
    assert planner.plan(plan).sample(2.0).omega[0] == pytest.approx(math.sqrt(g / 0.9),
                                                                     rel=1e-12)
    if g < 9.0:
        return  # the stairs' height changes need zddot > -g
    height = ComHeightPlan(build_cop_reference(stair_plan(UP_AND_DOWN)), 0.925)
    t = np.linspace(0.0, height.t_end, 5001)  # between the RK4 nodes too
    w, h = plan_omega(height, dt=0.005, gravity=g).sample(t), height.sample(t)
    residual = h.zddot + g - (w.omega**2 - w.omega_dot) * (h.z - h.z_ecmp)
    assert np.max(np.abs(residual)) < 1e-4
