"""What the timing candidates share: their windows (`WindowReuse`) and condensation
(`condense_reusing`) equal a direct solve's up to rounding, and a relaxation started from
another candidate's point keeps the optimum."""

import numpy as np
import pytest

from drake_dcm.bench.mpc import pushed_dcm_state, recovery_config
from drake_dcm.mpc.condense import condense, condense_reusing
from drake_dcm.mpc.config import MpcConfig, MpcTimingConfig
from drake_dcm.mpc.dcm_mpc import DcmMpcSolver
from drake_dcm.mpc.feasibility import default_sole
from drake_dcm.mpc.solver import _same_constraints
from drake_dcm.mpc.timing import OmegaForTiming, timing_candidates
from drake_dcm.mpc.window import WindowReuse, build_window
from drake_dcm.omega import OmegaTrajectory


def _windows(plan, ref, t0, reuse, omega_of):
    """(plain, shared) windows of every timing candidate at t0."""
    s = DcmMpcSolver(MpcConfig(num_steps=2, timing=MpcTimingConfig(
        enabled=True, adapt_double_support=True)))
    cands = timing_candidates(plan, plan, t0, s.config.timing, s.config.freeze_time)
    assert len(cands) > 3
    x0 = np.c_[ref.dcm.sample(t0).dcm[:2] + np.array([0.02, 0.05]), ref.dcm.sample(t0).dcm_dot[:2]]
    out = []
    for c in cands:
        p = c.apply(plan)
        kw = dict(num_steps=2, dt=s.config.dt, freeze_time=s.config.freeze_time)
        out.append((build_window(plan.with_timing(p), p, t0, x0, omega_of(p), **kw),
                    build_window(plan.with_timing(p), p, t0, x0, omega_of(p), reuse=reuse, **kw)))
    return s, out


def test_candidate_windows_and_condensation_equal_the_direct_ones(fig9_gait):
    plan, ref, _ = fig9_gait
    flat = OmegaForTiming(lambda _: ref.omega)  # flat ground: one constant omega
    reuse = WindowReuse()
    for t0 in (plan.liftoff_time(2) + 0.3, plan.touchdown_time(2) + 0.1):  # single, double
        s, pairs = _windows(plan, ref, t0, reuse, flat)
        for plain, shared in pairs:
            np.testing.assert_allclose(shared.b, plain.b, rtol=1e-14)
            np.testing.assert_allclose(shared.xi_f, plain.xi_f, rtol=0, atol=1e-12)
            np.testing.assert_allclose(shared.xi_dot_f, plain.xi_dot_f, rtol=0, atol=1e-11)
            np.testing.assert_array_equal(shared.M, plain.M)
            a, b = condense(plain, s.weights), condense_reusing(shared, s.weights)
            for f in ("H", "g", "R1", "Z", "z"):
                x, y = getattr(a, f), getattr(b, f)
                np.testing.assert_allclose(y, x, rtol=0, atol=1e-11 * np.abs(x).max(), err_msg=f)
            assert abs(b.c - a.c) <= 1e-11 * abs(a.c)
    # the candidates of one update share their tails: fewer integrations than windows
    assert 0 < len(reuse._kept) < sum(1 for _ in pairs)


def test_shared_windows_do_not_depend_on_the_windows_before_them(fig9_gait):
    """A kept tail is what the window computes itself: the candidates' windows at one update
    are the same bit for bit after other updates' windows (0.1 s before and 0.05 s after,
    whose tails they share) and with nothing before them. (Tails computed in absolute time
    differed in their last bits at 5 of these 20 times.)"""
    plan, ref, _ = fig9_gait
    flat = OmegaForTiming(lambda _: ref.omega)
    for offset in np.arange(0.2, 0.22, 0.001):
        t0 = plan.liftoff_time(2) + offset
        fresh, used = WindowReuse(), WindowReuse()
        for dt in (-0.1, 0.05):
            _windows(plan, ref, t0 + dt, used, flat)
        kept = len(used._kept)
        _, alone = _windows(plan, ref, t0, fresh, flat)
        _, after = _windows(plan, ref, t0, used, flat)
        assert len(used._kept) < kept + len(fresh._kept)  # the updates share tails
        for (_, a), (_, b) in zip(alone, after, strict=True):
            np.testing.assert_array_equal(b.xi_f, a.xi_f)
            np.testing.assert_array_equal(b.xi_dot_f, a.xi_dot_f)


def test_a_varying_omega_is_integrated_for_every_window(fig9_gait):
    plan, ref, _ = fig9_gait
    t = np.linspace(0.0, plan.duration, 200)
    w = 3.2566 * (1.0 + 0.01 * np.sin(t))  # omega(t) of uneven ground: not constant
    varying = OmegaTrajectory(t, w, 3.2566 * 0.01 * np.cos(t))
    reuse = WindowReuse()
    _, pairs = _windows(plan, ref, plan.liftoff_time(2) + 0.3, reuse, lambda _: varying)
    for plain, shared in pairs:
        np.testing.assert_array_equal(shared.b, plain.b)
        np.testing.assert_array_equal(shared.xi_f, plain.xi_f)
        np.testing.assert_array_equal(shared.xi_dot_f, plain.xi_dot_f)
    assert not reuse._kept


def test_a_relaxation_started_from_another_candidates_point_keeps_the_optimum(fig9_gait):
    """The probe of a timing candidate starts its relaxation from the last candidate's
    multipliers and step cuts (valid: the step constraints do not depend on the timing): its
    bound stays below its optimum, and its solve has the optimum of a fresh solver."""
    plan, ref, _ = fig9_gait
    config = recovery_config(2)
    t0 = plan.liftoff_time(2) + 0.4
    x0 = pushed_dcm_state(ref.dcm, t0, np.array([0.0, 300.0]))
    flat = OmegaForTiming(lambda _: ref.omega)
    solver = DcmMpcSolver(config, sole=default_sole())
    cands = timing_candidates(plan, plan, t0, config.timing, config.freeze_time)
    windows = [solver.window(plan.with_timing(p), p, t0, x0, flat(p), share_tails=True)
               for p in (cands[0].apply(plan), cands[3].apply(plan))]
    programs = [solver.programs(w) for w in windows]
    assert _same_constraints(programs[0][1], programs[1][1])
    fresh = DcmMpcSolver(config, sole=default_sole()).solve_window(windows[1])
    assert fresh.ok

    solver.solve_window(windows[0], programs=programs[0], cutoff=-np.inf)
    probe = solver.solve_window(windows[1], programs=programs[1], cutoff=-np.inf)
    relax = solver._exact._prepared[id(programs[1][0])][2]
    assert len(relax.hs)  # the first candidate's step cuts
    assert probe.objective <= fresh.objective * (1 + 1e-9)
    sol = solver.solve_window(windows[1], programs=programs[1])
    assert sol.ok and sol.objective == pytest.approx(fresh.objective, rel=1e-8)
    # a window of the next step has other step constraints: no step cuts carry over
    later = solver.window(plan, plan, plan.liftoff_time(3) + 0.4, x0, flat(plan))
    assert not _same_constraints(solver.programs(later)[1], programs[0][1])
