"""Shared fixtures and hypothesis settings."""

import importlib.util
import os
import sys

import pytest
from hypothesis import settings

import drake_dcm  # noqa: F401  (sets single-threaded BLAS before numpy loads)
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
