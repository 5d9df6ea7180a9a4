"""The whole-body controller's "solver_stats" vector, by name (Drake's `namedview`).

`WbcStats(vector)` views a vector (or a log, one row per entry) without copying:
`failures` (QP solves that failed so far), `iterations` (DAQP iterations of the
last tick) and `tick_s` (wall time of the last tick: kinematics, QP assembly and
solve, s; the only entry that differs between runs).
"""

from pydrake.common.containers import namedview

WbcStats = namedview("WbcStats", ["failures", "iterations", "tick_s"])
