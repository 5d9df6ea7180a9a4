"""Robot configuration: which model to load and the names the controller needs."""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

from drake_dcm.validation import ConfigError, check_choice, check_positive, check_range

REPO_ROOT = Path(__file__).resolve().parents[2]


@dc.dataclass
class RobotConfig:
    """A humanoid model and the names of its key bodies and frames.

    `model_path` is absolute or relative to the repository root. Feet are the
    bodies carrying the sole contact spheres; `sole_frames` are frames on
    them at the sole centre (bottom face), the pose a `Footstep` refers to.
    `nominal_joints` seeds the nominal posture (rad); joints not listed start
    at 0. The nominal posture puts the CoM `nominal_com_height` (m) above the
    midpoint of feet placed `nominal_step_width` (m) apart.
    """

    model_path: str = "models/humanoid.sdf"
    pelvis_body: str = "pelvis"
    torso_body: str = "torso"
    left_foot_body: str = "l_ankle_roll_link"
    right_foot_body: str = "r_ankle_roll_link"
    left_sole_frame: str = "l_sole"
    right_sole_frame: str = "r_sole"
    knee_joints: list[str] = dc.field(default_factory=lambda: ["l_knee", "r_knee"])
    nominal_com_height: float = 0.925
    nominal_step_width: float = 0.25
    nominal_joints: dict[str, float] = dc.field(default_factory=lambda: {
        "l_hip_pitch": -0.3, "r_hip_pitch": -0.3, "l_knee": 0.6, "r_knee": 0.6,
        "l_ankle_pitch": -0.3, "r_ankle_pitch": -0.3,
        "l_shoulder_roll": 0.15, "r_shoulder_roll": -0.15,
        "l_elbow": -0.4, "r_elbow": -0.4,
    })
    fall_pelvis_height: float = 0.6

    def validate(self, name: str = "robot") -> None:
        if not self.resolved_model_path().is_file():
            raise ConfigError(f"{name}.model_path = {self.model_path!r}: file not found")
        check_range(f"{name}.nominal_com_height", self.nominal_com_height, 0.3, 2.0, unit="m")
        check_range(f"{name}.nominal_step_width", self.nominal_step_width, 0.05, 0.6, unit="m")
        check_positive(f"{name}.fall_pelvis_height", self.fall_pelvis_height, "m")
        for field in ("pelvis_body", "torso_body", "left_foot_body", "right_foot_body",
                      "left_sole_frame", "right_sole_frame"):
            if not getattr(self, field):
                raise ConfigError(f"{name}.{field}: must be a non-empty name")
        for joint, value in self.nominal_joints.items():
            check_range(f"{name}.nominal_joints[{joint}]", value, -3.2, 3.2, unit="rad")

    def resolved_model_path(self) -> Path:
        path = Path(self.model_path)
        return path if path.is_absolute() else REPO_ROOT / path

    def foot_body(self, side: str) -> str:
        check_choice("side", side, ("left", "right"))
        return self.left_foot_body if side == "left" else self.right_foot_body

    def sole_frame(self, side: str) -> str:
        check_choice("side", side, ("left", "right"))
        return self.left_sole_frame if side == "left" else self.right_sole_frame
