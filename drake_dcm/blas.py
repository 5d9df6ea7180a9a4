"""Single-threaded BLAS for the small dense linear algebra of the MPC and WBC.

Multithreaded OpenBLAS made the MPC condensation (a QR of a ~300 x 100 matrix)
5-100x slower on the 2-core machines we target, worst when another process
loads the cores. Before numpy loads, the environment variables suffice; if it
is already loaded, we call the thread setter of numpy's bundled OpenBLAS.
"""

from __future__ import annotations

import ctypes
import glob
import os
import sys

_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
_SETTERS = ("scipy_openblas_set_num_threads64_", "openblas_set_num_threads")


def limit_blas_threads(count: int = 1) -> bool:
    """Ask BLAS for `count` threads; True if a loaded OpenBLAS was reached (or none is loaded)."""
    for var in _VARS:
        os.environ.setdefault(var, str(count))
    if "numpy" not in sys.modules:
        return True
    numpy_dir = os.path.dirname(sys.modules["numpy"].__file__)
    for path in glob.glob(os.path.join(numpy_dir, os.pardir, "numpy.libs", "*openblas*")):
        lib = ctypes.CDLL(path)
        for name in _SETTERS:
            setter = getattr(lib, name, None)
            if setter is not None:
                setter(ctypes.c_int(count))
                return True
    return False
