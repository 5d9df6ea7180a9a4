"""What a simulation run writes: `log.npz`, CSVs, `summary.json` (a `RunSummary`) and PNGs.

Frames: world. The metrics themselves (step adjustments in the stance
foot's frame, DCM errors, support and capture margins) are the plain numpy
functions of `drake_dcm.run_metrics`.
"""

from __future__ import annotations

import dataclasses as dc
import json
import math
from pathlib import Path

import numpy as np

from drake_dcm.diagram import DiagramHandles
from drake_dcm.footsteps import Footstep, FootstepPlan
from drake_dcm.geometry import SIDES, Side, mean_yaw, plant_gravity, rot2
from drake_dcm.mpc.stats import STATS, STATUS_CODES, MpcStats
from drake_dcm.reference import DcmReference, nominal_reference
from drake_dcm.run_metrics import (
    EDGE_TOLERANCE,
    AdjustmentExtremes,
    ErrorStats,
    StepAdjustment,
    adjustment_extremes,
    capture_margins,
    close_update_log,
    distance_outside,
    error_stats,
    expected_updates,
    margin_inside,
    step_adjustment,
    support_polygons,
)
from drake_dcm.wbc.stats import WbcStats

MPC_LOGS = ("steps_adjusted", "mpc_stats")  # logged once per MPC update, on their own clock
VIDEO_LOGS = ("q_video",)  # logged at run.video_period, on their own clock
CSV_SIGNALS = ("com", "dcm", "dcm_ref", "vrp_cmd", "cop", "ldot_d", "push_force")


def _feet_array(steps: list[Footstep]) -> np.ndarray:
    return np.array([[s.x, s.y, s.z, s.yaw] for s in steps]).reshape(-1, 4)


def _poses(plan: FootstepPlan) -> np.ndarray:
    return np.array([[s.x, s.y, s.yaw] for s in plan.steps]).reshape(-1, 3)


def collect_log(handles: DiagramHandles, result: dict) -> dict[str, np.ndarray]:
    """Time series from the loggers, planned/adjusted/touched-down feet and MPC records."""
    root = result["context"]
    log: dict[str, np.ndarray] = {}
    for name, logger in handles.loggers.items():
        if name in VIDEO_LOGS:
            continue
        data = logger.FindLog(root)
        log["mpc_t" if name in MPC_LOGS else "t"] = data.sample_times().copy()
        log[name] = data.data().T.copy()
    stats = WbcStats(log.pop("solver_stats").T)
    log["wbc_failures"], log["wbc_iterations"] = stats.failures, stats.iterations
    log["wbc_tick_s"] = stats.tick_s  # wall time: the only entry that differs between runs
    plan = handles.plan
    n = plan.num_steps
    touchdowns = handles.sequencer.contact_state(
        handles.sequencer.GetMyContextFromRoot(root)).touchdowns
    log["planned_feet"] = _feet_array(plan.steps)
    log["planned_sides"] = np.array([s.side for s in plan.steps], dtype="U5")
    log["initial_feet"] = _feet_array([plan.initial_left, plan.initial_right])
    log["touchdown_step"] = np.array([td.step_index for td in touchdowns], dtype=int)
    log["touchdown_time"] = np.array([td.time for td in touchdowns])
    log["touchdown_feet"] = np.array([[*td.position, td.yaw] for td in touchdowns]).reshape(-1, 4)
    log["touchdown_targets"] = _feet_array([td.target for td in touchdowns])
    log["actuator_names"] = np.array(handles.robot.actuator_names)
    log["steps_nominal"] = _poses(plan)
    log.setdefault("push_force", np.zeros((len(log["t"]), 3)))
    # what `drake-dcm render` replays: q at the video rate, the robot, terrain and push body
    # (m, rad; terrain rows: centre xyz, size xyz, yaw)
    video = handles.loggers["q_video"].FindLog(root)
    log["q_video_t"] = video.sample_times().copy()
    log["q_video"] = video.data()[:handles.robot.nq].T.copy()
    robot = handles.robot
    log["robot_model"] = np.array(robot.config.model_path)
    log["robot_pelvis_body"] = np.array(robot.config.pelvis_body)
    log["robot_com_height"] = np.array(robot.config.nominal_com_height)
    log["sole_size"] = np.array(_sole_size(robot))
    log["terrain_boxes"] = np.array([[*b.center, *b.size, b.yaw] for b in
                                     handles.scenario.plant.terrain]).reshape(-1, 7)
    push = handles.scenario.push
    log["push_body"] = np.array("" if push is None else push.body)
    log["push_point"] = np.array([0.0, 0.0, 0.0] if push is None else push.point, dtype=float)
    if handles.mpc is None:
        log["steps_adjusted"] = log["steps_nominal"][None]
        log["steps_final"] = log["steps_nominal"]
        log["mpc_t"] = np.zeros(0)
        log["mpc_stats"] = np.zeros((0, len(STATS)))
    else:
        mpc_context = handles.mpc.GetMyContextFromRoot(root)
        final = handles.mpc.GetOutputPort("mpc_stats").Eval(mpc_context)
        log["steps_adjusted"] = log["steps_adjusted"].reshape(-1, n, 3)
        log["steps_final"] = _poses(handles.mpc.GetOutputPort("adjusted_plan").Eval(mpc_context))
        log["mpc_t"], log["mpc_stats"] = close_update_log(log["mpc_t"], log["mpc_stats"],
                                                          result["t_end"], final)
    # one row per MPC update: the logged samples where the update count moved on
    stats = MpcStats(log["mpc_stats"].T)
    fresh = np.flatnonzero(np.diff(stats.updates, prepend=0.0) > 0)
    log["mpc_solve_ms"] = stats.solve_ms[fresh]
    log["mpc_status"] = stats.status[fresh].astype(int)
    return log


def write_log(handles: DiagramHandles, result: dict, out: Path) -> dict[str, np.ndarray]:
    """`log.npz` plus `signals.csv` (main signals) and `mpc.csv` (one row per update)."""
    log = collect_log(handles, result)
    np.savez(out / "log.npz", **log)
    header = ["t"] + [f"{name}_{axis}" for name in CSV_SIGNALS for axis in "xyz"]
    table = np.column_stack([log["t"], *(log[name] for name in CSV_SIGNALS)])
    np.savetxt(out / "signals.csv", table, delimiter=",", header=",".join(header), comments="",
               fmt="%.6g")
    stats = log["mpc_stats"]
    np.savetxt(out / "mpc.csv", np.column_stack([log["mpc_t"][:len(stats)], stats]),
               delimiter=",", header=",".join(["t", *STATS]), comments="", fmt="%.6g")
    return log


def _final_yaw(log: dict[str, np.ndarray]) -> float | None:
    """Mean yaw (rad) of the last touchdown of each foot."""
    yaws = []
    for side in SIDES:
        steps = [k for k, i in enumerate(log["touchdown_step"]) if log["planned_sides"][i] == side]
        if steps:
            yaws.append(log["touchdown_feet"][steps[-1], 3])
    if not yaws:
        return None
    return mean_yaw(yaws)


def nominal_dcm_reference(handles: DiagramHandles) -> DcmReference:
    """The run's nominal, pre-push reference: the nominal plan's reverse-time DCM and its
    omega(t), which the MPC keeps (it moves steps in x, y and yaw, never heights or timing)."""
    return nominal_reference(handles.plan, handles.scenario.reference, handles.duration,
                             plant_gravity(handles.plant))


@dc.dataclass(frozen=True)
class RunSummary:
    """What `summary.json` holds, one field per entry (world frame, SI units).

    "Taken" steps are those that touched down before the run ended (a fall or
    its end); "after the push" is from the push's start to the end of the run
    (None, or None entries, without a push). The DCM errors are 3-D norms; the
    measures from `capture_margins_m` on mean the same for every controller
    (defined in `drake_dcm.run_metrics`).
    """

    scenario: str
    #: whether the fall detector fired, when (s), and why ("" when it did not)
    fell: bool
    fall_time: float | None
    fall_reason: str | None
    #: s: when the run stopped, and the planned duration
    t_end: float
    duration: float
    steps_planned: int
    steps_taken: int
    #: m, per taken step: touched-down sole vs its target at touchdown, and the largest
    touchdown_errors_m: list[float]
    max_touchdown_error_m: float
    #: m, per taken step: touched-down sole vs the nominal plan's step
    touchdown_errors_vs_nominal_m: list[float]
    #: m: DCM vs the reference the tracker followed; the MPC re-plans that one from the
    #: measured DCM at every update, so for the MPC it is small by construction
    dcm_error_vs_tracker_m: ErrorStats
    #: m: DCM vs the nominal plan's pre-push reference, over the run and after the push
    dcm_error_vs_nominal_m: ErrorStats
    dcm_error_vs_nominal_after_push_m: ErrorStats
    #: m, per taken step: the DCM's distance inside the double-support polygon at touchdown
    #: (negative: outside), and the smallest of the steps touching down after the push
    capture_margins_m: list[float]
    capture_margin_after_push_min_m: float | None
    #: m: the DCM's largest distance outside the support polygon of the feet in contact
    dcm_outside_support_max_m: float | None
    dcm_outside_support_after_push_max_m: float | None
    #: m: the CoP's smallest distance inside the support polygon's edge (negative: outside)
    cop_margin_min_m: float | None
    cop_margin_after_push_min_m: float | None
    #: s: time after the push with the CoP within `EDGE_TOLERANCE` of the support's edge
    cop_at_edge_after_push_s: float | None
    #: rad/s: [min, max] of the reference's omega(t)
    omega_range_rad_s: list[float] | None
    #: m: the CoM's largest horizontal distance from where it started
    com_xy_drift_m: float
    wbc_failures: int
    mpc_enabled: bool
    #: MPC updates that acted on the run (at t < t_end), and the update times before t_end
    #: (equal when the MPC ran at every one)
    mpc_updates: int
    mpc_expected_updates: int
    mpc_failures: int
    #: status name -> number of updates
    mpc_status_counts: dict[str, int]
    #: ms: median, p99 and max solve time; None without updates
    mpc_solve_ms: dict[str, float] | None
    #: taken steps: target at touchdown minus nominal, in the world frame (dx, dy in m, dyaw
    #: in rad, + counter-clockwise) and in the stance foot's frame (forward, outward in m;
    #: outward is + away from the stance foot, toward the swing side, negative inward)
    step_adjustments: list[StepAdjustment]
    #: over the taken steps: the largest outward, inward, forward and backward adjustment
    #: (m, each >= 0) and the largest |dyaw| (rad)
    adjustment_extremes: AdjustmentExtremes
    #: rad: mean yaw of each foot's last touchdown
    final_yaw_rad: float | None
    #: force_N (N, world), start_s (s), duration_s (s), body, step, impulse_Ns (N s)
    push: dict | None
    #: simulated s per wall-clock s, and the wall-clock time (s)
    real_time_factor: float
    wall_time_s: float
    robot_model: str
    robot_mass_kg: float
    nq: int
    nv: int
    #: s
    control_period_s: float

    def to_dict(self) -> dict:
        """Plain JSON-ready values: nested dataclasses as dicts, NaN and inf as None."""
        return _finite(dc.asdict(self))

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"


def _finite(value):
    """`value` with numpy scalars as Python ones and non-finite floats as None, recursively."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _nanmin(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(x.min()) if len(x) else None


def _nanmax(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(x.max()) if len(x) else None


def taken_step_adjustments(plan: FootstepPlan, log: dict[str, np.ndarray]) -> list[StepAdjustment]:
    """The adjustment of each taken step: its target at touchdown vs the nominal step, in the
    frame of its nominal stance foot (`drake_dcm.run_metrics.StepAdjustment`)."""
    return [step_adjustment(int(i) + 1, plan.steps[i], plan.stance_foot(i), target[[0, 1, 3]])
            for i, target in zip(log["touchdown_step"], log["touchdown_targets"], strict=True)]


def summarize(handles: DiagramHandles, result: dict, log: dict[str, np.ndarray]) -> RunSummary:
    """The run's `RunSummary`: outcome, touchdowns, DCM errors and margins, MPC record, timing."""
    fall = result["fall"]
    t = log["t"]
    plan = handles.plan
    scenario = handles.scenario
    robot = handles.robot
    nominal = nominal_dcm_reference(handles)
    omega = np.atleast_1d(nominal.omega.sample(t).omega) if len(t) else np.zeros(0)
    dcm = log["dcm"]
    vs_tracker = np.linalg.norm(dcm - log["dcm_ref"], axis=1)
    vs_nominal = np.linalg.norm(dcm - nominal.sample_many(t).dcm, axis=1) if len(t) \
        else np.zeros(0)
    push = scenario.push
    push_start = push.start(plan) if push is not None else math.inf
    after = t >= push_start
    td_xy = log["touchdown_feet"][:, :2]
    td_err = np.linalg.norm(td_xy - log["touchdown_targets"][:, :2], axis=1)
    td_nominal = np.linalg.norm(td_xy - log["planned_feet"][log["touchdown_step"], :2], axis=1)
    sides = log["planned_sides"][log["touchdown_step"]]
    supports = support_polygons(t, log["contact"], log["initial_feet"], log["touchdown_time"],
                                sides, log["touchdown_feet"], robot.corners)
    outside = distance_outside(dcm, supports)
    cop_margin = margin_inside(log["cop"], supports)
    capture = capture_margins(t, dcm, log["initial_feet"], log["touchdown_time"], sides,
                              log["touchdown_feet"], robot.corners)
    adjustments = taken_step_adjustments(plan, log)
    com_xy = log["com"][:, :2]
    solve_ms = log["mpc_solve_ms"][np.isfinite(log["mpc_solve_ms"])]
    stats = MpcStats(log["mpc_stats"].T)
    dt = scenario.run.log_period
    return RunSummary(
        scenario=scenario.name,
        fell=fall.time is not None,
        fall_time=fall.time,
        fall_reason=fall.reason,
        t_end=float(result["t_end"]),
        duration=float(handles.duration),
        steps_planned=plan.num_steps,
        steps_taken=len(log["touchdown_step"]),
        touchdown_errors_m=[float(e) for e in td_err],
        max_touchdown_error_m=float(td_err.max()) if len(td_err) else 0.0,
        touchdown_errors_vs_nominal_m=[float(e) for e in td_nominal],
        dcm_error_vs_tracker_m=error_stats(vs_tracker),
        dcm_error_vs_nominal_m=error_stats(vs_nominal),
        dcm_error_vs_nominal_after_push_m=error_stats(vs_nominal, after),
        capture_margins_m=[float(m) for m in capture],
        capture_margin_after_push_min_m=_nanmin(capture[log["touchdown_time"] >= push_start]),
        dcm_outside_support_max_m=_nanmax(outside),
        dcm_outside_support_after_push_max_m=_nanmax(outside[after]),
        cop_margin_min_m=_nanmin(cop_margin),
        cop_margin_after_push_min_m=_nanmin(cop_margin[after]),
        cop_at_edge_after_push_s=float(np.sum(cop_margin[after] < EDGE_TOLERANCE) * dt)
        if push is not None else None,
        omega_range_rad_s=[float(omega.min()), float(omega.max())] if len(omega) else None,
        com_xy_drift_m=float(np.linalg.norm(com_xy - com_xy[0], axis=1).max())
        if len(com_xy) else 0.0,
        wbc_failures=int(log["wbc_failures"][-1]) if len(t) else 0,
        mpc_enabled=handles.mpc is not None,
        mpc_updates=int(stats.updates[-1]) if len(stats.updates) else 0,
        mpc_expected_updates=expected_updates(result["t_end"], scenario.mpc.update_period)
        if handles.mpc is not None else 0,
        mpc_failures=int(stats.failures[-1]) if len(stats.failures) else 0,
        mpc_status_counts={name: int(np.sum(log["mpc_status"] == code))
                           for name, code in STATUS_CODES.items()
                           if np.any(log["mpc_status"] == code)},
        mpc_solve_ms={"median": float(np.median(solve_ms)),
                      "p99": float(np.percentile(solve_ms, 99)),
                      "max": float(np.max(solve_ms))} if len(solve_ms) else None,
        step_adjustments=adjustments,
        adjustment_extremes=adjustment_extremes(adjustments),
        final_yaw_rad=_final_yaw(log),
        push=None if push is None else {
            "force_N": list(push.force), "start_s": push_start,
            "duration_s": push.duration, "body": push.body, "step": push.step,
            "impulse_Ns": push.impulse},
        real_time_factor=float(result["t_end"] / result["wall_time"]),
        wall_time_s=float(result["wall_time"]),
        robot_model=robot.config.model_path,
        robot_mass_kg=float(robot.mass),
        nq=robot.nq,
        nv=robot.nv,
        control_period_s=scenario.control.period,
    )


def push_label(push) -> str:
    """Legend text of a push: its force (N, world) with the horizontal magnitude and heading
    (deg, 0 = +x, 90 = +y) and its duration (s)."""
    fx, fy, fz = push.force
    text = f"push {math.hypot(fx, fy):.0f} N at {math.degrees(math.atan2(fy, fx)):.0f} deg"
    if fz:
        text += f", {fz:+.0f} N in z"
    return f"{text}, {push.duration:g} s"


def write_figures(handles: DiagramHandles, log: dict[str, np.ndarray], out: Path) -> list[Path]:
    """dcm.png (Figs. 7-10 style: DCM estimated vs desired and vs the nominal pre-push plan,
    VRP, CoP, the push, and a panel of DCM errors), footsteps.png (initial stance, nominal vs
    adjusted vs touched-down feet, DCM and CoM paths, the push) and com.png (CoM, the push,
    and the reference's omega(t) unless it is constant)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from drake_dcm.plotting import draw_footsteps

    t = log["t"]
    pushed = np.linalg.norm(log["push_force"], axis=1) > 0
    push = handles.scenario.push
    label = push_label(push) if push is not None else "push"
    name = handles.scenario.name
    nominal = nominal_dcm_reference(handles)
    nominal_dcm = nominal.sample_many(t).dcm if len(t) else np.zeros((0, 3))

    def mark_push(ax, with_label: bool) -> None:
        if pushed.any():
            ax.axvspan(t[pushed][0], t[pushed][-1], color="orange", alpha=0.3,
                       label=label if with_label else None)

    paths = []
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True,
                             gridspec_kw={"height_ratios": [2, 2, 1.3]})
    for k, ax in enumerate(axes[:2]):
        ax.plot(t, nominal_dcm[:, k], color="0.55", ls=":", lw=1.2, label="DCM nominal (pre-push)")
        ax.plot(t, log["dcm_ref"][:, k], color="m", lw=3.5, alpha=0.35,
                label="DCM desired (tracker)")
        ax.plot(t, log["dcm"][:, k], "b", lw=1.0, label="DCM estimated")
        ax.plot(t, log["vrp_cmd"][:, k], "g", lw=0.8, alpha=0.7, label="VRP commanded")
        ax.plot(t, log["cop"][:, k], "r", lw=0.6, alpha=0.6, label="CoP (WBC)")
        mark_push(ax, k == 0)
        ax.set_ylabel(f"{'xy'[k]} (m)")
    error = axes[2]
    error.semilogy(t, 1e3 * np.linalg.norm(log["dcm"] - log["dcm_ref"], axis=1), "m", lw=0.8,
                   label="|DCM - desired|")
    error.semilogy(t, 1e3 * np.linalg.norm(log["dcm"] - nominal_dcm, axis=1), color="0.3",
                   ls=":", lw=1.2, label="|DCM - nominal|")
    error.set_ylim(bottom=0.1)
    mark_push(error, False)
    error.set_ylabel("DCM error (mm, log)")
    error.legend(loc="upper left", fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8, ncol=2)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"{name}: DCM tracking" + (" with the MPC" if handles.mpc else
                                            ", fixed footsteps"))
    paths.append(_save(fig, out / "dcm.png"))

    omega = np.atleast_1d(nominal.omega.sample(t).omega) if len(t) else np.zeros(0)
    varies = len(omega) and np.ptp(omega) > 1e-6
    fig, axes = plt.subplots(4 if varies else 3, 1, figsize=(9, 9 if varies else 7),
                             sharex=True)
    for k, ax in enumerate(axes[:3]):
        ax.plot(t, log["com"][:, k], "b")
        ax.set_ylabel(f"CoM {'xyz'[k]} (m)")
        mark_push(ax, k == 0)
    if pushed.any():
        axes[0].legend(loc="best", fontsize=8)
    if varies:
        axes[3].plot(t, omega, "k")
        axes[3].set_ylabel("omega (rad/s)")
        axes[3].ticklabel_format(axis="y", useOffset=False)
        axes[3].set_title(f"reference omega(t): {omega.min():.4f} to {omega.max():.4f} rad/s",
                          fontsize=9)
        title = f"{name}: centre of mass and the reference's omega(t)"
    else:
        constant = f"{omega[0]:.3f} rad/s" if len(omega) else "-"
        title = f"{name}: centre of mass (reference omega constant, {constant})"
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(title)
    paths.append(_save(fig, out / "com.png"))

    fig, ax = plt.subplots(figsize=(12, 4.5))
    length, width = _sole_size(handles.robot)
    plan = handles.plan
    size = {"length": length, "width": width}
    for k, box in enumerate(handles.scenario.plant.terrain):
        ax.fill(*_footprint(box).T, color="0.5", alpha=0.15,
                label="terrain boxes" if k == 0 else None)
        ax.annotate(f"{box.top:g} m", _footprint(box)[1], fontsize=7, color="0.4",
                    va="top", ha="right")
    draw_footsteps(ax, [plan.initial_left, plan.initial_right], color="0.5",
                   label="initial stance", **size)
    draw_footsteps(ax, plan.steps, color="r", linestyle="--", label="nominal", **size)
    final = [s.moved(*row) for s, row in zip(plan.steps, log["steps_final"], strict=True)]
    if handles.mpc is not None:
        draw_footsteps(ax, final, color="k", label="adjusted (MPC)", **size)
    touched = [Footstep(plan.steps[i].side, *f) for i, f in
               zip(log["touchdown_step"], log["touchdown_feet"], strict=True)]
    draw_footsteps(ax, touched, color="b", linestyle=":", label="touched down", **size)
    ax.plot(log["dcm_ref"][:, 0], log["dcm_ref"][:, 1], color="m", lw=3.0, alpha=0.35,
            label="DCM desired (tracker)")
    ax.plot(log["dcm"][:, 0], log["dcm"][:, 1], "b", lw=0.8, label="DCM estimated")
    ax.plot(log["com"][:, 0], log["com"][:, 1], "g", lw=0.8, label="CoM")
    if pushed.any():
        k = np.flatnonzero(pushed)[0]
        f = log["push_force"][k, :2] / 1000.0  # 1 m per kN
        ax.annotate("", xy=log["com"][k, :2] + f, xytext=log["com"][k, :2],
                    arrowprops={"arrowstyle": "->", "color": "orange", "lw": 2})
        ax.plot([], [], color="orange", lw=2, label=f"{label} (arrow 1 m per kN)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax.set_title(f"{name}: footsteps")
    paths.append(_save(fig, out / "footsteps.png"))
    return paths


def _footprint(box) -> np.ndarray:
    """Corners (4, 2) of a terrain box's footprint (m, world)."""
    half = 0.5 * np.array(box.size[:2])
    local = half * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    return np.asarray(box.center[:2]) + local @ rot2(box.yaw).T


def _sole_size(robot) -> tuple[float, float]:
    corners = robot.corners[Side.LEFT]
    return float(np.ptp(corners[:, 0])), float(np.ptp(corners[:, 1]))


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path
