import numpy as np
import pytest

from drake_dcm.omega import GRAVITY, OmegaSample, OmegaTrajectory
from drake_dcm.systems.dcm_rate import DcmRateFromCop, dcm_rate_from_cop


def test_dcm_rate_is_the_lip_divergence():
    omega = np.sqrt(GRAVITY / 0.925)
    cop = np.array([0.1, -0.1, 0.0])
    dcm = np.array([0.13, -0.05, 0.925])  # at the VRP height: no vertical rate
    rate = dcm_rate_from_cop(dcm, cop, OmegaSample(np.float64(omega), np.float64(0.0)))
    assert rate == pytest.approx(omega * np.array([0.03, 0.05, 0.0]), abs=1e-12)


def test_dcm_rate_with_time_varying_omega_matches_eq3():
    omega, omega_dot = 3.4, 0.8
    b = omega - omega_dot / omega
    cop = np.array([0.0, 0.0, 0.15])
    dcm = np.array([0.05, 0.0, 1.2])
    vrp_z = 0.15 + GRAVITY / (omega**2 - omega_dot)
    assert dcm_rate_from_cop(dcm, cop, OmegaSample(np.float64(omega), np.float64(omega_dot))) \
        == pytest.approx(b * np.array([0.05, 0.0, 1.2 - vrp_z]), abs=1e-12)


def test_system_matches_the_function():
    system = DcmRateFromCop()
    context = system.CreateDefaultContext()
    omega = OmegaTrajectory.constant(3.2, 2.0)
    system.GetInputPort("dcm").FixValue(context, [0.2, 0.1, 0.95])
    system.GetInputPort("cop").FixValue(context, [0.15, 0.05, 0.0])
    system.GetInputPort("omega").FixValue(context, omega)
    expected = dcm_rate_from_cop(np.array([0.2, 0.1, 0.95]), np.array([0.15, 0.05, 0.0]),
                                 omega.sample(0.0))
    assert system.GetOutputPort("dcm_rate").Eval(context) == pytest.approx(expected, abs=1e-12)
