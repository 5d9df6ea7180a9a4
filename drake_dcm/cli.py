"""The `drake-dcm` command line."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from drake_dcm.bench.robot import DEFAULT_SCENARIO, DEFAULT_SIM_SCENARIOS, REPEATS
from drake_dcm.json_output import json_text, write_json
from drake_dcm.output_dir import check_output_dir, output_guard
from drake_dcm.scenario import SHORTHANDS
from drake_dcm.validation import ConfigError, check_integer, check_range
from drake_dcm.yaml_input import shorten_quoted


def cmd_reference(args: argparse.Namespace) -> int:
    """Plan omega, DCM and VRP for a scenario's footstep plan; write npz + png."""
    from drake_dcm.plotting import plot_reference
    from drake_dcm.reference import plan_reference
    from drake_dcm.scenario import load_simulation_scenario

    scenario = load_simulation_scenario(args.file, "reference",
                                        scenario_text=args.scenario_text)
    plan = scenario.plan.build()
    ref = plan_reference(plan, scenario.reference)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    d = ref.dcm
    w = ref.omega.sample(d.t)
    feet = np.array([[s.x, s.y, s.z, s.yaw] for s in plan.steps])
    np.savez(
        out / "reference.npz",
        t=d.t, dcm=d.dcm, dcm_dot=d.dcm_dot, vrp=d.vrp,
        omega=w.omega, omega_dot=w.omega_dot, b=w.b,
        footsteps=feet, footstep_sides=np.array([s.side for s in plan.steps]),
    )
    plot_reference(ref, out / "reference.png")
    print(json_text({"scenario": scenario.name, "duration_s": plan.duration,
                      "num_steps": plan.num_steps, "out": str(out)}, indent=None))
    return 0


def cmd_plan(args: argparse.Namespace) -> int:
    """One MPC solve from standing: adjusted vs nominal steps, DCM and VRP (Figs. 4-6)."""
    from drake_dcm.mpc.planning import plan_from_rest
    from drake_dcm.plotting import plot_mpc_plan
    from drake_dcm.scenario import load_simulation_scenario

    scenario = load_simulation_scenario(args.file, "plan", scenario_text=args.scenario_text)
    result = plan_from_rest(scenario.plan.build(), scenario.reference, scenario.mpc)
    sol = result.adjusted
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    nominal = [[s.x, s.y, s.yaw] for s in result.reference.plan.steps]
    summary = {
        "scenario": scenario.name,
        "optimised_steps": list(sol.window.step_indices),
        "nominal_steps": nominal,
        "adjusted_steps": result.adjusted_steps().tolist(),
        "objective": sol.objective,
        "solve_ms": sol.solve_ms,
        "status": f"{sol.status}: {sol.detail}" if sol.detail else sol.status,
        "gap": sol.gap,
        "nodes": sol.nodes,
    }
    write_json(out / "plan.json", summary)
    plot_mpc_plan(result, out / "plan.png")
    print(json_text({k: summary[k] for k in ("scenario", "status", "objective", "solve_ms")},
                    indent=None))
    return 0


def shorthands(args: argparse.Namespace) -> list[str]:
    """The flags given that stand for scenario text (`scenario.SHORTHANDS`), in its order."""
    return [flag for flag in SHORTHANDS if getattr(args, flag[2:].replace("-", "_"), False)]


def cmd_simulate(args: argparse.Namespace) -> int:
    """`drake-dcm simulate FILE.yaml --out DIR [--scenario-text YAML] [--no-mpc]
    [--no-figures] [--video FILE]`."""
    from drake_dcm.render import check_video_path
    from drake_dcm.runner import run_scenario
    from drake_dcm.scenario import load_simulation_scenario

    video = getattr(args, "video", None)
    if video:
        check_video_path(video, "--video")
    scenario = load_simulation_scenario(args.file, "simulate",
                                        scenario_text=getattr(args, "scenario_text", None),
                                        shorthands=shorthands(args))
    summary = run_scenario(scenario, args.out, progress=not getattr(args, "quiet", False))
    print(json_text(summary))
    if video:
        from drake_dcm.render import render_run

        report = render_run(args.out, video)
        print(f"wrote {video} ({report['frames']} frames, {report['wall_s']:.1f} s)",
              file=sys.stderr)
    return 1 if summary["fell"] else 0


def cmd_bench_mpc(args: argparse.Namespace) -> int:
    """Solve-time and global-optimality benchmark of the MPC against SCIP (and Gurobi)."""
    from drake_dcm.bench.mpc import format_table, run_mpc_bench

    solves = args.solves if args.solves is not None else (20 if args.quick else 200)
    check_integer("--solves", solves, 1, 100_000)
    for i, m in enumerate(args.m):
        check_integer(f"--m[{i}]", m, 1, 12)
    report = run_mpc_bench(Path(args.out), horizons=tuple(args.m), solves=solves,
                           quick=args.quick, use_gurobi=not args.no_gurobi,
                           forms=tuple(args.forms), cop_scip_checks=2 if args.quick else 20)
    print(format_table(report))
    print(f"wrote {Path(args.out) / 'bench.json'}")
    return 0


def cmd_push_sweep(args: argparse.Namespace) -> int:
    """Push magnitudes with and without the MPC: which survive."""
    from drake_dcm.experiments import format_sweep, push_sweep

    try:
        report = push_sweep(args.file, args.forces, Path(args.out), args.scheduler, args.workers,
                            progress=not args.quiet, scenario_text=args.scenario_text)
    except KeyboardInterrupt:
        print(f"interrupted: finished runs are kept in {Path(args.out) / 'runs'}",
              file=sys.stderr)
        return 130
    print(format_sweep(report))
    print(f"wrote {Path(args.out) / 'sweep.json'}")
    return 0


def cmd_envelope(args: argparse.Namespace) -> int:
    """Largest push survived per direction, phase and controller, by bisection."""
    from drake_dcm.envelope import EnvelopeOptions, format_envelope, run_envelope

    opts = EnvelopeOptions(directions=args.directions, phases=args.phases,
                           controllers=args.controllers, resolution=args.resolution,
                           max_force=args.max_force)
    out = Path(args.out)
    try:
        report = run_envelope(args.file, out, opts, args.scheduler, args.workers,
                              progress=not args.quiet, scenario_text=args.scenario_text)
    except KeyboardInterrupt:
        print(f"interrupted: wrote the finished cases to {out / 'envelope.json'}; finished runs "
              f"are kept in {out / 'runs'} and a rerun reuses them", file=sys.stderr)
        return 130
    print(format_envelope(report))
    print(f"wrote {out / 'envelope.json'}, {out / 'envelope.csv'}, {out / 'envelope.png'}")
    return 0


def cmd_bench_wbc(args: argparse.Namespace) -> int:
    """`drake-dcm bench wbc [--scenario FILE] [--duration S] [--compare-solvers]`."""
    check_range("--duration", args.duration, 0.0, 600.0, lo_open=True, unit="s")
    from drake_dcm.bench.robot import bench_wbc, compare_qp_solvers

    out = bench_wbc(args.scenario, args.duration)
    if args.compare_solvers:
        out["qp_solvers"] = compare_qp_solvers()
    print(json_text(out))
    return 0


def cmd_bench_sim(args: argparse.Namespace) -> int:
    """`drake-dcm bench sim [--scenario FILE...] [--repeats N] [--out DIR]`: every scenario in
    one run."""
    from drake_dcm.bench.robot import bench_sim

    report = {"benchmark": "sim",
              "scenarios": [bench_sim(path, args.repeats) for path in args.scenario]}
    text = json_text(report)
    print(text)
    if args.out:
        Path(args.out).mkdir(parents=True, exist_ok=True)
        (Path(args.out) / "bench.json").write_text(text + "\n")
    return 0


def add_scenario_text_argument(p: argparse.ArgumentParser) -> None:
    """`--scenario-text`: scenario fields layered over the file, as Drake's `hardware_sim`."""
    p.add_argument("--scenario-text", default=None, metavar="YAML",
                   help="a YAML mapping of scenario fields layered over the file, e.g. "
                        "'{run: {duration: 2}, mpc: {num_steps: 3}}'")


def add_engine_arguments(p: argparse.ArgumentParser) -> None:
    """Where the runs go: a local Dask cluster or an existing scheduler."""
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run on an existing Dask cluster (default: a local cluster)")
    p.add_argument("--workers", "--jobs", dest="workers", type=int, default=None,
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def cmd_diagram(args: argparse.Namespace) -> int:
    """Graphviz of the wired diagram: DIR/NAME.dot, and DIR/NAME.svg if `dot` is installed."""
    import shutil
    import subprocess

    from drake_dcm.diagram import build_diagram
    from drake_dcm.scenario import load_simulation_scenario

    check_integer("--depth", args.depth, 0, 100)
    scenario = load_simulation_scenario(args.file, "diagram", scenario_text=args.scenario_text,
                                        shorthands=shorthands(args))
    diagram, _ = build_diagram(scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    dot = out / f"{scenario.name}.dot"
    dot.with_suffix(".svg").unlink(missing_ok=True)  # not an earlier run's picture
    dot.write_text(diagram.GetGraphvizString(max_depth=args.depth))
    written = [str(dot)]
    if shutil.which("dot"):
        svg = dot.with_suffix(".svg")
        subprocess.run(["dot", "-Tsvg", str(dot), "-o", str(svg)], check=True)
        written.append(str(svg))
    else:
        print("graphviz 'dot' not found: wrote the .dot only (apt-get install graphviz)",
              file=sys.stderr)
    print(json_text({"scenario": scenario.name, "written": written}, indent=None))
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    """Replay RUN_DIR/log.npz offscreen to an .mp4 or .gif."""
    from drake_dcm.render import RenderOptions, render_run

    options = RenderOptions(fps=args.fps, width=args.width, height=args.height, speed=args.speed)
    print(json_text(render_run(args.run_dir, args.out, options), indent=None))
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    """Whether two runs' log.npz hold the same arrays to the bit (wall-clock fields left
    out); exit code 1 when they differ."""
    from drake_dcm.log_compare import compare_logs, comparison_report, load_log

    result = compare_logs(load_log(args.run_a), load_log(args.run_b))
    print(json_text(comparison_report(result), indent=None))
    return 0 if result.identical else 1


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="drake-dcm",
        description="Time-varying DCM MPC with footstep adjustment for a Drake humanoid.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("reference", help="plan the reference omega, DCM and VRP of a plan")
    p.add_argument("file", help="scenario YAML file")
    p.add_argument("--out", required=True, help="output directory")
    add_scenario_text_argument(p)
    p.set_defaults(func=cmd_reference)

    p = sub.add_parser("plan", help="one MPC solve from standing (Figs. 4-6): plan.json, plan.png")
    p.add_argument("file", help="scenario YAML file")
    p.add_argument("--out", required=True, help="output directory")
    add_scenario_text_argument(p)
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("simulate",
                       help="closed-loop simulation of a scenario: log.npz, summary.json, PNGs")
    p.add_argument("file", help="scenario YAML file")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--no-mpc", action="store_true",
                   help="fixed footsteps: the baseline without the MPC (mpc.enabled: false)")
    add_scenario_text_argument(p)
    p.add_argument("--no-figures", action="store_true",
                   help="skip the PNG figures (run.figures: false)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--video", metavar="FILE", default=None,
                   help="also render the run to FILE (.mp4 or .gif) with the defaults of "
                        "`drake-dcm render`")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("diagram", help="export the wired diagram as Graphviz (.dot, .svg)")
    p.add_argument("file", help="scenario YAML file")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--depth", type=int, default=1, help="subsystem depth to draw (default 1)")
    p.add_argument("--no-mpc", action="store_true",
                   help="the fixed-footstep diagram (mpc.enabled: false)")
    add_scenario_text_argument(p)
    p.set_defaults(func=cmd_diagram)

    p = sub.add_parser("push-sweep", help="push magnitudes with and without the MPC")
    p.add_argument("file", help="scenario YAML file with a push")
    p.add_argument("--forces", type=float, nargs="+", required=True,
                   help="push magnitudes (N), same direction as the scenario's")
    p.add_argument("--out", required=True, help="output directory (sweep.json, runs/)")
    add_scenario_text_argument(p)
    add_engine_arguments(p)
    p.set_defaults(func=cmd_push_sweep)

    p = sub.add_parser("render", help="replay a run's log.npz offscreen to an .mp4 or .gif")
    p.add_argument("run_dir", help="output directory of `drake-dcm simulate` (its log.npz)")
    p.add_argument("--out", required=True, help="video file: .mp4 or .gif")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    p.add_argument("--width", type=int, default=640, help="pixels, even (default 640)")
    p.add_argument("--height", type=int, default=480, help="pixels, even (default 480)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="playback speed, simulated seconds per video second (default 1)")
    p.set_defaults(func=cmd_render)
    p = sub.add_parser("compare", help="whether two runs logged the same arrays, bit for bit "
                                       "(wall-clock fields left out)")
    p.add_argument("run_a", help="output directory of `drake-dcm simulate` (or its log.npz)")
    p.add_argument("run_b", help="the other run")
    p.set_defaults(func=cmd_compare)
    p = sub.add_parser("envelope", help="largest push survived per direction, phase and "
                       "controller: envelope.json, .csv, .png")
    p.add_argument("file", help="scenario YAML file with a push")
    p.add_argument("--out", required=True, help="output directory (envelope.*, runs/)")
    p.add_argument("--directions", type=int, default=8,
                   help="evenly spaced horizontal directions, 0 deg = +x (default 8)")
    p.add_argument("--phases", nargs="+", default=None, metavar="PHASE",
                   help="fractions in [0, 1] of the pushed step's single support, or 'ds' (the "
                   "middle of the double support after it); default: the scenario's phase")
    p.add_argument("--controllers", nargs="+", default=["mpc", "replan", "fixed"],
                   metavar="CONTROLLER", help="mpc, replan (MPC with num_steps 0), fixed "
                   "(--no-mpc); default all three")
    p.add_argument("--resolution", type=float, default=25.0,
                   help="bisection resolution (N, default 25)")
    p.add_argument("--max-force", type=float, default=600.0,
                   help="upper end of the bisection (N, default 600)")
    add_scenario_text_argument(p)
    add_engine_arguments(p)
    p.set_defaults(func=cmd_envelope)

    bench = sub.add_parser("bench", help="benchmarks: mpc, wbc, sim")
    bench_sub = bench.add_subparsers(dest="bench", required=True, metavar="BENCH")
    p = bench_sub.add_parser("mpc", help="MPC solve times and gap to SCIP/Gurobi per m")
    p.add_argument("--out", required=True, help="output directory (bench.json)")
    p.add_argument("--quick", action="store_true", help="20 solves per m (for CI)")
    p.add_argument("--solves", type=int, default=None, help="solves per m (default 200)")
    p.add_argument("--m", type=int, nargs="+", default=[1, 2, 3, 4, 6],
                   help="numbers of optimised steps")
    p.add_argument("--no-gurobi", action="store_true", help="skip the Gurobi reference")
    p.add_argument("--forms", nargs="+", choices=["paper", "cop", "recovery"],
                   default=["paper", "cop", "recovery"],
                   help="the paper's form, the one with the CoP on the soles, and/or that one "
                        "with the timing candidates (fig9_recovery's MPC)")
    p.set_defaults(func=cmd_bench_mpc)
    p = bench_sub.add_parser("wbc", help="whole-body controller tick time")
    p.add_argument("--scenario", default=DEFAULT_SCENARIO, help="scenario YAML file")
    p.add_argument("--duration", type=float, default=4.0, help="simulated seconds")
    p.add_argument("--compare-solvers", action="store_true",
                   help="also time OSQP (direct) and Drake's OSQP/Clarabel on the same QPs")
    p.set_defaults(func=cmd_bench_wbc)
    p = bench_sub.add_parser("sim", help="closed-loop real-time factor")
    p.add_argument("--scenario", nargs="+", default=list(DEFAULT_SIM_SCENARIOS),
                   help="scenario YAML files (one with the MPC enabled also runs without it); "
                        "default: walk_fixed and fig9_lateral_push")
    p.add_argument("--repeats", type=int, default=REPEATS,
                   help="rounds of yardstick and runs; medians are reported")
    p.add_argument("--out", default=None, help="also write DIR/bench.json")
    p.set_defaults(func=cmd_bench_sim)
    return parser


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> None:
        self.exit(2, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


#: longest error line printed (the values it echoes are shortened already)
MAX_ERROR_CHARS = 2000


def one_line(message: object) -> str:
    """`message` on one line, at most `MAX_ERROR_CHARS` long."""
    text = " ".join(str(message).split())
    return text if len(text) <= MAX_ERROR_CHARS else text[:MAX_ERROR_CHARS - 3] + "..."


def main(argv: list[str] | None = None) -> int:
    """Run a subcommand. Every input error, in the files or on the command line, ends in one
    line on stderr and exit code 2, with nothing of the failed run left in `--out`; another
    failure ends in one line and exit code 3 (`DRAKE_DCM_TRACEBACK=1` shows the traceback).
    `simulate` exits 1 when the robot falls."""
    parser = build_parser()
    args = parser.parse_args(argv)
    prefix = f"drake-dcm {args.command}: error:"
    try:
        out = getattr(args, "out", None)
        if out is not None:
            check_output_dir(out)
        with output_guard(out):
            return args.func(args)
    except ConfigError as err:
        print(f"{prefix} {one_line(shorten_quoted(str(err)))}", file=sys.stderr)
        return 2
    except OSError as err:
        where = f"{err.filename}: " if err.filename else ""
        print(f"{prefix} {one_line(where + (err.strerror or str(err)))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prefix} interrupted", file=sys.stderr)
        return 130
    except Exception as err:
        if os.environ.get("DRAKE_DCM_TRACEBACK"):
            raise
        print(f"{prefix} internal error: {type(err).__name__}: {one_line(err)} (set "
              "DRAKE_DCM_TRACEBACK=1 for the traceback)", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
