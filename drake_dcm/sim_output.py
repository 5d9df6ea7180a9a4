"""What a simulation run writes: `log.npz`, CSVs, the summary dict and PNG figures.

Issue 4 section 6 and issue 5 section 3. Frames: world; step adjustments are
given in the frame of the preceding stance foot with +y outward (away from it).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from drake_dcm.footsteps import Footstep, FootstepPlan, rot2, side_sign
from drake_dcm.systems.dcm_mpc import STATS, STATUS_CODES

MPC_LOGS = ("steps_adjusted", "mpc_stats")  # logged once per MPC update, on their own clock
VIDEO_LOGS = ("q_video",)  # logged at run.video_period, on their own clock
CSV_SIGNALS = ("com", "dcm", "dcm_ref", "vrp_cmd", "cop", "ldot_d", "push_force")


def _feet_array(steps: list[Footstep]) -> np.ndarray:
    return np.array([[s.x, s.y, s.z, s.yaw] for s in steps]).reshape(-1, 4)


def _poses(plan: FootstepPlan) -> np.ndarray:
    return np.array([[s.x, s.y, s.yaw] for s in plan.steps]).reshape(-1, 3)


def collect_log(handles, result) -> dict[str, np.ndarray]:
    """Time series from the loggers, planned/adjusted/touched-down feet and MPC records."""
    root = result["context"]
    log: dict[str, np.ndarray] = {}
    for name, logger in handles.loggers.items():
        if name in VIDEO_LOGS:
            continue
        data = logger.FindLog(root)
        log["mpc_t" if name in MPC_LOGS else "t"] = data.sample_times().copy()
        log[name] = data.data().T.copy()
    stats = log.pop("solver_stats")
    log["wbc_failures"], log["wbc_iterations"] = stats[:, 0], stats[:, 1]
    log["wbc_tick_s"] = stats[:, 2]  # wall time: the only entry that differs between runs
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
        log["mpc_stats"] = np.vstack([log["mpc_stats"], final])
        log["mpc_t"] = np.append(log["mpc_t"], result["t_end"])
    # one row per MPC update: the logged samples where the update count moved on
    stats = log["mpc_stats"]
    fresh = np.flatnonzero(np.diff(stats[:, 0], prepend=0.0) > 0) if len(stats) else []
    log["mpc_solve_ms"] = stats[fresh, STATS.index("solve_ms")] if len(stats) else np.zeros(0)
    log["mpc_status"] = stats[fresh, STATS.index("status")].astype(int) if len(stats) \
        else np.zeros(0, dtype=int)
    return log


def write_log(handles, result, out: Path) -> dict[str, np.ndarray]:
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


def step_adjustments(plan: FootstepPlan, final: np.ndarray) -> list[dict[str, float]]:
    """Adjusted minus nominal step, per step: {dx, dy, dyaw} in the preceding stance foot's
    frame (as executed), +dx forward and +dy outward, away from the stance foot."""
    executed = plan.with_steps([s.moved(*row) for s, row in zip(plan.steps, final, strict=True)])
    out = []
    for i, step in enumerate(plan.steps):
        stance = executed.stance_foot(i)
        d = rot2(stance.yaw).T @ (final[i, :2] - np.array([step.x, step.y]))
        out.append({"dx": float(d[0]), "dy": float(side_sign(step.side) * d[1]),
                    "dyaw": float(final[i, 2] - step.yaw)})
    return out


def _final_yaw(log: dict[str, np.ndarray]) -> float | None:
    """Mean yaw (rad) of the last touchdown of each foot."""
    yaws = []
    for side in ("left", "right"):
        steps = [k for k, i in enumerate(log["touchdown_step"]) if log["planned_sides"][i] == side]
        if steps:
            yaws.append(log["touchdown_feet"][steps[-1], 3])
    if not yaws:
        return None
    return float(math.atan2(np.mean(np.sin(yaws)), np.mean(np.cos(yaws))))


def reference_omega(handles, t: np.ndarray) -> np.ndarray:
    """omega(t) (rad/s) of the run's reference at the times t: the nominal plan's, which the
    MPC keeps (it moves steps in x, y and yaw, never their heights or timing)."""
    from drake_dcm.simulation import nominal_reference

    omega = nominal_reference(handles.scenario, handles.plan, handles.duration).omega
    return np.atleast_1d(omega.sample(t).omega)


def summarize(handles, result, log: dict[str, np.ndarray]) -> dict:
    """summary.json: outcome, touchdown and DCM errors (m), omega range, MPC record, timing."""
    fall = result["fall"]
    t = log["t"]
    omega = reference_omega(handles, t) if len(t) else np.zeros(0)
    error = np.linalg.norm(log["dcm"] - log["dcm_ref"], axis=1) if len(t) else np.zeros(0)
    td_xy = log["touchdown_feet"][:, :2]
    td_err = np.linalg.norm(td_xy - log["touchdown_targets"][:, :2], axis=1)
    vs_nominal = np.linalg.norm(td_xy - log["planned_feet"][log["touchdown_step"], :2], axis=1)
    com_xy = log["com"][:, :2]
    robot = handles.robot
    scenario = handles.scenario
    adjustments = step_adjustments(handles.plan, log["steps_final"])
    solve_ms = log["mpc_solve_ms"][np.isfinite(log["mpc_solve_ms"])]
    stats = log["mpc_stats"]
    period = scenario.mpc.update_period
    push = scenario.push
    return {
        "scenario": scenario.name,
        "fell": fall.time is not None,
        "fall_time": fall.time,
        "fall_reason": fall.reason,
        "t_end": float(result["t_end"]),
        "duration": float(handles.duration),
        "steps_planned": handles.plan.num_steps,
        "steps_taken": len(log["touchdown_step"]),
        "touchdown_errors_m": [float(e) for e in td_err],
        "max_touchdown_error_m": float(td_err.max()) if len(td_err) else 0.0,
        "touchdown_errors_vs_nominal_m": [float(e) for e in vs_nominal],
        "max_dcm_error_m": float(error.max()) if len(error) else 0.0,
        "rms_dcm_error_m": float(np.sqrt(np.mean(error**2))) if len(error) else 0.0,
        "omega_range_rad_s": [float(omega.min()), float(omega.max())] if len(omega) else None,
        "com_xy_drift_m": float(np.linalg.norm(com_xy - com_xy[0], axis=1).max())
        if len(com_xy) else 0.0,
        "wbc_failures": int(log["wbc_failures"][-1]) if len(t) else 0,
        "mpc_enabled": handles.mpc is not None,
        "mpc_updates": int(stats[-1, 0]) if len(stats) else 0,
        "mpc_expected_updates": math.ceil(result["t_end"] / period - 1e-9)
        if handles.mpc is not None else 0,
        "mpc_failures": int(stats[-1, 1]) if len(stats) else 0,
        "mpc_status_counts": {name: int(np.sum(log["mpc_status"] == code))
                              for name, code in STATUS_CODES.items()
                              if np.any(log["mpc_status"] == code)},
        "mpc_solve_ms": {"median": float(np.median(solve_ms)),
                         "p99": float(np.percentile(solve_ms, 99)),
                         "max": float(np.max(solve_ms))} if len(solve_ms) else None,
        "step_adjustments": adjustments,
        "max_outward_adjust_m": max(a["dy"] for a in adjustments) if adjustments else 0.0,
        "max_forward_adjust_m": max(a["dx"] for a in adjustments) if adjustments else 0.0,
        "final_yaw_rad": _final_yaw(log),
        "push": None if push is None else {
            "force_N": list(push.force), "start_s": push.start(handles.plan),
            "duration_s": push.duration, "body": push.body, "step": push.step,
            "impulse_Ns": push.impulse},
        "real_time_factor": float(result["t_end"] / result["wall_time"]),
        "wall_time_s": float(result["wall_time"]),
        "robot_model": robot.config.model_path,
        "robot_mass_kg": float(robot.mass),
        "nq": robot.nq,
        "nv": robot.nv,
        "control_period_s": scenario.control.period,
    }


def write_figures(handles, log: dict[str, np.ndarray], out: Path) -> list[Path]:
    """dcm.png (Figs. 7-10 style: DCM estimated vs desired, VRP, CoP, the push interval),
    footsteps.png (nominal vs adjusted vs touched-down feet) and com.png (CoM and omega)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from drake_dcm.plotting import draw_footsteps

    t = log["t"]
    pushed = np.linalg.norm(log["push_force"], axis=1) > 0
    name = handles.scenario.name
    paths = []
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(t, log["dcm_ref"][:, k], "k--", label="DCM desired")
        ax.plot(t, log["dcm"][:, k], "b", label="DCM estimated")
        ax.plot(t, log["vrp_cmd"][:, k], "g", lw=0.8, alpha=0.7, label="VRP commanded")
        ax.plot(t, log["cop"][:, k], "r", lw=0.6, alpha=0.6, label="CoP (WBC)")
        if pushed.any():
            ax.axvspan(t[pushed][0], t[pushed][-1], color="orange", alpha=0.3,
                       label="push" if k == 0 else None)
        ax.set_ylabel(f"{'xy'[k]} (m)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"{name}: DCM tracking" + (" with the MPC" if handles.mpc else ""))
    paths.append(_save(fig, out / "dcm.png"))

    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for k, ax in enumerate(axes[:3]):
        ax.plot(t, log["com"][:, k], "b")
        ax.set_ylabel(f"CoM {'xyz'[k]} (m)")
    axes[3].plot(t, reference_omega(handles, t), "k")
    axes[3].set_ylabel("omega (rad/s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"{name}: centre of mass and the reference's omega(t)")
    paths.append(_save(fig, out / "com.png"))

    fig, ax = plt.subplots(figsize=(10, 5))
    length, width = _sole_size(handles.robot)
    plan = handles.plan
    size = {"length": length, "width": width}
    for k, box in enumerate(handles.scenario.plant.terrain):
        ax.fill(*_footprint(box).T, color="0.5", alpha=0.15,
                label="terrain boxes" if k == 0 else None)
        ax.annotate(f"{box.top:g} m", _footprint(box)[1], fontsize=7, color="0.4",
                    va="top", ha="right")
    draw_footsteps(ax, [plan.initial_left, plan.initial_right], color="0.5", **size)
    draw_footsteps(ax, plan.steps, color="r", linestyle="--", label="nominal", **size)
    final = [s.moved(*row) for s, row in zip(plan.steps, log["steps_final"], strict=True)]
    if handles.mpc is not None:
        draw_footsteps(ax, final, color="k", label="adjusted (MPC)", **size)
    touched = [Footstep(plan.steps[i].side, *f) for i, f in
               zip(log["touchdown_step"], log["touchdown_feet"], strict=True)]
    draw_footsteps(ax, touched, color="b", linestyle=":", label="touched down", **size)
    ax.plot(log["dcm"][:, 0], log["dcm"][:, 1], "b", lw=0.8, label="DCM")
    ax.plot(log["dcm_ref"][:, 0], log["dcm_ref"][:, 1], "k:", lw=0.8, label="DCM desired")
    ax.plot(log["com"][:, 0], log["com"][:, 1], "g", lw=0.8, label="CoM")
    if pushed.any():
        k = np.flatnonzero(pushed)[0]
        f = log["push_force"][k, :2] / 1000.0  # 1 m per kN
        ax.annotate("", xy=log["com"][k, :2] + f, xytext=log["com"][k, :2],
                    arrowprops={"arrowstyle": "->", "color": "orange", "lw": 2})
        ax.plot([], [], color="orange", lw=2, label="push (1 m per kN)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{name}: footsteps")
    paths.append(_save(fig, out / "footsteps.png"))
    return paths


def _footprint(box) -> np.ndarray:
    """Corners (4, 2) of a terrain box's footprint (m, world)."""
    half = 0.5 * np.array(box.size[:2])
    local = half * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    return np.asarray(box.center[:2]) + local @ rot2(box.yaw).T


def _sole_size(robot) -> tuple[float, float]:
    corners = robot.corners["left"]
    return float(np.ptp(corners[:, 0])), float(np.ptp(corners[:, 1]))


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
