"""The entries of the DCM-MPC's "mpc_stats" vector and the codes of its status entry."""

from pydrake.common.containers import namedview

#: codes of the "mpc_stats" status entry
STATUS_CODES = {"none": -1, "optimal": 0, "infeasible": 1, "time_limit": 2, "error": 3}
#: the entries of "mpc_stats", in order
STATS = ("updates", "failures", "solve_ms", "status", "objective", "gap", "nodes")
#: "mpc_stats" by name: `MpcStats(vector)`, or `MpcStats(log.T)` for a log, one row per entry
MpcStats = namedview("MpcStats", STATS)
