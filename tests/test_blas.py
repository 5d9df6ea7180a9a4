"""drake_dcm runs BLAS single-threaded, numpy's and scipy's alike."""

from __future__ import annotations

import subprocess
import sys

from drake_dcm.robot.config import REPO_ROOT

SCRIPT = """
import os
for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.pop(var, None)
import numpy
import drake_dcm
import scipy.linalg
from threadpoolctl import threadpool_info
blas = [i for i in threadpool_info() if i["user_api"] == "blas"]
assert blas, "no BLAS library found"
print(sorted({i["num_threads"] for i in blas}))
"""


def test_blas_single_threaded_after_numpy_and_before_scipy():
    """numpy imported before drake_dcm (threadpoolctl limits it) and scipy after (the
    environment variables reach it): both run one thread."""
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=REPO_ROOT, capture_output=True,
                         text=True, check=True).stdout
    assert out.strip() == "[1]"
