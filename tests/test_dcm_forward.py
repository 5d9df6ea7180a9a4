import numpy as np
import pytest

from drake_dcm.dcm_forward import forward_dcm_operators
from drake_dcm.validation import ConfigError


def test_operators_match_step_by_step_simulation():
    rng = np.random.default_rng(7)
    for n in (1, 5, 60):
        dt = 0.05
        b = 2.5 + rng.random(n)
        op = forward_dcm_operators(b, dt)
        x0, u = rng.standard_normal(2), rng.standard_normal(n)
        state, states = x0.copy(), []
        for k in range(n):
            state = np.array([state[0] + dt * state[1] + 0.5 * dt**2 * u[k], state[1] + dt * u[k]])
            states.append(state)
        states = np.array(states)
        vrp = states[:, 0] - states[:, 1] / b
        v_xi = op.Phi0_xi @ x0 + op.Phiu_xi @ u  # eq. 8, interleaved
        assert np.max(np.abs(v_xi[0::2] - states[:, 0])) < 1e-12
        assert np.max(np.abs(v_xi[1::2] - states[:, 1])) < 1e-12
        assert np.max(np.abs(op.Y0 @ x0 + op.Yu @ u - vrp)) < 1e-12  # eq. 9
        assert op.Phi0_xi.shape == (2 * n, 2) and op.Yu.shape == (n, n)


def test_bad_b_is_rejected():
    with pytest.raises(ConfigError, match="b must be"):
        forward_dcm_operators(np.array([3.0, np.nan]), 0.05)
    with pytest.raises(ConfigError, match=r"dt = -0.05 s: must be in \(0, inf\)"):
        forward_dcm_operators(np.array([3.0]), -0.05)
