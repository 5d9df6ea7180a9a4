"""The `drake-dcm` command line."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from drake_dcm.validation import ConfigError


def cmd_reference(args: argparse.Namespace) -> int:
    """Plan omega, DCM and VRP for a scenario's footstep plan; write npz + png."""
    from drake_dcm.plotting import plot_reference
    from drake_dcm.reference import plan_reference
    from drake_dcm.scenario import load_scenario

    scenario = load_scenario(args.file)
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
    print(json.dumps({"scenario": scenario.name, "duration_s": plan.duration,
                      "num_steps": plan.num_steps, "out": str(out)}))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="drake-dcm",
        description="Time-varying DCM MPC with footstep adjustment for a Drake humanoid.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("reference", help="plan the reference omega, DCM and VRP of a plan")
    p.add_argument("file", help="scenario YAML file")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=cmd_reference)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ConfigError, FileNotFoundError) as err:
        print(f"drake-dcm {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
