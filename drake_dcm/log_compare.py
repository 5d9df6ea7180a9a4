"""`drake-dcm compare`: whether two runs logged the same thing, array by array, to the bit.

The same scenario gives the same logs; a change that keeps the arithmetic
keeps them too. The wall-clock measurements (the WBC tick, the MPC's solve
time, also a column of "mpc_stats") differ between any two runs and are left
out: set to zero in both before comparing.
"""

from __future__ import annotations

import dataclasses as dc
import zipfile
from pathlib import Path

import numpy as np

from drake_dcm.mpc.stats import STATS
from drake_dcm.validation import ConfigError

#: log arrays that hold wall-clock time (s or ms), left out of the comparison
WALL_CLOCK = ("wbc_tick_s", "mpc_solve_ms")
#: columns of 2-D log arrays that hold wall-clock time
WALL_CLOCK_COLUMNS = {"mpc_stats": STATS.index("solve_ms")}


@dc.dataclass
class ArrayDifference:
    """One array that differs: why, and for numbers where (first differing flat index) and
    by how much (largest absolute difference; inf where one side is NaN or inf)."""

    name: str
    reason: str
    first_index: int | None = None
    max_abs_difference: float | None = None


@dc.dataclass
class LogComparison:
    """The outcome: the arrays compared, those left out and those that differ."""

    compared: list[str]
    skipped: list[str]
    differences: list[ArrayDifference]

    @property
    def identical(self) -> bool:
        return not self.differences


def load_log(run: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a run's `log.npz`; `run` is its directory or the file itself."""
    path = Path(run)
    if path.is_dir():
        path = path / "log.npz"
    if not path.is_file():
        raise ConfigError(f"{run}: no log.npz there (the output directory of "
                          "`drake-dcm simulate`, or its log.npz)")
    try:
        with np.load(path, allow_pickle=False) as data:
            return {name: data[name] for name in data.files}
    except (ValueError, zipfile.BadZipFile, EOFError) as err:
        raise ConfigError(f"{path}: not a readable log.npz ({err})") from None


def _without_wall_clock(name: str, a: np.ndarray) -> np.ndarray:
    column = WALL_CLOCK_COLUMNS.get(name)
    if column is None or a.ndim != 2 or a.shape[1] <= column:
        return a
    a = a.copy()
    a[:, column] = 0.0
    return a


def _difference(name: str, a: np.ndarray, b: np.ndarray) -> ArrayDifference | None:
    """How `a` and `b` differ, or None if they are the same bytes of the same dtype and shape
    (NaN equal to NaN with the same bits)."""
    if a.dtype != b.dtype:
        return ArrayDifference(name, f"dtype {a.dtype} against {b.dtype}")
    if a.shape != b.shape:
        return ArrayDifference(name, f"shape {a.shape} against {b.shape}")
    x, y = np.ascontiguousarray(a).ravel(), np.ascontiguousarray(b).ravel()
    if x.tobytes() == y.tobytes():
        return None
    if a.dtype.kind == "f":  # bitwise: -0.0 is not 0.0, NaNs of other payloads differ
        unsigned = np.dtype(f"u{a.dtype.itemsize}")
        differ = x.view(unsigned) != y.view(unsigned)
    else:
        differ = x != y
    first = int(np.flatnonzero(differ)[0])
    if a.dtype.kind not in "fiub":
        return ArrayDifference(name, "values differ", first)
    with np.errstate(invalid="ignore", over="ignore"):
        gap = np.abs(x[differ].astype(float) - y[differ].astype(float))
    gap[~np.isfinite(gap)] = np.inf
    return ArrayDifference(name, "values differ", first, float(gap.max()))


def compare_logs(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> LogComparison:
    """Compare two logs array by array (`load_log`), bit for bit, without the wall clock."""
    compared, skipped, differences = [], [], []
    for name in sorted(set(a) | set(b)):
        if name in WALL_CLOCK:
            skipped.append(name)
            continue
        if name not in a or name not in b:
            differences.append(ArrayDifference(
                name, "only in the first log" if name in a else "only in the second log"))
            continue
        compared.append(name)
        diff = _difference(name, _without_wall_clock(name, a[name]),
                           _without_wall_clock(name, b[name]))
        if diff is not None:
            differences.append(diff)
    skipped += [f"{name}[:, {column}]" for name, column in WALL_CLOCK_COLUMNS.items()
                if name in compared]
    return LogComparison(compared, skipped, differences)


def comparison_report(result: LogComparison) -> dict:
    """The comparison as a JSON-ready dict."""
    return {"identical": result.identical, "compared": len(result.compared),
            "skipped": result.skipped,
            "differences": [dc.asdict(d) for d in result.differences]}
