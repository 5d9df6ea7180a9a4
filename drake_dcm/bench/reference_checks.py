"""Which reference solvers (`drake_dcm.mpc.reference_solvers`) this machine can check the
MPC's global solver against: the installed packages and, for Gurobi, a licence."""

from __future__ import annotations

import importlib

from drake_dcm.mpc.reference_solvers import gurobi_environment


def available_reference_solvers() -> list[str]:
    """Names (``"scip"``, ``"gurobi"``) of the reference solvers usable here.

    SCIP counts when `pyscipopt` imports; Gurobi when `gurobipy` imports and a
    licence (possibly size-limited) can be obtained.
    """
    names = []
    try:
        importlib.import_module("pyscipopt")
        names.append("scip")
    except ImportError:
        pass
    try:
        gp = importlib.import_module("gurobipy")
    except ImportError:
        return names
    try:
        gurobi_environment()
        names.append("gurobi")
    except gp.GurobiError:
        pass
    return names
