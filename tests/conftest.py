"""Shared fixtures and hypothesis settings."""

import os

from hypothesis import settings

import drake_dcm  # noqa: F401  (sets single-threaded BLAS before numpy loads)

settings.register_profile("ci", max_examples=60, deadline=None, derandomize=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
