"""Matplotlib figures of plans and references (no display needed: Agg backend)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from drake_dcm.footsteps import Footstep, rot2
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
