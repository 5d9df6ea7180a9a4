"""Single-threaded BLAS for the small dense linear algebra of the MPC and WBC.

Multithreaded OpenBLAS made the MPC condensation (a QR of a ~300 x 100 matrix)
5-100x slower on the 2-core machines we target, worst when another process
loads the cores. The environment variables reach the BLAS libraries loaded
later (scipy's); `threadpoolctl` limits those already loaded (numpy's).
"""

from __future__ import annotations

import os

from threadpoolctl import threadpool_limits

_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def limit_blas_threads(count: int = 1) -> None:
    """Ask every BLAS library, loaded now or later, for `count` threads."""
    for var in _VARS:
        os.environ.setdefault(var, str(count))
    threadpool_limits(limits=count, user_api="blas")
