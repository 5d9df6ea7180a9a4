"""`drake-dcm envelope` and its engine: bisection, options, cases, resume, errors, and a tiny
envelope on a 2-worker local Dask cluster checked against direct runs."""

import csv
import json
import math
import os
import sys

import cloudpickle
import dask
import distributed  # noqa: F401  (its config defaults exist before the dask.config.set below)
import numpy as np
import pytest
import yaml

from drake_dcm.cli import main
from drake_dcm.engine import Engine, Run
from drake_dcm.envelope import (
    Case,
    EnvelopeOptions,
    bisect_limit,
    case_scenario,
    format_envelope,
    max_runs,
    run_envelope,
)
from drake_dcm.robot.config import REPO_ROOT
from drake_dcm.runner import run_scenario
from drake_dcm.scenario import load_simulation_scenario
from drake_dcm.validation import ConfigError

FIG9 = str(REPO_ROOT / "diagrams" / "fig9_lateral_push.yaml")
WALK_FIXED = str(REPO_ROOT / "diagrams" / "walk_fixed.yaml")


def drive(search, fell):
    """Run a bisection generator against the outcome function `fell(force)`."""
    forces = [next(search)]
    try:
        while True:
            forces.append(search.send(fell(forces[-1])))
    except StopIteration as stop:
        return stop.value, forces


@pytest.mark.parametrize("max_force, resolution", [(600.0, 25.0), (610.0, 25.0), (100.0, 100.0),
                                                   (400.0, 30.0)])
def test_bisection_brackets_the_threshold(max_force, resolution):
    n = math.ceil(max_force / resolution)
    grid = np.arange(n + 1) * max_force / n
    for threshold in np.linspace(0.0, max_force * 1.2, 37):
        limit, forces = drive(bisect_limit(max_force, resolution), lambda f, t=threshold: f > t)
        assert len(forces) <= max_runs(max_force, resolution)
        assert len(set(forces)) == len(forces)
        if threshold >= max_force:
            assert (limit.survived, limit.first_fall) == (max_force, None)
            assert forces == [max_force]
            continue
        assert limit.survived == grid[grid <= threshold].max()
        assert limit.first_fall == grid[grid > threshold].min()
        assert limit.first_fall - limit.survived <= resolution + 1e-9


@pytest.mark.parametrize("opts, match", [
    (dict(directions=0), "--directions = 0: must be an integer in \\[1, 360\\]"),
    (dict(directions=2.5), "--directions"),
    (dict(max_force=-5.0), "--max-force = -5.0 N: must be in \\(0, 10000\\]"),
    (dict(resolution=0.0), "--resolution = 0.0 N: must be in \\(0, 600\\]"),
    (dict(resolution=700.0), "--resolution = 700.0 N: must be in \\(0, 600\\]"),
    (dict(controllers=["mpc", "pid"]), "--controllers = 'pid': must be one of"),
    (dict(controllers=["mpc", "mpc"]), "each at most once"),
    (dict(phases=["1.5"]), "--phases = 1.5: must be in \\[0, 1\\]"),
    (dict(phases=["mid"]), "--phases = 'mid': must be a number in \\[0, 1\\]"),
])
def test_options_are_validated(opts, match):
    with pytest.raises(ConfigError, match=match):
        EnvelopeOptions(**opts).validate()


def test_cli_errors_exit_2(tmp_path, capsys):
    assert main(["envelope", FIG9, "--out", str(tmp_path), "--resolution", "-1"]) == 2
    assert "--resolution = -1.0 N" in capsys.readouterr().err
    assert main(["envelope", FIG9, "--out", str(tmp_path), "--scheduler", "localhost"]) == 2
    assert "--scheduler = 'localhost': must be an address like tcp://HOST:PORT" in \
        capsys.readouterr().err
    # a scenario without a push, and controllers a fixed-footstep scenario cannot run
    assert main(["envelope", WALK_FIXED, "--out", str(tmp_path)]) == 2
    assert "envelope needs a scenario with a push" in capsys.readouterr().err
    fixed_push = tmp_path / "fixed_push.yaml"
    fixed_push.write_text(open(FIG9).read().replace("enabled: true", "enabled: false"))
    assert main(["envelope", str(fixed_push), "--out", str(tmp_path),
                 "--controllers", "replan", "fixed"]) == 2
    assert "--controllers replan: " in capsys.readouterr().err
    timed = tmp_path / "timed.yaml"
    timed.write_text(open(FIG9).read().replace("step: 3", "start_time: 4.0")
                     .replace("phase: 0.5", ""))
    assert main(["envelope", str(timed), "--out", str(tmp_path), "--phases", "0.5"]) == 2
    assert "--phases: " in capsys.readouterr().err
    assert not (tmp_path / "envelope.json").exists()


def test_case_scenarios():
    base = load_simulation_scenario(FIG9)
    plan = base.plan.build()
    s = case_scenario(base, Case(90.0, 0.25, "replan"), 300.0)
    assert s.push.force == [0.0, 300.0, 0.0] and s.push.duration == base.push.duration
    assert (s.push.step, s.push.phase, s.mpc.enabled, s.mpc.num_steps) == (3, 0.25, True, 0)
    assert not s.run.figures and base.run.figures and base.push.force == [0.0, 200.0, 0.0]
    s = case_scenario(base, Case(225.0, "ds", "fixed"), 100.0)
    np.testing.assert_allclose(s.push.force, [-100 / math.sqrt(2), -100 / math.sqrt(2), 0.0])
    assert s.push.step is None and not s.mpc.enabled
    assert plan.touchdown_time(2) < s.push.start_time < plan.end_of_double_support(2)
    assert s.push.start_time == pytest.approx(plan.touchdown_time(2) + 0.45 / 2)
    s = case_scenario(base, Case(0.0, None, "mpc"), 50.0)
    assert s.mpc == base.mpc and s.push.phase == base.push.phase
    # the run's YAML text loads back to the same scenario, and its key is the text's
    run = Run.of(s)
    run.check()
    assert Run.of(case_scenario(base, Case(0.0, None, "mpc"), 50.0)).key == run.key
    assert Run.of(case_scenario(base, Case(0.0, None, "mpc"), 50.5)).key != run.key


# -- the pipeline with a fake closed loop (no simulation) ------------------------------------

#: N: the fake robot's limit per controller, at direction 0 deg (half of it at 180 deg).
FAKE_LIMITS = {"mpc": 330.0, "replan": 240.0, "fixed": 190.0}


def fake_job(text: str, out_dir: str) -> dict:
    """A stand-in for run_job: falls above a limit that depends on controller and direction;
    raises at 300 N pushed towards +y (the mpc controller only)."""
    s = yaml.safe_load(text)
    fx, fy, _ = s["push"]["force"]
    force = math.hypot(fx, fy)
    controller = ("fixed" if not s["mpc"]["enabled"] else
                  "replan" if s["mpc"]["num_steps"] == 0 else "mpc")
    limit = FAKE_LIMITS[controller] * (0.5 if fx < -1e-9 else 1.0)
    if controller == "mpc" and fy > 1e-9 and abs(force - 300.0) < 1e-9:
        raise RuntimeError("solver exploded")
    fell = force > limit
    summary = {"fell": fell, "fall_reason": "fake" if fell else "", "steps_taken": 6 - 3 * fell,
               "mpc_enabled": s["mpc"]["enabled"]}
    if s["mpc"]["enabled"]:  # update times that grow with the force (ms)
        summary["mpc_solve_ms"] = {"median": 1.0, "p99": force / 100.0, "max": force / 10.0}
    return summary


def never_run(text: str, out_dir: str) -> dict:
    raise AssertionError("a cached run was simulated again")


@pytest.fixture(scope="module")
def inproc_scheduler():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=":0") as cluster:
        yield cluster.scheduler_address


def test_envelope_outputs_resume_and_errors(tmp_path, inproc_scheduler):
    opts = EnvelopeOptions(directions=4, controllers=["mpc", "replan", "fixed"],
                           resolution=20.0, max_force=400.0, phases=["0.5", "ds"])
    report = run_envelope(FIG9, tmp_path, opts, scheduler=inproc_scheduler, progress=False,
                          job=fake_job)
    assert len(report["cases"]) == 4 * 3 * 2 and report["phases"] == [0.5, "ds"]
    assert report["engine"]["workers"] == 2 and report["engine"]["threads_per_worker"] == 1
    errors = [c for c in report["cases"] if c["error"]]
    # the 300 N run of the mpc cases pushed to +y raises: recorded, and the others go on
    assert {(c["direction_deg"], c["controller"]) for c in errors} == {(90.0, "mpc")}
    for c in errors:
        assert "RuntimeError: solver exploded" in c["error"] and c["limit_N"] is None
        assert c["runs"][-1]["force_N"] == 300.0 and c["runs"][-1]["fell"] is None
    for c in report["cases"]:
        if c["error"]:
            continue
        limit = FAKE_LIMITS[c["controller"]] * (0.5 if c["direction_deg"] == 180.0 else 1.0)
        assert c["limit_N"] == 20.0 * (limit // 20.0) and c["first_fall_N"] == c["limit_N"] + 20
        assert c["limit_Ns"] == pytest.approx(c["limit_N"] * 0.1)
        assert all(r["summary"]["fell"] == (r["force_N"] > limit) for r in c["runs"])
        # the MPC's update times of the run at the limit (none for the fixed steps)
        assert c["mpc_solve_ms_at_limit"] == (None if c["controller"] == "fixed" else {
            "median": 1.0, "p99": c["limit_N"] / 100.0, "max": c["limit_N"] / 10.0})
    assert report["run_errors"] == 2 and report["runs_cached"] == 0
    rows = list(csv.DictReader((tmp_path / "envelope.csv").open()))
    assert len(rows) == 24
    mpc0 = next(r for r in rows if r["controller"] == "mpc" and r["direction_deg"] == "0.0"
                and r["phase"] == "0.5")
    assert (mpc0["limit_N"], mpc0["mpc_p99_ms_at_limit"], mpc0["mpc_max_ms_at_limit"]) == (
        "320.0", "3.2", "32.0")
    assert "slowest MPC update in a run at a limit: 32.0 ms (p99 3.2 ms; mpc at 0 deg" in (
        format_envelope(report))
    assert (tmp_path / "envelope.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "envelope.json").read_text())["cases"] == report["cases"]

    # a rerun simulates nothing again: every finished run comes from the cache; errors retry
    again = run_envelope(FIG9, tmp_path, opts, scheduler=inproc_scheduler, progress=False,
                         job=fake_job)
    assert again["runs_simulated"] == 0 and again["run_errors"] == 2
    assert again["runs_cached"] == report["runs_simulated"]
    strip = [{k: v for k, v in c.items() if k != "runs"} for c in report["cases"]]
    assert [{k: v for k, v in c.items() if k != "runs"} for c in again["cases"]] == strip


# -- real processes ----------------------------------------------------------------------------


def blas_threads() -> list[int]:
    """In a worker: the thread counts of the loaded OpenBLAS libraries after importing drake."""
    import threadpoolctl

    import drake_dcm.runner  # noqa: F401

    return [i["num_threads"] for i in threadpoolctl.threadpool_info()
            if i["internal_api"] == "openblas"]


def die(text: str, out_dir: str) -> dict:
    """A job whose worker process dies."""
    os._exit(3)


def test_worker_processes_single_threaded_blas_and_a_dead_worker(tmp_path):
    pytest.importorskip("threadpoolctl")
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
                Engine(tmp_path, workers=1, job=die) as engine:
            threads = engine.client.submit(blas_threads, pure=False).result()
            assert threads and set(threads) == {1}
            (outcome,) = engine.run_all([Run("name: dies\n")], progress=False)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert outcome.summary is None and "KilledWorker" in outcome.error
    assert engine.errors == 1 and (tmp_path / outcome.key / "error.txt").exists()


def test_tiny_envelope_on_a_local_cluster_matches_direct_runs(tmp_path):
    """Two directions of the fixed-footstep controller on a three-step fig9, bisection to
    200 N on 2 worker processes; each case's limit run survived and its first fall fell, and
    a direct run of a first fall agrees with the cached summary."""
    scenario = tmp_path / "fig9_short.yaml"
    scenario.write_text(open(FIG9).read().replace("num_steps: 6", "num_steps: 3"))
    opts = EnvelopeOptions(directions=2, controllers=["fixed"], resolution=200.0,
                           max_force=400.0)
    report = run_envelope(str(scenario), tmp_path / "env", opts, workers=2, progress=False)
    assert report["engine"] == {"kind": "dask.distributed LocalCluster", "workers": 2,
                                "threads_per_worker": 1}
    assert report["runs_simulated"] == sum(len(c["runs"]) for c in report["cases"]) >= 2
    for c in report["cases"]:
        assert c["error"] is None and c["complete"]
        fell = {r["force_N"]: r["fell"] for r in c["runs"]}
        assert fell[400.0] == (c["first_fall_N"] == 400.0)
        if c["limit_N"] > 0:
            assert fell[c["limit_N"]] is False
        if c["first_fall_N"] is not None:
            assert fell[c["first_fall_N"]] is True
    case = next(c for c in report["cases"] if c["first_fall_N"] is not None)
    run = next(r for r in case["runs"] if r["force_N"] == case["first_fall_N"])
    base = load_simulation_scenario(str(scenario))
    direct = run_scenario(case_scenario(base, Case(case["direction_deg"], case["phase"],
                                                   "fixed"), run["force_N"]),
                          tmp_path / "direct", progress=False)
    for key in ("fell", "fall_reason", "steps_taken"):
        assert direct[key] == run["summary"][key]


def test_push_sweep_on_the_engine(tmp_path, inproc_scheduler, capsys):
    from drake_dcm.experiments import format_sweep, push_sweep

    report = push_sweep(FIG9, [350.0, 200.0, 250.0], tmp_path, scheduler=inproc_scheduler,
                        progress=False, job=fake_job)
    assert [(r["force_N"], r["mpc"], r["fell"]) for r in report["runs"]] == [
        (200.0, True, False), (200.0, False, True), (250.0, True, False), (250.0, False, True),
        (350.0, True, True), (350.0, False, True)]
    assert report["largest_survived_mpc_N"] == 250.0 and report["largest_survived_fixed_N"] is None
    assert report["smallest_failed_fixed_survived_mpc_N"] == 200.0
    assert report["engine"]["workers"] == 2
    assert json.loads((tmp_path / "sweep.json").read_text()) == report
    assert "smallest push the fixed steps fail and the MPC survives: 200.0 N" in \
        format_sweep(report)
    # the same sweep again: all six runs come from the cache in tmp_path/runs, none is run
    assert push_sweep(FIG9, [350.0, 200.0, 250.0], tmp_path, scheduler=inproc_scheduler,
                      progress=False, job=never_run) == report


def test_ctrl_c_keeps_what_finished(tmp_path, inproc_scheduler, monkeypatch):
    """Ctrl-C arriving after the fourth finished run: the partial envelope is written, the
    four runs are in the cache, and the rerun simulates only the rest."""
    store, stored = Engine._store, []

    def store_then_interrupt(self, run, summary, error):
        if len(stored) == 4:
            raise KeyboardInterrupt
        stored.append(run.key)
        return store(self, run, summary, error)

    monkeypatch.setattr(Engine, "_store", store_then_interrupt)
    opts = EnvelopeOptions(directions=2, controllers=["fixed"], resolution=50.0, max_force=400.0)
    with pytest.raises(KeyboardInterrupt):
        run_envelope(FIG9, tmp_path, opts, scheduler=inproc_scheduler, progress=False,
                     job=fake_job)
    partial = json.loads((tmp_path / "envelope.json").read_text())
    assert partial["interrupted"] and partial["runs_simulated"] == 4
    assert sum(len(c["runs"]) for c in partial["cases"]) == 4
    assert not all(c["complete"] for c in partial["cases"])
    assert all((tmp_path / "runs" / key / "summary.json").exists() for key in stored)
    monkeypatch.undo()
    report = run_envelope(FIG9, tmp_path, opts, scheduler=inproc_scheduler, progress=False,
                          job=fake_job)
    assert report["runs_cached"] == 4 and not report["interrupted"]
    assert report["runs_simulated"] == sum(len(c["runs"]) for c in report["cases"]) - 4
    assert [c["limit_N"] for c in report["cases"]] == [150.0, 50.0]


# -- --scenario-text ---------------------------------------------------------------------------


def run_scenarios(runs_dir) -> list[dict]:
    """The scenarios of the runs in an engine cache, as their YAML loads."""
    return [yaml.safe_load(p.read_text()) for p in sorted(runs_dir.glob("*/scenario.yaml"))]


def test_scenario_text_layers_over_the_file(tmp_path, inproc_scheduler):
    """envelope and push-sweep run the file with `--scenario-text` over it: every run has the
    text's push duration and MPC horizon, the reports record the text and use the duration."""
    from drake_dcm.experiments import push_sweep

    text = "{push: {duration: 0.2}, mpc: {num_steps: 1}}"
    opts = EnvelopeOptions(directions=2, controllers=["mpc", "fixed"], resolution=100.0,
                           max_force=400.0)
    report = run_envelope(FIG9, tmp_path / "env", opts, scheduler=inproc_scheduler,
                          progress=False, job=fake_job, scenario_text=text)
    assert report["scenario_text"] == text and report["push"]["duration_s"] == 0.2
    for c in report["cases"]:
        assert c["limit_Ns"] == pytest.approx(0.2 * c["limit_N"])
        assert all(r["impulse_Ns"] == pytest.approx(0.2 * r["force_N"]) for r in c["runs"])
    sweep = push_sweep(FIG9, [150.0, 250.0], tmp_path / "sweep", scheduler=inproc_scheduler,
                       progress=False, job=fake_job, scenario_text=text)
    assert sweep["scenario_text"] == text and sweep["duration_s"] == 0.2
    for runs in (tmp_path / "env" / "runs", tmp_path / "sweep" / "runs"):
        scenarios = run_scenarios(runs)
        assert scenarios and all(s["push"]["duration"] == 0.2 for s in scenarios)
        assert all(s["mpc"]["num_steps"] == 1 for s in scenarios)
        assert all(s["push"]["body"] == "torso" for s in scenarios)  # the file's, kept
    # without the text: the file's 0.1 s push and m = 2
    plain = push_sweep(FIG9, [150.0], tmp_path / "plain", scheduler=inproc_scheduler,
                       progress=False, job=fake_job)
    assert plain["scenario_text"] is None and plain["duration_s"] == 0.1
    assert {s["mpc"]["num_steps"] for s in run_scenarios(tmp_path / "plain" / "runs")} == {2}


@pytest.mark.parametrize("command", [["envelope"], ["push-sweep", "--forces", "100"]])
@pytest.mark.parametrize("text, error", [
    ("{push: {durration: 0.2}}", "--scenario-text: push.durration: unknown key: must be one "
                                 "of ['force', 'start_time', 'step', 'phase', 'duration',"),
    ("{push: {duration: 0}}", "fig9_lateral_push.yaml with --scenario-text: push.duration = "
                              "0.0 s: must be in (0, 10] s"),
    ("[1, 2]", "--scenario-text = '[1, 2]': must be a YAML mapping"),
])
def test_bad_scenario_text_is_a_one_line_error(tmp_path, capsys, command, text, error):
    out = tmp_path / "out"
    assert main([command[0], FIG9, *command[1:], "--out", str(out), "--scenario-text",
                 text]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"drake-dcm {command[0]}: error: ") and err.count("\n") == 1, err
    assert error in err
    assert not out.exists()


def test_envelope_has_no_duration_flag(tmp_path, capsys):
    """The push duration comes from the scenario (`--scenario-text '{push: {duration: S}}'`)."""
    with pytest.raises(SystemExit) as exit_:
        main(["envelope", FIG9, "--out", str(tmp_path / "o"), "--duration", "0.2"])
    assert exit_.value.code == 2
    assert "unrecognized arguments: --duration 0.2" in capsys.readouterr().err
