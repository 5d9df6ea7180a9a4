"""Closed-loop runs of scenario variants on Dask distributed, with an on-disk run cache.

One job is one closed-loop run (`run_scenario`) of a fully written-out
scenario. A job takes plain data (the scenario as YAML text and the run's
directory), so it pickles to any worker that can import drake_dcm. The cache
key of a run is the SHA-256 of that YAML text (`yaml_dump_typed` of the
scenario dataclass, push included), so a run is reused whenever the same
scenario comes back, whatever the code that asked for it; delete the cache
directory after changing the controller code.

The cache: `CACHE/<key>/scenario.yaml` (written before the run),
`summary.json` (the run is finished; the cache hit), `log.npz` (from the
worker, when it shares the file system), and `error.txt` when the run raised
or its worker died. Errors are retried on the next invocation.

Work is given as chains: generators that yield a `Run`, receive its
`Outcome`, and return when done. Many chains are in flight at once, each
sequential (a bisection needs one run's outcome before choosing the next), so
every worker stays busy.

The default cluster is a `distributed.LocalCluster` with one single-threaded
worker process per core: Python LeafSystems hold the GIL, so threads do not
help. `scheduler="tcp://HOST:PORT"` sends the runs to an existing cluster.
"""

from __future__ import annotations

import dataclasses as dc
import hashlib
import json
import logging
import os
import signal
import warnings
from collections.abc import Callable, Generator, Iterable
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed

from drake_dcm.blas import limit_blas_threads
from drake_dcm.json_output import write_json
from drake_dcm.runner import ProgressBar, run_scenario
from drake_dcm.scenario import SimulationScenario
from drake_dcm.validation import ConfigError
from drake_dcm.yaml_input import load_yaml

#: Dask's loggers, quieted to warnings.
_DASK_LOGGERS = ("distributed", "dask", "tornado", "bokeh")


def scenario_text(scenario) -> str:
    """The scenario as YAML text (`yaml_dump_typed`), the job's input and the cache's key."""
    return yaml_dump_typed(scenario)


def run_key(text: str) -> str:
    """Cache key of the run of the scenario `text`: its SHA-256 (24 hex digits)."""
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def run_job(text: str, out_dir: str) -> dict:
    """Worker side: load the scenario `text`, run it closed loop into `out_dir`, return the
    summary. Progress is off; BLAS is single-threaded as in the main process."""
    limit_blas_threads(1)
    scenario = load_yaml(SimulationScenario, text=text)
    return run_scenario(scenario, out_dir, progress=False)


@dc.dataclass
class Run:
    """A closed-loop run: the scenario's YAML text and its cache key."""

    text: str
    key: str = ""

    def __post_init__(self) -> None:
        self.key = self.key or run_key(self.text)

    @classmethod
    def of(cls, scenario) -> Run:
        """The run of a (modified) scenario dataclass; figures are never drawn."""
        scenario.run.figures = False
        return cls(scenario_text(scenario))

    def check(self) -> None:
        """Load and validate the text as a worker will (ConfigError naming the field)."""
        load_yaml(SimulationScenario, text=self.text)


@dc.dataclass
class Outcome:
    """What became of a run: its summary, or the error that ended it."""

    key: str
    out: str
    summary: dict | None = None
    error: str | None = None
    cached: bool = False


Chain = Generator[Run, Outcome, object]


class RunBar:
    """The engine's progress: runs done of those expected (`total` grows if more are done)."""

    def __init__(self, label: str, total: int, enabled: bool = True):
        self.bar = ProgressBar(label, enabled)
        self.total = max(total, 1)

    def update(self, done: int, simulated: int, cached: int, errors: int, running: int) -> None:
        self.total = max(self.total, done)
        self.bar.show(done / self.total, f"{done}/{self.total} runs ({simulated} simulated, "
                      f"{cached} cached, {errors} errors, {running} in flight)")

    def close(self) -> None:
        self.bar.close()


class Engine:
    """A Dask client (local cluster or existing scheduler) and the run cache in `cache_dir`.

    Use as a context manager: the client and a local cluster are closed on exit,
    on errors and on Ctrl-C. `job(text, out_dir) -> summary` is `run_job`
    unless a test gives another module-level function.
    """

    def __init__(self, cache_dir: str | Path, scheduler: str | None = None,
                 workers: int | None = None, job: Callable[[str, str], dict] = run_job):
        if scheduler is not None and "://" not in scheduler:
            raise ConfigError(f"--scheduler = {scheduler!r}: must be an address like "
                              "tcp://HOST:PORT")
        if scheduler is not None and workers is not None:
            raise ConfigError("--workers: sets the local cluster's size; not with --scheduler")
        if workers is not None and (int(workers) != workers or not 1 <= workers <= 1024):
            raise ConfigError(f"--workers = {workers}: must be an integer in [1, 1024]")
        self.cache_dir = Path(cache_dir).resolve()
        self.scheduler, self.job = scheduler, job
        self.workers = int(workers) if workers is not None else (os.cpu_count() or 1)
        self.client = self.cluster = None
        self.simulated = self.cached = self.errors = 0

    # -- cluster ------------------------------------------------------------------------

    def __enter__(self) -> Engine:
        import dask
        from distributed import Client, LocalCluster

        for name in _DASK_LOGGERS:
            logging.getLogger(name).setLevel(logging.WARNING)
        # Worker processes inherit the environment: single-threaded BLAS from their start.
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        os.environ.setdefault("MKL_NUM_THREADS", "1")
        dask.config.set({"distributed.logging.distributed": "warning",
                         "distributed.admin.system-monitor.gil.enabled": False})
        try:
            if self.scheduler is None:
                # The workers inherit an ignored SIGINT: Ctrl-C reaches this process only,
                # which cancels the runs and closes the cluster.
                sigint = signal.signal(signal.SIGINT, signal.SIG_IGN)
                try:
                    with warnings.catch_warnings():  # the scheduler's HTTP port, on shared hosts
                        warnings.filterwarnings("ignore", message="Port .* is already in use")
                        self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                                    processes=True, dashboard_address=None,
                                                    silence_logs=logging.WARNING)
                finally:
                    signal.signal(signal.SIGINT, sigint)
                self.client = Client(self.cluster)
            else:
                self.client = Client(self.scheduler, timeout="20s")
        except OSError as err:
            self.close()
            raise ConfigError(f"--scheduler = {self.scheduler}: cannot connect ({err})") from err
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        self.client = self.cluster = None

    def info(self) -> dict:
        """Which engine runs the jobs: kind, worker count, threads per worker."""
        workers = self.client.scheduler_info().get("workers", {}).values()
        threads = sorted({w["nthreads"] for w in workers})
        kind = ("dask.distributed LocalCluster" if self.scheduler is None
                else f"dask.distributed scheduler {self.scheduler}")
        return {"kind": kind, "workers": len(workers),
                "threads_per_worker": threads[0] if len(threads) == 1 else threads}

    # -- cache --------------------------------------------------------------------------

    def run_dir(self, run: Run) -> Path:
        return self.cache_dir / run.key

    def lookup(self, run: Run) -> Outcome | None:
        """The cached outcome of `run`, if it finished before."""
        path = self.run_dir(run) / "summary.json"
        if not path.exists():
            return None
        return Outcome(run.key, str(path.parent), summary=json.loads(path.read_text()),
                       cached=True)

    def _store(self, run: Run, summary: dict | None, error: str | None) -> Outcome:
        out = self.run_dir(run)
        out.mkdir(parents=True, exist_ok=True)
        if error is None:
            (out / "error.txt").unlink(missing_ok=True)
            write_json(out / "summary.json", summary)
        else:
            (out / "error.txt").write_text(error + "\n")
        return Outcome(run.key, str(out), summary=summary, error=error)

    # -- running ------------------------------------------------------------------------

    def drive(self, chains: Iterable[Chain], label: str = "runs", expected: int = 0,
              progress: bool = True) -> None:
        """Run every chain to its end, submitting each chain's next run when its last one is
        done. Cached runs are answered at once; a run that raises or whose worker dies is
        answered with an error `Outcome`. On Ctrl-C the running jobs are cancelled (the
        finished ones are in the cache) and KeyboardInterrupt propagates."""
        from distributed import as_completed

        bar = RunBar(label, expected, progress)
        waiting: dict[str, tuple[Run, list[Chain], object]] = {}
        futures = as_completed()
        done = 0

        def advance(chain: Chain, outcome: Outcome | None) -> None:
            nonlocal done
            while True:
                try:
                    run = chain.send(outcome) if outcome is not None else next(chain)
                except StopIteration:
                    return
                outcome = self.lookup(run)
                if outcome is None:
                    break
                self.cached += 1
                done += 1
            if run.key in waiting:
                waiting[run.key][1].append(chain)
                return
            out = self.run_dir(run)
            out.mkdir(parents=True, exist_ok=True)
            (out / "scenario.yaml").write_text(run.text)
            future = self.client.submit(self.job, run.text, str(out), key=f"run-{run.key}",
                                        retries=0)
            waiting[run.key] = (run, [chain], future)
            futures.add(future)

        try:
            for chain in chains:
                advance(chain, None)
            bar.update(done, self.simulated, self.cached, self.errors, len(waiting))
            for future in futures:
                key = future.key.removeprefix("run-")
                run, chains_waiting, _ = waiting.pop(key)
                try:
                    outcome = self._store(run, future.result(), None)
                    self.simulated += 1
                except Exception as err:  # the run raised, or its worker died
                    outcome = self._store(run, None, f"{type(err).__name__}: {err}")
                    self.errors += 1
                future.release()
                done += len(chains_waiting)
                for chain in chains_waiting:
                    advance(chain, outcome)
                bar.update(done, self.simulated, self.cached, self.errors, len(waiting))
            bar.total = done  # chains may end before their most runs
            bar.update(done, self.simulated, self.cached, self.errors, 0)
        except KeyboardInterrupt:
            self.client.cancel([future for _, _, future in waiting.values()])
            raise
        finally:
            bar.close()

    def run_all(self, runs: list[Run], label: str = "runs", progress: bool = True
                ) -> list[Outcome]:
        """Every run (in parallel), their outcomes in order."""
        outcomes: list[Outcome | None] = [None] * len(runs)

        def one(i: int, run: Run) -> Chain:
            outcomes[i] = yield run

        self.drive([one(i, r) for i, r in enumerate(runs)], label, len(runs), progress)
        return outcomes
