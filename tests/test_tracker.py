"""PI DCM tracker (note section 10) on a pure-math linear inverted pendulum."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from drake_dcm.footsteps import WalkConfig, generate_walk
from drake_dcm.reference import DcmReference, plan_reference
from drake_dcm.tracker import TrackerConfig, integrate_error, track
from drake_dcm.validation import ConfigError

G = 9.81
MASS = 77.5


def _simulate_lip(config: TrackerConfig, e0: np.ndarray, T: float = 3.0, dt: float = 1e-4):
    """LIP xddot = ldot_d / m, with ldot_d from the tracker around a DCM at rest.

    Returns times and the DCM error.
    """
    z0 = 0.925
    omega = math.sqrt(G / z0)
    xi_d = np.array([0.0, 0.0, z0])
    x = xi_d + e0  # CoM displaced, at rest: DCM error e0
    xd = np.zeros(3)
    integral = np.zeros(3)
    ts, es = [], []
    for k in range(int(T / dt)):
        xi = x + xd / omega
        out = track(config, MASS, x, xi, xi_d, np.zeros(3), omega, 0.0, integral)
        ts.append(k * dt)
        es.append(out.error)
        # Semi-implicit Euler on the CoM; the momentum rate includes gravity (ldot = m xddot).
        xdd = out.ldot_d / MASS
        xd = xd + dt * xdd
        x = x + dt * xd
        integral = integrate_error(config, integral, out.error, dt)
    return np.array(ts), np.array(es)


def test_error_decays_at_designed_rate_p_only():
    config = TrackerConfig(kp=3.0, ki=0.0, integral_limit=1.0)
    e0 = np.array([0.03, -0.02, 0.0])
    t, e = _simulate_lip(config, e0)
    # edot = -kp e: e(t) = e0 exp(-kp t)
    expected = e0[None] * np.exp(-config.kp * t)[:, None]
    np.testing.assert_allclose(e, expected, atol=2e-4)


def test_error_decays_at_designed_rate_pi():
    config = TrackerConfig(kp=4.0, ki=3.0, integral_limit=1.0)
    e0 = np.array([0.02, 0.01, 0.005])
    t, e = _simulate_lip(config, e0)
    # edot = -kp e - ki int(e): roots of s^2 + kp s + ki = 0 (here -1 and -3),
    # with e(0) = e0, edot(0) = -kp e0.
    r1, r2 = -1.0, -3.0
    a = (-config.kp - r2) / (r1 - r2)
    expected = e0[None] * (a * np.exp(r1 * t) + (1 - a) * np.exp(r2 * t))[:, None]
    np.testing.assert_allclose(e, expected, atol=3e-4)


def test_zero_error_gives_reference_vrp_and_gravity_balance():
    omega = math.sqrt(G / 0.925)
    xi = np.array([0.1, -0.05, 0.925])
    out = track(TrackerConfig(), MASS, xi, xi, xi, np.zeros(3), omega, 0.0, np.zeros(3))
    np.testing.assert_allclose(out.vrp_cmd, xi)
    np.testing.assert_allclose(out.ldot_d, 0.0, atol=1e-12)


def test_integral_is_clamped():
    config = TrackerConfig(integral_limit=0.01)
    out = integrate_error(config, np.array([0.009, 0.0, -0.009]), np.array([1.0, 0.1, -1.0]), 0.01)
    np.testing.assert_allclose(out, [0.01, 0.001, -0.01])


def test_reference_table_matches_reference():
    plan = generate_walk(WalkConfig(num_steps=2))
    ref = plan_reference(plan).dcm
    dt = 1e-3
    for t in (0.0, 0.5, 1.234, 2.6, round(ref.t[-1] / dt) * dt, ref.t[-1] + 1.0):
        table, k = ref.table(dt, t)
        exact = ref.sample(table.t0 + k * dt)  # the grid time (at most 1e-9 s from t)
        np.testing.assert_allclose(table.dcm[k], exact.dcm, atol=1e-12)
        np.testing.assert_allclose(table.dcm_dot[k], exact.dcm_dot, atol=1e-12)
        np.testing.assert_allclose(table.vrp[k], exact.vrp, atol=1e-12)
        assert table.omega[k] == pytest.approx(exact.omega)
        assert table.omega_dot[k] == pytest.approx(exact.omega_dot)
    # One table per reference object and dt while t stays on it, shared by its readers (and
    # by Drake's copies of the reference).
    table, k = ref.table(dt, 0.5)
    assert ref.table(dt, 0.55) == (table, k + 50)
    assert copy.deepcopy(ref).table(dt, 0.5)[0] is table
    assert table.index(0.5 + DcmReference.TABLE_SPAN + 0.01) is None  # past it
    assert table.index(0.5005) is None  # off the grid
    assert ref.table(2e-3, 0.5)[0].dt == pytest.approx(2e-3)


def test_sample_many_matches_sample():
    ref = plan_reference(generate_walk(WalkConfig(num_steps=2))).dcm
    t = np.array([-0.5, 0.0, 0.3, 1.2345, 2.6, ref.t[-1], ref.t[-1] + 1.0])
    many = ref.sample_many(t)
    for k, tk in enumerate(t):
        one = ref.sample(tk)
        for field in ("dcm", "dcm_dot", "vrp", "omega", "omega_dot"):
            np.testing.assert_array_equal(getattr(many, field)[k], getattr(one, field))


@given(st.sampled_from(["kp", "ki", "integral_limit"]), st.floats(allow_nan=True))
def test_config_validation(field, value):
    config = TrackerConfig(**{field: value})
    bounds = {"kp": (0.0, 100.0, True), "ki": (0.0, 1000.0, False),
              "integral_limit": (0.0, 10.0, False)}
    lo, hi, lo_open = bounds[field]
    ok = math.isfinite(value) and (value > lo if lo_open else value >= lo) and value <= hi
    if ok:
        config.validate()
    else:
        with pytest.raises(ConfigError, match=field):
            config.validate()
