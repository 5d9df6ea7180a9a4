"""Running a built diagram: the simulation loop with its progress bar, and one scenario
from the YAML to its output directory (`log.npz`, `summary.json`, figures)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Diagram

from drake_dcm.diagram import DiagramHandles, PlanSourceFactory, PushSourceFactory, build_diagram
from drake_dcm.scenario import SimulationScenario
from drake_dcm.sim_output import summarize, write_figures, write_log


def simulate(diagram: Diagram, handles: DiagramHandles, progress: bool = True) -> dict:
    """Run the diagram from the initial posture; returns the raw results."""
    simulator = Simulator(diagram)
    ApplySimulatorConfig(handles.scenario.simulator, simulator)
    root = simulator.get_mutable_context()
    plant_context = handles.plant.GetMyMutableContextFromRoot(root)
    handles.plant.SetPositions(plant_context, handles.q0)
    simulator.Initialize()
    bar = ProgressBar(handles.scenario.name, enabled=progress)
    wall = time.perf_counter()
    t = 0.0
    while t < handles.duration - 1e-9:
        t = min(t + 0.1, handles.duration)
        status = simulator.AdvanceTo(t)
        done = root.get_time()
        bar.show(done / handles.duration if handles.duration > 0 else 1.0,
                 f"{done:6.2f}/{handles.duration:.2f} s sim")
        if status.reason() == status.ReturnReason.kReachedTerminationCondition:
            break
    wall = time.perf_counter() - wall
    bar.close()
    fall = handles.fall_detector.record(handles.fall_detector.GetMyContextFromRoot(root))
    return {"simulator": simulator, "context": root, "wall_time": wall,
            "t_end": root.get_time(), "fall": fall}


class ProgressBar:
    """A one-line progress bar on stderr, redrawn by `show` (a simulation's seconds, the
    engine's runs)."""

    def __init__(self, label: str, enabled: bool = True, width: int = 30):
        self.label, self.enabled, self.width = label, enabled, width
        self.start = time.perf_counter()

    def show(self, fraction: float, text: str) -> None:
        """Fill `fraction` (clipped to [0, 1]) of the bar; `text` follows it, then the wall
        time since the bar was made."""
        if not self.enabled:
            return
        filled = round(min(max(fraction, 0.0), 1.0) * self.width)
        elapsed = time.perf_counter() - self.start
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] "
                         f"{text}, {elapsed:6.1f} s wall")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


#: the files `run_scenario` writes (summary.json last but for the figures)
RUN_OUTPUTS = ("summary.json", "log.npz", "signals.csv", "mpc.csv", "dcm.png", "com.png",
               "footsteps.png")


def run_scenario(scenario: SimulationScenario, out_dir: str | Path,
                 plan_source: PlanSourceFactory | None = None,
                 push_source: PushSourceFactory | None = None, progress: bool = True) -> dict:
    """Build, simulate and write `log.npz`, `summary.json` and figures; returns the summary
    as written to `summary.json` (`RunSummary.to_dict()`)."""
    diagram, handles = build_diagram(scenario, plan_source, push_source)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in RUN_OUTPUTS:  # an earlier run's files must not pass for this run's
        (out / name).unlink(missing_ok=True)
    result = simulate(diagram, handles, progress)
    log = write_log(handles, result, out)
    summary = summarize(handles, result, log)
    (out / "summary.json").write_text(summary.to_json())
    if scenario.run.figures:
        write_figures(handles, log, out)
    return summary.to_dict()
