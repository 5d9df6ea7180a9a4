"""drake_dcm: time-varying DCM model predictive control with footstep adjustment.

The pure math lives in plain modules (`footsteps`, `omega`, `cop_reference`,
`dcm_reverse`, `dcm_forward`, `reachability`, `reference`, `mpc`); Drake
LeafSystems that adapt them to the systems framework live in `drake_dcm.systems`.
"""

import os

from drake_dcm.blas import limit_blas_threads

limit_blas_threads(int(os.environ.get("DRAKE_DCM_BLAS_THREADS", "1")))

__version__ = "0.1.0"
