"""Robot configuration: which model to load, the names the controller needs, nominal values.

Everything about the robot that the model file does not say lives here; the
rest (mass, joint and effort limits, sole corners) is read from the model.
The defaults are those of `models/humanoid.sdf`; `models/small_humanoid.yaml`
is the configuration of the second robot.
"""

from __future__ import annotations

import dataclasses as dc
import functools
from pathlib import Path

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_dcm.geometry import SIDES, Side
from drake_dcm.reachability import ReachabilityConfig
from drake_dcm.validation import ConfigError, check_choice, check_range, show
from drake_dcm.yaml_input import check_path_text, load_yaml

REPO_ROOT = Path(__file__).resolve().parents[2]

_BODY_FIELDS = ("pelvis_body", "torso_body", "left_foot_body", "right_foot_body")
_FRAME_FIELDS = ("left_sole_frame", "right_sole_frame")


@dc.dataclass
class RobotConfig:
    """A humanoid model, the names of its key bodies, frames and joints, and nominal values.

    `model_path` is absolute or relative to the repository root. Feet are the
    bodies carrying the sole contact spheres; `sole_frames` are frames on
    them at the sole centre (bottom face), the pose a `Footstep` refers to.
    `nominal_joints` seeds the nominal posture (rad); joints not listed start
    at 0. The nominal posture puts the CoM `nominal_com_height` (m) above the
    midpoint of feet placed `nominal_step_width` (m) apart. The robot has
    fallen when its pelvis is less than `fall_pelvis_height` (m) above the
    feet. `reachability` is where a left step can land in the frame of the
    right foot (m, rad; right steps mirror it): the largest region the MPC's
    `mpc.reachability` may use and the nominal footsteps may ask for.
    `gyration_radius` (m) normalises the whole-body controller's angular
    momentum task (rates divided by m r^2, about the centroidal inertia).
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
    reachability: ReachabilityConfig = dc.field(default_factory=ReachabilityConfig)
    gyration_radius: float = 0.3

    def validate(self, name: str = "robot") -> None:
        """Ranges of the values, then the names and seeds against the model file."""
        check_path_text(f"{name}.model_path", self.model_path)
        if not self.resolved_model_path().is_file():
            raise ConfigError(f"{name}.model_path = {self.model_path!r}: file not found")
        check_range(f"{name}.nominal_com_height", self.nominal_com_height, 0.3, 2.0, unit="m")
        check_range(f"{name}.nominal_step_width", self.nominal_step_width, 0.05, 0.6, unit="m")
        check_range(f"{name}.fall_pelvis_height", self.fall_pelvis_height, 0.0,
                    self.nominal_com_height, lo_open=True, hi_open=True, unit="m")
        check_range(f"{name}.gyration_radius", self.gyration_radius, 0.05, 1.0, unit="m")
        reach = self.reachability
        reach.validate(f"{name}.reachability")
        check_range(f"{name}.reachability.x_min", reach.x_min, -1.0, 0.0, unit="m")
        check_range(f"{name}.reachability.x_max", reach.x_max, 0.0, 1.0, unit="m")
        if not reach.y_min <= self.nominal_step_width <= reach.y_max:
            raise ConfigError(f"{name}.nominal_step_width = {self.nominal_step_width} m: must be "
                              f"in {name}.reachability's [y_min, y_max] = [{reach.y_min:g}, "
                              f"{reach.y_max:g}] m")
        for field in (*_BODY_FIELDS, *_FRAME_FIELDS):
            if not getattr(self, field):
                raise ConfigError(f"{name}.{field}: must be a non-empty name")
        for joint, value in self.nominal_joints.items():
            check_range(f"{name}.nominal_joints[{joint}]", value, -3.2, 3.2, unit="rad")
        self._validate_names(name)

    def _validate_names(self, name: str) -> None:
        """Every name must be in the model, each sole frame on its foot, seeds within limits."""
        model = model_contents(self.resolved_model_path())
        where = f"in {self.model_path}"
        for field in _BODY_FIELDS:
            body = getattr(self, field)
            if body not in model.bodies:
                raise ConfigError(f"{name}.{field} = {body!r}: no body of that name {where} "
                                  f"(bodies: {', '.join(sorted(model.bodies))})")
        if self.pelvis_body not in model.floating:
            raise ConfigError(f"{name}.pelvis_body = {self.pelvis_body!r}: must be the model's "
                              f"floating base body ({', '.join(sorted(model.floating)) or 'none'} "
                              f"{where})")
        if self.left_foot_body == self.right_foot_body:
            raise ConfigError(f"{name}.right_foot_body = {self.right_foot_body!r}: must differ "
                              f"from {name}.left_foot_body")
        for side in SIDES:
            frame, foot = self.sole_frame(side), self.foot_body(side)
            if frame not in model.frames:
                raise ConfigError(f"{name}.{side}_sole_frame = {frame!r}: no frame of that name "
                                  f"{where}")
            if model.frames[frame] != foot:
                raise ConfigError(f"{name}.{side}_sole_frame = {frame!r}: is on body "
                                  f"{model.frames[frame]!r}, must be on {name}.{side}_foot_body "
                                  f"({foot!r})")
        joints = [(f"{name}.knee_joints[{i}]", joint) for i, joint in enumerate(self.knee_joints)]
        joints += [(f"{name}.nominal_joints[{joint}]", joint) for joint in self.nominal_joints]
        for field, joint in joints:
            if joint not in model.joints:
                raise ConfigError(f"{field}: no 1-DoF joint named {joint!r} {where} "
                                  f"(joints: {', '.join(sorted(model.joints))})")
        for joint, value in self.nominal_joints.items():
            lo, hi = model.joints[joint]
            if not lo <= value <= hi:
                raise ConfigError(f"{name}.nominal_joints[{joint}] = {value} rad: must be within "
                                  f"the joint's limits [{lo:g}, {hi:g}] rad")

    def resolved_model_path(self) -> Path:
        return resolve_path(self.model_path)

    def foot_body(self, side: str) -> str:
        check_choice("side", side, SIDES)
        return self.left_foot_body if side == Side.LEFT else self.right_foot_body

    def sole_frame(self, side: str) -> str:
        check_choice("side", side, SIDES)
        return self.left_sole_frame if side == Side.LEFT else self.right_sole_frame


def resolve_path(path: str | Path) -> Path:
    """A path as given if absolute, else relative to the repository root."""
    path = Path(path)
    return path if path.is_absolute() else REPO_ROOT / path


def load_robot_config(path: str | Path) -> RobotConfig:
    """A `RobotConfig` YAML file (absolute or relative to the repository root), validated."""
    resolved = resolve_path(check_path_text("robot", str(path)))
    if resolved.is_dir():
        raise ConfigError(f"robot = {show(str(path))}: is a directory, must be a robot YAML file")
    if not resolved.is_file():
        raise ConfigError(f"robot = {show(str(path))}: file not found (a path absolute or "
                          "relative to the repository root, or a robot section)")
    return load_yaml(RobotConfig, resolved)


@dc.dataclass(frozen=True)
class ModelContents:
    """What a model file offers to be named: bodies, the floating base bodies, frames (-> the
    body each is on) and 1-DoF joints (-> their position limits, rad)."""

    bodies: frozenset[str]
    floating: frozenset[str]
    frames: dict[str, str]
    joints: dict[str, tuple[float, float]]


def model_contents(path: Path) -> ModelContents:
    """The names in a model file (parsed once per file version)."""
    return _model_contents(str(path), path.stat().st_mtime_ns)


@functools.lru_cache(maxsize=16)
def _model_contents(path: str, mtime_ns: int) -> ModelContents:
    plant = MultibodyPlant(0.0)
    try:
        instances = Parser(plant).AddModels(path)
    except RuntimeError as err:
        raise ConfigError(f"robot.model_path = {path!r}: cannot be parsed: {err}") from err
    if len(instances) != 1:
        raise ConfigError(f"robot.model_path = {path!r}: must hold one model, holds "
                          f"{len(instances)}")
    plant.Finalize()
    (instance,) = instances
    bodies = frozenset(plant.get_body(i).name() for i in plant.GetBodyIndices(instance))
    floating = frozenset(plant.get_body(i).name() for i in plant.GetFloatingBaseBodies())
    frames = {}
    for i in plant.GetFrameIndices(instance):
        frame = plant.get_frame(i)
        frames[frame.name()] = frame.body().name()
    joints = {}
    for i in plant.GetJointIndices(instance):
        joint = plant.get_joint(i)
        if joint.num_positions() == 1:
            joints[joint.name()] = (float(joint.position_lower_limits()[0]),
                                    float(joint.position_upper_limits()[0]))
    return ModelContents(bodies, floating, frames, joints)
