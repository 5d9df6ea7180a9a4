"""Push-recovery envelopes: the largest push survived per direction, phase and controller.

`drake-dcm envelope FILE.yaml --out DIR [--scenario-text YAML]` takes a scenario with a
push (the file, with the YAML layered over it) and, for every case (a horizontal
direction, a phase of the pushed step and a controller), finds by bisection on
[0, max_force] the largest force of the scenario's push duration that the robot walks
through. The cases' bisection
chains run concurrently on the engine (`drake_dcm.engine`); finished runs are
kept in `DIR/runs/` and reused.

- Direction d (deg, 0 = +x forward, 90 = +y left): the push force is
  F [cos d, sin d, 0] (N, world frame) on the scenario's push body and point.
- Phase: a float in [0, 1] is the fraction of the pushed step's single
  support at which the push starts (0.5 = mid swing, as `push.phase`); `ds`
  starts it in the middle of the double support after that step.
- Controllers: `mpc` is the scenario as written, `replan` the MPC with
  `mpc.num_steps: 0` (it re-plans the DCM reference from the measured DCM but
  moves no step), `fixed` the fixed footsteps (`mpc.enabled: false`).

The bisection assumes a monotone outcome (what survives F survives less; 0 N
is assumed survived): it tests max_force, then halves the bracket on a grid
of spacing <= resolution. The limit is the largest force survived, the first
fall the smallest force that fell (None when max_force is survived).
"""

from __future__ import annotations

import copy
import csv
import dataclasses as dc
import math
from collections.abc import Generator
from pathlib import Path

import numpy as np

from drake_dcm import __version__
from drake_dcm.engine import Chain, Engine, Outcome, Run, run_job
from drake_dcm.json_output import write_json
from drake_dcm.scenario import load_simulation_scenario
from drake_dcm.validation import ConfigError, check_range

CONTROLLERS = ("mpc", "replan", "fixed")
#: Line styles that stay apart where curves coincide (replan and fixed often do).
STYLES = {"mpc": dict(ls="-", marker="o"),
          "replan": dict(ls="--", marker="s", ms=10, mfc="none", lw=2),
          "fixed": dict(ls=":", marker="D", ms=4)}
#: N: the paper's largest lateral push (Fig. 9), drawn as a ring.
PAPER_PUSH_N = 200.0


@dc.dataclass
class Limit:
    """Result of a bisection: largest force survived and smallest force that fell (N);
    first_fall is None when max_force was survived."""

    survived: float
    first_fall: float | None


def bisect_limit(max_force: float, resolution: float) -> Generator[float, bool, Limit]:
    """Bisection of the survived force on [0, max_force]: yields forces (N), receives `fell`.

    The forces lie on the grid k * max_force / n, n = ceil(max_force / resolution);
    0 is taken as survived. The first force is max_force; at the end the bracket
    [survived, first fall] is one grid step wide (<= resolution).
    """
    n = max(1, math.ceil(max_force / resolution - 1e-9))
    if not (yield max_force):
        return Limit(max_force, None)
    lo, hi = 0, n
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if (yield mid * max_force / n):
            hi = mid
        else:
            lo = mid
    return Limit(lo * max_force / n, hi * max_force / n)


def max_runs(max_force: float, resolution: float) -> int:
    """Most runs one bisection needs."""
    n = max(1, math.ceil(max_force / resolution - 1e-9))
    return 1 + math.ceil(math.log2(n))


# -- options --------------------------------------------------------------------------------


@dc.dataclass
class EnvelopeOptions:
    """The envelope's cases and bisection; phases None = the scenario's phase."""

    directions: int = 8
    phases: list[float | str] | None = None
    controllers: list[str] = dc.field(default_factory=lambda: list(CONTROLLERS))
    resolution: float = 25.0
    max_force: float = 600.0

    def validate(self) -> None:
        if int(self.directions) != self.directions or not 1 <= self.directions <= 360:
            raise ConfigError(f"--directions = {self.directions}: must be an integer in [1, 360]")
        check_range("--max-force", self.max_force, 0.0, 1e4, lo_open=True, unit="N")
        check_range("--resolution", self.resolution, 0.0, self.max_force, lo_open=True,
                    unit="N")
        if not self.controllers:
            raise ConfigError(f"--controllers: give one or more of {list(CONTROLLERS)}")
        for c in self.controllers:
            if c not in CONTROLLERS:
                raise ConfigError(f"--controllers = {c!r}: must be one of {list(CONTROLLERS)}")
        if len(set(self.controllers)) != len(self.controllers):
            raise ConfigError(f"--controllers = {self.controllers}: each at most once")
        if self.phases is not None:
            if not self.phases:
                raise ConfigError("--phases: give one or more phases in [0, 1] or 'ds'")
            self.phases = [parse_phase(p) for p in self.phases]
            if len(set(self.phases)) != len(self.phases):
                raise ConfigError(f"--phases = {self.phases}: each at most once")


def parse_phase(text: float | str) -> float | str:
    """A phase option: 'ds' or a float in [0, 1]."""
    if text == "ds":
        return "ds"
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"--phases = {text!r}: must be a number in [0, 1] (fraction of the "
                          "pushed step's single support) or 'ds'") from None
    return check_range("--phases", value, 0.0, 1.0)


# -- cases ----------------------------------------------------------------------------------


@dc.dataclass
class Case:
    """One direction, phase and controller, its runs and its limit."""

    direction_deg: float
    phase: float | str | None
    controller: str
    start_s: float = 0.0  # when the push starts (s)
    runs: list[dict] = dc.field(default_factory=list)
    limit: Limit | None = None
    error: str | None = None

    @property
    def direction(self) -> list[float]:
        a = math.radians(self.direction_deg)  # rounded: exact zeros along the axes
        return [round(math.cos(a), 12) + 0.0, round(math.sin(a), 12) + 0.0]


def case_scenario(base, case: Case, force: float):
    """The scenario of one run of `case`: the push set to `force` N along the case's
    direction, at its phase, under its controller."""
    s = copy.deepcopy(base)
    d = case.direction
    s.push.force = [force * d[0], force * d[1], 0.0]
    if case.phase == "ds":
        plan = s.plan.build()
        i = int(s.push.step) - 1
        s.push.start_time = 0.5 * (plan.touchdown_time(i) + plan.end_of_double_support(i))
        s.push.step = None
    elif case.phase is not None:
        s.push.phase = float(case.phase)
    if case.controller == "replan":
        s.mpc.num_steps = 0
    elif case.controller == "fixed":
        s.mpc.enabled = False
    s.run.figures = False
    return s


def check_scenario(scenario, opts: EnvelopeOptions, path: str) -> None:
    """The scenario must have a push; phases need a push timed by step; mpc and replan need
    the scenario's MPC."""
    if scenario.push is None:
        raise ConfigError(f"{path}: envelope needs a scenario with a push section")
    if scenario.push.step is None and opts.phases is not None:
        raise ConfigError(f"--phases: {path} times its push by push.start_time = "
                          f"{scenario.push.start_time} s; phases need push.step")
    if not scenario.mpc.enabled:
        needs = [c for c in opts.controllers if c != "fixed"]
        if needs:
            raise ConfigError(f"--controllers {' '.join(needs)}: {path} has mpc.enabled: "
                              "false; only 'fixed' runs it (or enable its MPC)")


def make_cases(scenario, opts: EnvelopeOptions) -> list[Case]:
    default = scenario.push.phase if scenario.push.step is not None else None
    phases = opts.phases if opts.phases is not None else [default]
    cases = [Case(360.0 * k / opts.directions, phase, controller)
             for phase in phases for controller in opts.controllers
             for k in range(opts.directions)]
    plan = scenario.plan.build()
    for case in cases:
        case.start_s = case_scenario(scenario, case, 0.0).push.start(plan)
    return cases


def case_chain(base, case: Case, opts: EnvelopeOptions) -> Chain:
    """The bisection of one case as an engine chain: yields runs, records their outcomes."""
    search = bisect_limit(opts.max_force, opts.resolution)
    force = next(search)
    while True:
        outcome: Outcome = yield Run.of(case_scenario(base, case, force))
        record = {"force_N": force, "impulse_Ns": force * base.push.duration, "key": outcome.key,
                  "out": outcome.out, "cached": outcome.cached}
        if outcome.error is not None:
            case.runs.append({**record, "fell": None, "error": outcome.error, "summary": None})
            case.error = f"{force:g} N: {outcome.error}"
            return
        fell = bool(outcome.summary["fell"])
        case.runs.append({**record, "fell": fell, "fall_reason": outcome.summary["fall_reason"],
                          "steps_taken": outcome.summary["steps_taken"], "error": None,
                          "summary": outcome.summary})
        try:
            force = search.send(fell)
        except StopIteration as stop:
            case.limit = stop.value
            return


# -- the command ----------------------------------------------------------------------------


def run_envelope(path: str, out_dir: str | Path, opts: EnvelopeOptions,
                 scheduler: str | None = None, workers: int | None = None,
                 progress: bool = True, job=run_job, scenario_text: str | None = None) -> dict:
    """Measure the envelope; write envelope.json, .csv and .png into `out_dir`; return the
    report. `scenario_text`: YAML layered over the file (`--scenario-text`). On Ctrl-C the
    partial report is written (`"interrupted": true`) and KeyboardInterrupt propagates."""
    opts.validate()
    base = load_simulation_scenario(path, "envelope", scenario_text=scenario_text)
    check_scenario(base, opts, path)
    duration = base.push.duration
    cases = make_cases(base, opts)
    for controller in opts.controllers:  # every controller's scenario must load and validate
        Run.of(case_scenario(base, Case(0.0, cases[0].phase, controller),
                             opts.max_force)).check()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    engine = Engine(out / "runs", scheduler, workers, job)
    interrupted = False
    with engine:
        info = engine.info()
        try:
            engine.drive([case_chain(base, c, opts) for c in cases], "envelope",
                         len(cases) * max_runs(opts.max_force, opts.resolution), progress)
        except KeyboardInterrupt:
            interrupted = True
    report = {
        "scenario": base.name,
        "scenario_file": str(path),
        "scenario_text": scenario_text,
        "push": {"body": base.push.body, "point": list(base.push.point), "step": base.push.step,
                 "start_time_s": base.push.start_time, "duration_s": duration},
        "directions": opts.directions,
        "phases": [c.phase for c in cases[:: len(opts.controllers) * opts.directions]],
        "controllers": list(opts.controllers),
        "resolution_N": opts.resolution,
        "max_force_N": opts.max_force,
        "engine": info,
        "runs_simulated": engine.simulated,
        "runs_cached": engine.cached,
        "run_errors": engine.errors,
        "interrupted": interrupted,
        "drake_dcm_version": __version__,
        "cases": [case_record(c, duration) for c in cases],
    }
    write_json(out / "envelope.json", report)
    write_csv(report, out / "envelope.csv")
    plot_envelope(report, out / "envelope.png")
    if interrupted:
        raise KeyboardInterrupt
    return report


def limit_run(case: Case) -> dict | None:
    """The run of a case's limit (the largest force survived), or None (none survived, or
    the case did not finish)."""
    if case.limit is None:
        return None
    return next((r for r in case.runs
                 if r["fell"] is False and r["force_N"] == case.limit.survived), None)


def case_record(case: Case, duration: float) -> dict:
    lim = case.limit
    at_limit = limit_run(case)
    summary = at_limit["summary"] if at_limit else None
    return {
        "direction_deg": case.direction_deg,
        "direction": case.direction,
        "phase": case.phase,
        "push_start_s": case.start_s,
        "controller": case.controller,
        "limit_N": lim.survived if lim else None,
        "limit_Ns": lim.survived * duration if lim else None,
        "first_fall_N": lim.first_fall if lim else None,
        "complete": lim is not None,
        # the MPC's update times (wall clock, ms: median, p99, max) in the run of the limit
        "mpc_solve_ms_at_limit": (summary["mpc_solve_ms"]
                                  if summary and summary.get("mpc_enabled") else None),
        "error": case.error,
        "runs": case.runs,
    }


CSV_FIELDS = ("direction_deg", "phase", "controller", "limit_N", "limit_Ns", "first_fall_N",
              "runs", "mpc_p99_ms_at_limit", "mpc_max_ms_at_limit", "error")


def write_csv(report: dict, path: Path) -> None:
    """One row per case."""
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, CSV_FIELDS)
        w.writeheader()
        for c in report["cases"]:
            ms = c["mpc_solve_ms_at_limit"] or {}
            w.writerow({**{k: c.get(k) for k in CSV_FIELDS}, "runs": len(c["runs"]),
                        "mpc_p99_ms_at_limit": ms.get("p99"),
                        "mpc_max_ms_at_limit": ms.get("max")})


def phase_label(phase: float | str | None, report: dict) -> str:
    if phase == "ds":
        return f"double support after step {report['push']['step']}"
    if phase is None:
        return f"t = {report['push']['start_time_s']:g} s"
    return f"step {report['push']['step']}, {phase:g} of single support"


def plot_envelope(report: dict, path: Path) -> None:
    """Polar plot of the limit against direction: one curve per controller, one panel per
    phase, the paper's 200 N ring dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    phases = report["phases"]
    fig, axes = plt.subplots(1, len(phases), subplot_kw={"projection": "polar"},
                             figsize=(max(6.4, 5.2 * len(phases)), 5.8), squeeze=False)
    ring = np.linspace(0, 2 * np.pi, 181)
    top = report["max_force_N"]
    for ax, phase in zip(axes[0], phases, strict=True):
        for controller in report["controllers"]:
            cases = [c for c in report["cases"]
                     if c["phase"] == phase and c["controller"] == controller]
            ang = np.radians([c["direction_deg"] for c in cases])
            lim = np.array([np.nan if c["limit_N"] is None else c["limit_N"] for c in cases])
            closed = np.r_[ang, ang[:1] + 2 * np.pi], np.r_[lim, lim[:1]]
            (line,) = ax.plot(*closed, label=controller, **STYLES.get(controller, {}))
            at_max = lim >= top
            if at_max.any():
                ax.plot(ang[at_max], lim[at_max], "^", color=line.get_color(), ms=11)
        ax.plot(ring, np.full_like(ring, PAPER_PUSH_N), "k--", lw=1,
                label=f"paper's {PAPER_PUSH_N:g} N")
        ax.set_ylim(0, top * 1.05)
        ax.set_title(phase_label(phase, report), fontsize=10)
        ax.set_theta_zero_location("E")
    axes[0][0].legend(loc="upper left", bbox_to_anchor=(-0.15, 1.12), fontsize=8)
    at_top = any(c["limit_N"] is not None and c["limit_N"] >= top for c in report["cases"])
    fig.suptitle(f"{report['scenario']}: largest push survived (N), "
                 f"{report['push']['duration_s']:g} s on the {report['push']['body']}\n"
                 "0 deg = +x (forward), 90 deg = +y (left)"
                 + (f"; triangles: >= {top:g} N (the bisection's top)" if at_top else ""),
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def format_envelope(report: dict) -> str:
    """The limits as a text table: rows directions, columns phase x controller."""
    cols = [(p, c) for p in report["phases"] for c in report["controllers"]]
    head = "  ".join(f"{c + ('' if len(report['phases']) == 1 else f'@{p}'):>12}"
                     for p, c in cols)
    lines = [f"{report['scenario']}: largest push survived (N) over "
             f"{report['push']['duration_s']:g} s", f"{'dir deg':>8}  {head}"]
    by = {(c["direction_deg"], c["phase"], c["controller"]): c for c in report["cases"]}
    for d in sorted({c["direction_deg"] for c in report["cases"]}):
        cells = []
        for p, c in cols:
            case = by[(d, p, c)]
            cell = ("error" if case["error"] else "-" if case["limit_N"] is None
                    else format(case["limit_N"], "g"))
            cells.append(f"{cell:>12}")
        lines.append(f"{d:>8g}  {'  '.join(cells)}")
    timed = [c for c in report["cases"] if c["mpc_solve_ms_at_limit"]]
    if timed:
        worst = max(timed, key=lambda c: c["mpc_solve_ms_at_limit"]["max"])
        ms = worst["mpc_solve_ms_at_limit"]
        lines.append(f"slowest MPC update in a run at a limit: {ms['max']:.1f} ms (p99 "
                     f"{ms['p99']:.1f} ms; {worst['controller']} at {worst['direction_deg']:g} "
                     f"deg, phase {worst['phase']}, {worst['limit_N']:g} N; wall clock)")
    lines.append(f"engine: {report['engine']}; runs simulated {report['runs_simulated']}, "
                 f"cached {report['runs_cached']}, errors {report['run_errors']}")
    return "\n".join(lines)
