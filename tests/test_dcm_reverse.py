import dataclasses as dc

import numpy as np
import pytest

from drake_dcm.cop_reference import build_cop_reference
from drake_dcm.dcm_reverse import reverse_dcm_operators, reverse_dcm_trajectory
from drake_dcm.footsteps import WalkConfig, generate_walk
from drake_dcm.omega import ComHeightPlan, plan_omega


def test_constant_omega_constant_vrp_matches_exponential():
    b, dt, T = 3.2566, 1e-3, 3.0
    n = round(T / dt)
    t = np.arange(n + 1) * dt
    y, xi_f = 0.1, 0.3
    xi = reverse_dcm_trajectory(np.full(n + 1, b), np.full(n + 1, y), xi_f, dt)
    exact = y + (xi_f - y) * np.exp(-b * (T - t))
    assert np.max(np.abs(xi - exact)) < 2e-7


def test_piecewise_constant_vrp_matches_exponential_pieces():
    """Three VRP holds; the closed form chains exponentials backwards from xi_f.

    Heun sees each jump through one sample, an O(dt) local error at each of the
    two jumps, so the global error is first order here (asserted), while it is
    second order for the C1 VRP of the plans (next test).
    """
    b, T = 3.0, 3.0
    levels, jumps = [0.0, 0.2, -0.1], [1.0, 2.0]

    def closed_form(t):
        xi, t_hi = 0.05, T  # xi_f
        out = np.empty_like(t)
        bounds = [*jumps, T]
        for piece in range(2, -1, -1):
            t_lo = 0.0 if piece == 0 else jumps[piece - 1]
            mask = (t >= t_lo) & (t <= bounds[piece])
            out[mask] = levels[piece] + (xi - levels[piece]) * np.exp(-b * (t_hi - t[mask]))
            xi = levels[piece] + (xi - levels[piece]) * np.exp(-b * (t_hi - t_lo))
            t_hi = t_lo
        return out

    errs = []
    for dt in (2e-3, 1e-3, 5e-4):
        n = round(T / dt)
        t = np.arange(n + 1) * dt
        y = np.select([t < jumps[0], t < jumps[1]], levels[:2], levels[2])
        xi = reverse_dcm_trajectory(np.full(n + 1, b), y, 0.05, dt)
        errs.append(np.max(np.abs(xi - closed_form(t))))
    assert errs[-1] < 1e-3
    assert np.all(np.diff(np.log2(errs)) < -0.9), errs


def _smooth_problem():
    plan = generate_walk(WalkConfig(num_steps=4, step_length=0.25))
    plan = plan.with_steps([dc.replace(s, z=z) for s, z in
                            zip(plan.steps, [0.15, 0.15, 0.0, -0.1], strict=True)])
    cop = build_cop_reference(plan)
    omega = plan_omega(ComHeightPlan(cop, 0.925), dt=1e-3)
    return cop, omega


def test_time_varying_omega_is_second_order():
    cop, omega = _smooth_problem()
    T = cop.duration

    def heun(dt):
        n = round(T / dt)
        t = np.arange(n + 1) * dt
        y = cop.sample(t)[:, :2]
        return t, reverse_dcm_trajectory(omega.sample(t).b, y, y[-1], dt)

    t_fine, xi_fine = heun(T / 2**15)
    errs = []
    for k in (7, 8, 9, 10):
        t, xi = heun(T / 2**k)
        idx = np.searchsorted(t_fine, t - 1e-12)
        errs.append(np.max(np.abs(xi - xi_fine[idx])))
    assert np.ptp(omega.sample(t_fine).b) > 0.3  # omega really varies
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 3.6) & (ratios < 4.4)), (errs, ratios)


def test_operators_equal_direct_sweep():
    rng = np.random.default_rng(3)
    n, dt = 40, 0.05
    b = 3.0 + 0.5 * rng.random(n + 1)
    y = rng.standard_normal(n + 1)
    Phi0, Phiu = reverse_dcm_operators(b, dt)
    assert Phi0.shape == (n + 1,) and Phiu.shape == (n + 1, n + 1)
    direct = reverse_dcm_trajectory(b, y, 0.7, dt)
    assert np.max(np.abs(Phi0 * 0.7 + Phiu @ y - direct)) < 1e-13
    assert Phi0[-1] == 1.0 and not Phiu[-1].any()


def test_final_value_is_held():
    xi = reverse_dcm_trajectory(np.full(11, 3.0), np.full(11, 0.4), 0.4, 0.1)
    assert xi == pytest.approx(np.full(11, 0.4), abs=1e-15)
