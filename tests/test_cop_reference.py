import numpy as np
import pytest

from drake_dcm.cop_reference import build_cop_reference, foot_index
from drake_dcm.footsteps import WalkConfig, generate_walk
from drake_dcm.geometry import min_jerk_basis, rot2, side_sign


@pytest.fixture(params=[0.0, 0.9])
def plan(request):
    return generate_walk(WalkConfig(num_steps=6, step_length=0.3, total_yaw=request.param,
                                    step_duration=1.0, double_support_duration=0.3))


def test_basis_end_conditions():
    T = 0.7
    for d, expected in ((0, [[1, 0, 0, 0], [0, 0, 1, 0]]), (1, [[0, 1, 0, 0], [0, 0, 0, 1]]),
                        (2, [[0, 0, 0, 0], [0, 0, 0, 0]])):
        assert min_jerk_basis(np.array([0.0, 1.0]), T, d) == pytest.approx(np.array(expected),
                                                                            abs=1e-12)


def test_basis_derivatives_match_finite_differences():
    T, s, h = 0.45, np.linspace(0.05, 0.95, 19), 1e-6
    for d in (0, 1):
        numeric = (min_jerk_basis(s + h / T, T, d) - min_jerk_basis(s - h / T, T, d)) / (2 * h)
        assert min_jerk_basis(s, T, d + 1) == pytest.approx(numeric, abs=1e-5)


def test_cop_is_c1_continuous(plan):
    cop = build_cop_reference(plan)
    eps = 1e-9
    for tb in cop.t_end[:-1]:
        for d in (0, 1):
            left = cop.sample(np.array([tb - eps]), d)
            right = cop.sample(np.array([tb + eps]), d)
            assert np.max(np.abs(left - right)) < 1e-6, (tb, d)
    # and its velocity is bounded (no jumps anywhere)
    t = np.linspace(0, cop.duration, 20001)
    p = cop.sample(t)
    assert np.max(np.abs(np.diff(p, axis=0))) < 1e-3


def test_single_support_cop_sits_at_stance_foot_plus_inward_offset(plan):
    cop = build_cop_reference(plan)
    for i in range(plan.num_steps):
        stance = plan.stance_foot(i)
        t = np.linspace(plan.liftoff_time(i), plan.touchdown_time(i), 7)
        expected = stance.xy + rot2(stance.yaw) @ np.array([0.0, -side_sign(stance.side) * 0.02])
        assert cop.sample(t)[:, :2] == pytest.approx(np.tile(expected, (7, 1)), abs=1e-12)
    left, right = plan.final_feet()
    assert cop.sample(np.array([plan.duration + 1.0]))[0, :2] == pytest.approx(
        0.5 * (left.xy + right.xy), abs=1e-12)


def test_reference_is_affine_in_step_positions(plan):
    """Eq. 19: v_y,s = M (P_s + F_e f), so moving one step moves the CoP linearly."""
    cop = build_cop_reference(plan)
    t = np.linspace(0, cop.duration, 301)
    M = cop.M(t)
    feet = cop.feet.copy()
    feet[foot_index(2), :2] += [0.05, -0.03]
    moved = build_cop_reference(plan.with_steps(
        [s.moved(s.x + 0.05, s.y - 0.03, s.yaw) if j == 2 else s
         for j, s in enumerate(plan.steps)]))
    assert M @ (cop.P_s + cop.F_e @ feet) == pytest.approx(moved.sample(t), abs=1e-12)
    # the step only influences the segments that touch it: the transfer onto it after its
    # touchdown (DS_2, segment 6), the hold while step 3 swings (7), the transfer off it (8)
    touched = np.flatnonzero(np.any(cop.F_e[:, [foot_index(2)]] != 0, axis=1)) // 4
    assert set(touched.tolist()) == {6, 7, 8}
