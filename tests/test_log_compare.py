"""`drake-dcm compare`: bit-for-bit comparison of two runs' logs, wall clock left out."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from drake_dcm.cli import main
from drake_dcm.log_compare import WALL_CLOCK_COLUMNS, compare_logs, load_log
from drake_dcm.mpc.stats import STATS
from drake_dcm.robot.config import REPO_ROOT
from drake_dcm.runner import run_scenario
from drake_dcm.scenario import load_simulation_scenario


def _log(seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"t": np.arange(5) * 0.01, "com": rng.normal(size=(5, 3)),
            "wbc_tick_s": rng.uniform(size=5), "mpc_solve_ms": rng.uniform(size=2),
            "mpc_stats": rng.normal(size=(2, len(STATS))),
            "planned_sides": np.array(["left", "right"]), "touchdown_step": np.arange(2)}


def _copy(log: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {name: a.copy() for name, a in log.items()}


def test_equal_logs_are_identical_and_the_wall_clock_is_left_out():
    a = _log()
    b = _copy(a)
    b["wbc_tick_s"] += 1.0
    b["mpc_solve_ms"] *= 3.0
    b["mpc_stats"][:, WALL_CLOCK_COLUMNS["mpc_stats"]] += 5.0
    result = compare_logs(a, b)
    assert result.identical
    assert set(result.compared) == set(a) - {"wbc_tick_s", "mpc_solve_ms"}
    assert "mpc_stats[:, 2]" in result.skipped and STATS[2] == "solve_ms"


def test_the_last_bit_of_one_entry_is_found():
    a = _log()
    b = _copy(a)
    b["com"][3, 1] = np.nextafter(b["com"][3, 1], np.inf)
    b["mpc_stats"][1, 0] += 1.0  # a column that is not the wall clock
    (com, stats) = compare_logs(a, b).differences
    assert (com.name, com.first_index) == ("com", 3 * 3 + 1)
    assert 0.0 < com.max_abs_difference <= 2 * np.spacing(abs(a["com"][3, 1]))
    assert (stats.name, stats.first_index, stats.max_abs_difference) == ("mpc_stats", len(STATS),
                                                                         1.0)


def test_signed_zeros_and_nans_are_compared_by_their_bits():
    a = {"x": np.array([0.0, np.nan, 1.0])}
    assert compare_logs(a, {"x": np.array([0.0, np.nan, 1.0])}).identical
    (zero,) = compare_logs(a, {"x": np.array([-0.0, np.nan, 1.0])}).differences
    assert (zero.first_index, zero.max_abs_difference) == (0, 0.0)
    (nan,) = compare_logs(a, {"x": np.array([0.0, 2.0, 1.0])}).differences
    assert (nan.first_index, nan.max_abs_difference) == (1, np.inf)


def test_shape_dtype_strings_and_missing_arrays_are_reported():
    a = _log()
    b = _copy(a)
    b["t"] = b["t"][:4]
    b["touchdown_step"] = b["touchdown_step"].astype(float)
    b["planned_sides"] = np.array(["left", "left "])
    del b["com"]
    b["extra"] = np.zeros(1)
    reasons = {d.name: d.reason for d in compare_logs(a, b).differences}
    assert reasons == {"t": "shape (5,) against (4,)",
                       "touchdown_step": "dtype int64 against float64",
                       "planned_sides": "values differ",
                       "com": "only in the first log", "extra": "only in the second log"}


@settings(max_examples=50, deadline=None)
@given(arrays(np.float64, st.integers(1, 40), elements=st.floats(-1e6, 1e6)),
       st.data())
def test_any_one_changed_entry_is_found_at_its_index(values, data):
    i = data.draw(st.integers(0, len(values) - 1))
    changed = values.copy()
    changed[i] = np.nextafter(changed[i], np.inf)
    (diff,) = compare_logs({"v": values}, {"v": changed}).differences
    assert diff.first_index == i
    assert compare_logs({"v": values}, {"v": values.copy()}).identical


def test_the_command_exits_0_when_identical_and_1_when_not(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    log = _log()
    np.savez(a / "log.npz", **log)
    np.savez(b / "log.npz", **{**log, "wbc_tick_s": log["wbc_tick_s"] + 1.0})
    assert main(["compare", str(a), str(b / "log.npz")]) == 0
    assert '"identical": true' in capsys.readouterr().out
    np.savez(b / "log.npz", **{**log, "com": log["com"] + 1e-12})
    assert main(["compare", str(a), str(b)]) == 1
    assert '"name": "com"' in capsys.readouterr().out
    assert set(load_log(a)) == set(log)


def test_a_missing_or_unreadable_run_is_a_one_line_error_naming_it(tmp_path, capsys):
    assert main(["compare", str(tmp_path / "nowhere"), str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nowhere: no log.npz there" in err
    (tmp_path / "log.npz").write_text("not a zip")
    assert main(["compare", str(tmp_path), str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "log.npz: not a readable log.npz" in err


def test_two_runs_of_a_scenario_compare_identical(tmp_path):
    """The same scenario gives the same logs (a short closed-loop walk, twice)."""
    for out in ("a", "b"):
        scenario = load_simulation_scenario(REPO_ROOT / "diagrams" / "walk_fixed.yaml")
        scenario.run.duration = 1.5
        scenario.run.figures = False
        run_scenario(scenario, tmp_path / out, progress=False)
    result = compare_logs(load_log(tmp_path / "a"), load_log(tmp_path / "b"))
    assert result.identical and len(result.compared) > 30
