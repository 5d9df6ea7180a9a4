"""Matplotlib figures of plans and references (no display needed: Agg backend)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from drake_dcm.footsteps import Footstep
from drake_dcm.geometry import rot2
from drake_dcm.reference import PlanReference

FOOT_LENGTH = 0.22  # m, drawing only
FOOT_WIDTH = 0.12  # m, drawing only


def draw_footsteps(ax, steps: Sequence[Footstep], *, color: str = "k", linestyle: str = "-",
                   label: str | None = None, length: float = FOOT_LENGTH,
                   width: float = FOOT_WIDTH) -> None:
    """Draw sole outlines (x-y, world frame) as rotated rectangles."""
    corners = 0.5 * np.array([[length, width], [-length, width], [-length, -width],
                              [length, -width], [length, width]])
    for i, step in enumerate(steps):
        pts = step.xy + corners @ rot2(step.yaw).T
        ax.plot(pts[:, 0], pts[:, 1], color=color, linestyle=linestyle, lw=1.0,
                label=label if i == 0 else None)


def plot_reference(ref: PlanReference, path: str | Path) -> None:
    """Top view of DCM, VRP and footsteps, and their time histories, saved as PNG."""
    d = ref.dcm
    fig = plt.figure(figsize=(11, 7))
    top = fig.add_subplot(1, 2, 1)
    plan = ref.plan
    draw_footsteps(top, [plan.initial_left, plan.initial_right], color="0.5")
    draw_footsteps(top, plan.steps, label="footsteps")
    top.plot(d.vrp[:, 0], d.vrp[:, 1], "r-", lw=1.2, label="VRP (= CoP in x-y)")
    top.plot(d.dcm[:, 0], d.dcm[:, 1], "b-", lw=1.5, label="DCM")
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title("Reference plan (top view)")
    top.legend(loc="best", fontsize=8)
    labels = ("x [m]", "y [m]")
    for row, i in enumerate((0, 1)):
        ax = fig.add_subplot(3, 2, 2 * row + 2)
        ax.plot(d.t, d.vrp[:, i], "r-", label="VRP")
        ax.plot(d.t, d.dcm[:, i], "b-", label="DCM")
        ax.set_ylabel(labels[row])
        ax.grid(alpha=0.3)
        if row == 0:
            ax.legend(fontsize=8)
    ax = fig.add_subplot(3, 2, 6)
    w = ref.omega.sample(d.t)
    ax.plot(d.t, w.omega, "k-", label="omega")
    ax.plot(d.t, w.b, "g--", label="b = omega - omegadot/omega")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("[1/s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_mpc_plan(result, path: str | Path) -> None:
    """Figs. 4-6: DCM and VRP with and without step adjustment, with the footstep outlines."""
    sol = result.adjusted
    plan = result.reference.plan
    adjusted = [Footstep(s.side, x, y, s.z, yaw)
                for s, (x, y, yaw) in zip(plan.steps, result.adjusted_steps(), strict=True)]
    fig = plt.figure(figsize=(12, 7))
    top = fig.add_subplot(1, 2, 1)
    draw_footsteps(top, [plan.initial_left, plan.initial_right], color="0.5")
    draw_footsteps(top, plan.steps, color="r", linestyle="--", label="planned steps")
    draw_footsteps(top, adjusted, color="k", label="adjusted steps")
    top.plot(result.fixed_vrp[:, 0], result.fixed_vrp[:, 1], color="salmon", lw=1,
             label="VRP, steps fixed")
    top.plot(result.fixed_dcm[:, 0], result.fixed_dcm[:, 1], color="lightsteelblue", lw=2,
             label="DCM, steps fixed")
    top.plot(sol.vrp_steps[:, 0], sol.vrp_steps[:, 1], "r-", lw=1.2, label="VRP, adjusted")
    top.plot(sol.dcm[:, 0], sol.dcm[:, 1], "b-", lw=1.5, label="DCM, adjusted")
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title(f"MPC from rest, m = {sol.window.num_steps}: {sol.status}, "
                  f"{sol.solve_ms:.1f} ms")
    top.legend(loc="best", fontsize=7)
    for row, i in enumerate((0, 1)):
        ax = fig.add_subplot(2, 2, 2 * row + 2)
        ax.plot(sol.t[1:], result.fixed_vrp[:, i], color="salmon", label="VRP, steps fixed")
        ax.plot(sol.t, result.fixed_dcm[:, i], color="lightsteelblue", lw=2,
                label="DCM, steps fixed")
        ax.plot(sol.t[1:], sol.vrp_steps[:, i], "r-", label="VRP, adjusted")
        ax.plot(sol.t, sol.dcm[:, i], "b-", label="DCM, adjusted")
        ax.set_ylabel(("x", "y")[row] + " [m]")
        ax.grid(alpha=0.3)
        if row == 0:
            ax.legend(fontsize=7)
    ax.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
