"""Shared fixtures and hypothesis settings."""

import importlib.util
import os
import sys

import pytest
from hypothesis import settings

import drake_dcm  # noqa: F401  (sets single-threaded BLAS before numpy loads)
from drake_dcm.cop_reference import build_cop_reference
from drake_dcm.footsteps import WalkConfig, generate_walk
from drake_dcm.mpc.timing import OmegaForTiming
from drake_dcm.omega import ComHeightPlan, plan_omega
from drake_dcm.reference import plan_reference
from drake_dcm.robot.config import REPO_ROOT

settings.register_profile("ci", max_examples=60, deadline=None, derandomize=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session")
def generator():
    """The model generator script, models/generate_humanoid.py, as a module."""
    spec = importlib.util.spec_from_file_location(
        "generate_humanoid", REPO_ROOT / "models" / "generate_humanoid.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses need the module registered
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def fig9_gait():
    """The fig9 gait (six 1.5 s steps, 0.45 s double support, 0.2 m), its reference, and
    omega(t) of a retimed plan (`OmegaForTiming` over the reverse-time omega planner)."""
    plan = generate_walk(WalkConfig(num_steps=6, step_length=0.2, step_duration=1.5,
                                    double_support_duration=0.45))
    ref = plan_reference(plan)
    omega_of = OmegaForTiming(lambda p: plan_omega(ComHeightPlan(build_cop_reference(p), 0.925)))
    return plan, ref, omega_of
