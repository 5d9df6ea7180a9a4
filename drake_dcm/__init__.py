"""drake_dcm: time-varying DCM model predictive control with footstep adjustment.

The pure math lives in plain modules (`footsteps`, `omega`, `cop_reference`,
`dcm_reverse`, `dcm_forward`, `reachability`, `reference`, `mpc`); Drake
LeafSystems that adapt them to the systems framework live in `drake_dcm.systems`.
"""

import os

# The MPC and WBC run small dense linear algebra every update. Multithreaded
# OpenBLAS made it 5-12x slower on the 2-core machines we target (measured on
# the MPC condensation), so BLAS runs single-threaded unless the user says
# otherwise. This takes effect when drake_dcm is imported before numpy.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

__version__ = "0.1.0"
