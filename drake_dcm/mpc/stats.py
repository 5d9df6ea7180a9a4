"""The DCM-MPC's solve statuses, the entries of its "mpc_stats" vector and the codes of its
status entry."""

from pydrake.common.containers import namedview

from drake_dcm.validation import Choice


class MpcStatus(Choice):
    """How an MPC solve ended: within the gap, proven infeasible, at its time limit, failed,
    or (`cutoff`, the exact solver) stopped once its optimum is known not to be below a
    cutoff. `none`: no update yet."""

    NONE = "none"
    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    TIME_LIMIT = "time_limit"
    ERROR = "error"
    CUTOFF = "cutoff"


#: codes of the "mpc_stats" status entry (any other status counts as an error)
STATUS_CODES = {MpcStatus.NONE: -1, MpcStatus.OPTIMAL: 0, MpcStatus.INFEASIBLE: 1,
                MpcStatus.TIME_LIMIT: 2, MpcStatus.ERROR: 3}
#: the entries of "mpc_stats", in order
STATS = ("updates", "failures", "solve_ms", "status", "objective", "gap", "nodes")
#: "mpc_stats" by name: `MpcStats(vector)`, or `MpcStats(log.T)` for a log, one row per entry
MpcStats = namedview("MpcStats", STATS)
