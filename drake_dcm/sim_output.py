"""What a simulation run writes: `log.npz`, the summary dict, and PNG figures (issue 4 s. 6)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_dcm.footsteps import Footstep


def _feet_array(steps: list[Footstep]) -> np.ndarray:
    return np.array([[s.x, s.y, s.z, s.yaw] for s in steps]).reshape(-1, 4)


def collect_log(handles, result) -> dict[str, np.ndarray]:
    """Time series from the loggers, plus planned and touched-down feet."""
    root = result["context"]
    log: dict[str, np.ndarray] = {}
    for name, logger in handles.loggers.items():
        data = logger.FindLog(root)
        log["t"] = data.sample_times().copy()
        log[name] = data.data().T.copy()
    stats = log.pop("solver_stats")
    log["wbc_failures"], log["wbc_iterations"] = stats[:, 0], stats[:, 1]
    log["wbc_tick_s"] = stats[:, 2]  # wall time: the only entry that differs between runs
    plan = handles.plan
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
    return log


def write_log(handles, result, path: Path) -> dict[str, np.ndarray]:
    log = collect_log(handles, result)
    np.savez(path, **log)
    return log


def summarize(handles, result, log: dict[str, np.ndarray]) -> dict:
    """summary.json: outcome, touchdown errors (m, horizontal), DCM errors (m, 3-D), timing."""
    fall = result["fall"]
    t = log["t"]
    error = np.linalg.norm(log["dcm"] - log["dcm_ref"], axis=1) if len(t) else np.zeros(0)
    td_err = np.linalg.norm(log["touchdown_feet"][:, :2] - log["touchdown_targets"][:, :2],
                            axis=1)
    com_xy = log["com"][:, :2]
    robot = handles.robot
    return {
        "scenario": handles.scenario.name,
        "fell": fall.time is not None,
        "fall_time": fall.time,
        "fall_reason": fall.reason,
        "t_end": float(result["t_end"]),
        "duration": float(handles.duration),
        "steps_planned": handles.plan.num_steps,
        "steps_taken": len(log["touchdown_step"]),
        "touchdown_errors_m": [float(e) for e in td_err],
        "max_touchdown_error_m": float(td_err.max()) if len(td_err) else 0.0,
        "max_dcm_error_m": float(error.max()) if len(error) else 0.0,
        "rms_dcm_error_m": float(np.sqrt(np.mean(error**2))) if len(error) else 0.0,
        "com_xy_drift_m": float(np.linalg.norm(com_xy - com_xy[0], axis=1).max())
        if len(com_xy) else 0.0,
        "wbc_failures": int(log["wbc_failures"][-1]) if len(t) else 0,
        "real_time_factor": float(result["t_end"] / result["wall_time"]),
        "wall_time_s": float(result["wall_time"]),
        "robot_mass_kg": float(robot.mass),
        "nq": robot.nq,
        "nv": robot.nv,
        "control_period_s": handles.scenario.control.period,
    }


def write_figures(handles, log: dict[str, np.ndarray], out: Path) -> list[Path]:
    """dcm.png (estimated vs desired DCM, commanded VRP, CoP), com.png and footsteps.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = log["t"]
    paths = []
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(t, log["dcm_ref"][:, k], "k--", label="DCM desired")
        ax.plot(t, log["dcm"][:, k], "b", label="DCM estimated")
        ax.plot(t, log["vrp_cmd"][:, k], "g", lw=0.8, alpha=0.7, label="VRP commanded")
        ax.plot(t, log["cop"][:, k], "r", lw=0.6, alpha=0.6, label="CoP (WBC)")
        ax.set_ylabel(f"{'xy'[k]} (m)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"{handles.scenario.name}: DCM tracking")
    paths.append(_save(fig, out / "dcm.png"))

    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(t, log["com"][:, k], "b")
        ax.set_ylabel(f"CoM {'xyz'[k]} (m)")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"{handles.scenario.name}: centre of mass")
    paths.append(_save(fig, out / "com.png"))

    fig, ax = plt.subplots(figsize=(9, 5))
    length, width = _sole_size(handles.robot)
    for feet, style, label in ((np.vstack([log["initial_feet"], log["planned_feet"]]), "k--",
                                "planned"), (log["touchdown_feet"], "b-", "touched down")):
        for i, foot in enumerate(feet):
            _draw_foot(ax, foot, length, width, style, label if i == 0 else None)
    ax.plot(log["dcm"][:, 0], log["dcm"][:, 1], "b", lw=0.8, label="DCM")
    ax.plot(log["dcm_ref"][:, 0], log["dcm_ref"][:, 1], "k:", lw=0.8, label="DCM desired")
    ax.plot(log["com"][:, 0], log["com"][:, 1], "g", lw=0.8, label="CoM")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{handles.scenario.name}: footsteps")
    paths.append(_save(fig, out / "footsteps.png"))
    return paths


def _sole_size(robot) -> tuple[float, float]:
    corners = robot.corners["left"]
    return float(np.ptp(corners[:, 0])), float(np.ptp(corners[:, 1]))


def _draw_foot(ax, foot: np.ndarray, length: float, width: float, style: str,
               label: str | None) -> None:
    x, y, _, yaw = foot
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1], [1, 1]]) * [length / 2, width / 2]
    world = local @ np.array([[c, s], [-s, c]]) + [x, y]
    ax.plot(world[:, 0], world[:, 1], style, lw=1.0, label=label)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
