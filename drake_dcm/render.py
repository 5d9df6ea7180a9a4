"""Replay a run's `log.npz` through Drake's RenderEngineVtk, offscreen: `drake-dcm render`.

Pure replay, no simulation: a render-only MultibodyPlant (no contact, never
stepped) holds the robot of the log, the ground, the terrain boxes, the
nominal footsteps (red outlines), the footholds (blue: the initial feet and
each touchdown, shown from its time on) and the push (an orange arrow at the
push body while the push acts). Each frame sets the logged generalised
positions q (world frame, m and rad), evaluates SceneGraph's QueryObject and
renders a colour image for a camera that follows the pelvis from a fixed
world offset, smoothed. `.mp4` is written with imageio-ffmpeg, `.gif` with
pillow.
"""

from __future__ import annotations

import dataclasses as dc
import math
import time
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
from pydrake.common import MemoryFile
from pydrake.geometry import (
    Box,
    ClippingRange,
    ColorRenderCamera,
    Cylinder,
    InMemoryMesh,
    LightParameter,
    MakeRenderEngineVtk,
    Mesh,
    PerceptionProperties,
    RenderCameraCore,
    RenderEngineVtkParams,
    Rgba,
    Role,
    RoleAssign,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo

from drake_dcm.robot.config import resolve_path
from drake_dcm.validation import ConfigError, check_range

VIDEO_SUFFIXES = (".mp4", ".gif")
LOG_KEYS = ("q_video_t", "q_video", "robot_model", "robot_pelvis_body", "robot_com_height",
            "sole_size", "terrain_boxes", "push_body", "push_point", "t", "push_force",
            "planned_feet", "initial_feet", "touchdown_time", "touchdown_feet")

# RGBA colours
ROBOT_COLOR = np.array([0.60, 0.66, 0.76, 1.0])
NOMINAL_COLOR = np.array([0.85, 0.10, 0.10, 1.0])  # nominal footsteps: red outlines
FOOTHOLD_COLOR = np.array([0.15, 0.35, 0.95, 0.75])  # initial feet and touchdowns: blue
PUSH_COLOR = np.array([1.0, 0.55, 0.0, 1.0])  # the push arrow: orange
TERRAIN_COLOR = np.array([0.72, 0.62, 0.50, 1.0])
GROUND_COLORS = (np.array([0.93, 0.93, 0.90, 1.0]), np.array([0.80, 0.81, 0.79, 1.0]))
SKY = np.array([0.88, 0.92, 0.97])

TILE = 0.5  # m, checker tile of the ground
OUTLINE = 0.012  # m, width of a nominal footstep's outline
PUSH_LENGTH_PER_N = 0.5 / 200.0  # m of arrow per N of push, within PUSH_LENGTH
PUSH_LENGTH = (0.3, 1.0)  # m
#: gap between the arrow's tip and the point the push acts on (clear of the torso), per m of
#: the robot's nominal CoM height
PUSH_GAP = 0.22
CAMERA_SMOOTHING = 0.6  # s, standard deviation of the Gaussian smoothing of the camera target
#: camera position relative to its target, per m of the robot's nominal CoM height (world)
CAMERA_OFFSET = np.array([2.6, -1.4, 1.9])
FOV_Y = math.radians(40.0)


@dc.dataclass
class RenderOptions:
    """Frames per second, image size (pixels) and playback speed (simulated s per video s)."""

    fps: float = 30.0
    width: int = 640
    height: int = 480
    speed: float = 1.0

    def validate(self) -> None:
        check_range("--fps", self.fps, 1.0, 60.0)
        for name, value, hi in (("--width", self.width, 1920), ("--height", self.height, 1080)):
            check_range(name, value, 64, hi)
            if int(value) != value or value % 2:
                raise ConfigError(f"{name} = {value}: must be an even integer (H.264 needs even "
                                  "sizes)")
        check_range("--speed", self.speed, 0.1, 10.0)


def check_video_path(out: str | Path, flag: str = "--out") -> Path:
    """`out` if its suffix is one we can write, else a `ConfigError` naming `flag`."""
    out = Path(out)
    if out.suffix.lower() not in VIDEO_SUFFIXES:
        raise ConfigError(f"{flag} = {str(out)!r}: must end in one of "
                          f"{', '.join(VIDEO_SUFFIXES)}")
    return out


def load_run_log(run_dir: str | Path) -> dict[str, np.ndarray]:
    """The arrays of RUN_DIR/log.npz that the renderer needs."""
    path = Path(run_dir) / "log.npz"
    if not path.is_file():
        raise ConfigError(f"RUN_DIR = {str(run_dir)!r}: no log.npz in it (write one with "
                          "`drake-dcm simulate FILE.yaml --out RUN_DIR`)")
    with np.load(path, allow_pickle=False) as data:
        missing = [k for k in LOG_KEYS if k not in data.files]
        if missing:
            raise ConfigError(f"{path}: has no {', '.join(missing)}: it was written before "
                              "videos were logged; run the scenario again")
        return {k: data[k] for k in LOG_KEYS}


# -- the scene ----------------------------------------------------------------------------


def _cone_mesh(radius: float, height: float, sides: int = 24) -> Mesh:
    """A cone with its base at z = 0 and its apex at z = `height` (m), as an in-memory OBJ
    (flat-shaded faces, one normal each)."""
    angles = 2.0 * np.pi * np.arange(sides) / sides
    slope = math.atan2(radius, height)
    lines = [f"v {radius * math.cos(a):.6f} {radius * math.sin(a):.6f} 0" for a in angles]
    lines += [f"v 0 0 {height:.6f}", "v 0 0 0", "vn 0 0 -1"]
    for a in angles + np.pi / sides:  # the side faces' normals
        lines.append(f"vn {math.cos(a) * math.cos(slope):.6f} {math.sin(a) * math.cos(slope):.6f} "
                     f"{math.sin(slope):.6f}")
    apex, centre = sides + 1, sides + 2
    for i in range(sides):
        j = (i + 1) % sides
        n = i + 2
        lines += [f"f {i + 1}//{n} {j + 1}//{n} {apex}//{n}",
                  f"f {j + 1}//1 {i + 1}//1 {centre}//1"]
    return Mesh(InMemoryMesh(mesh_file=MemoryFile("\n".join(lines) + "\n", ".obj", "cone")))


def _pose(x: float, y: float, z: float, yaw: float = 0.0) -> RigidTransform:
    return RigidTransform(RotationMatrix.MakeZRotation(yaw), [x, y, z])


def _lights() -> list[LightParameter]:
    """A key light from the front left above and a fill light from the camera. Every light
    casts shadows in VTK, each costing another pass per frame: two lights are enough."""
    return [
        LightParameter(type="directional", frame="world", intensity=0.85,
                       direction=np.array([-0.35, -0.45, -1.0])),
        LightParameter(type="directional", frame="camera", intensity=0.5,
                       direction=np.array([0.0, 0.0, 1.0])),
    ]


class RunRenderer:
    """The render-only scene of one run's log; `frame(t)` renders the image at time t (s)."""

    def __init__(self, log: dict[str, np.ndarray], width: int = 640, height: int = 480):
        self.log = log
        self.q_t, self.q = log["q_video_t"], log["q_video"]
        self.scale = float(log["robot_com_height"])  # m, sizes the camera offset and arrow gap
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        model = resolve_path(str(log["robot_model"]))
        if not model.is_file():
            raise ConfigError(f"robot_model = {str(log['robot_model'])!r}: file not found")
        self.instance = Parser(plant).AddModels(str(model))[0]
        self.pelvis = plant.GetBodyByName(str(log["robot_pelvis_body"]), self.instance)
        push_body = str(log["push_body"])
        self.push_body = plant.GetBodyByName(push_body, self.instance) if push_body else None
        world = plant.world_body()
        self._add_ground(plant, world)
        for k, (cx, cy, cz, sx, sy, sz, yaw) in enumerate(log["terrain_boxes"]):
            plant.RegisterVisualGeometry(world, _pose(cx, cy, cz, yaw), Box(sx, sy, sz),
                                         f"terrain_{k}", TERRAIN_COLOR)
        length, width_m = (float(v) for v in log["sole_size"])
        for k, (x, y, z, yaw) in enumerate(log["planned_feet"]):
            self._add_outline(plant, world, _pose(x, y, z + 0.003, yaw), length, width_m,
                              f"nominal_{k}")
        footholds = [(0.0, row) for row in log["initial_feet"]]
        footholds += list(zip(log["touchdown_time"], log["touchdown_feet"], strict=True))
        self.footholds = []  # (time it appears, geometry id)
        for k, (t_on, (x, y, z, yaw)) in enumerate(footholds):
            gid = plant.RegisterVisualGeometry(world, _pose(x, y, z + 0.0015, yaw),
                                               Box(length, width_m, 0.003), f"foothold_{k}",
                                               FOOTHOLD_COLOR)
            self.footholds.append((float(t_on), gid))
        self.push_t, self.push_force = log["t"], log["push_force"]
        self.arrow = None
        peak = float(np.max(np.linalg.norm(self.push_force, axis=1), initial=0.0))
        if self.push_body is not None and peak > 0:
            self.arrow = self._add_arrow(plant, np.clip(PUSH_LENGTH_PER_N * peak, *PUSH_LENGTH))
        plant.Finalize()
        self._color_robot(plant, scene_graph)
        params = RenderEngineVtkParams(backend="EGL", default_clear_color=SKY, lights=_lights(),
                                       cast_shadows=True, shadow_map_size=1024)
        scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(params))
        self.diagram = builder.Build()
        self.plant, self.scene_graph = plant, scene_graph
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.sg_context = scene_graph.GetMyMutableContextFromRoot(self.context)
        inspector = scene_graph.model_inspector()
        self.perception = {gid: PerceptionProperties(inspector.GetPerceptionProperties(gid))
                           for gid in self._timed_geometries()}
        self.shown = {gid: True for gid in self.perception}
        self.camera = ColorRenderCamera(RenderCameraCore(
            "vtk", CameraInfo(width, height, FOV_Y), ClippingRange(0.1, 60.0), RigidTransform()),
            show_window=False)
        # the pelvis quaternion's entries in the robot's own q (as logged)
        order = plant.GetPositionsFromArray(self.instance, np.arange(plant.num_positions()))
        start = int(np.flatnonzero(order == self.pelvis.floating_positions_start())[0])
        self._quaternion = slice(start, start + 4)
        self.camera_targets = self._camera_targets()

    # scene construction

    def _add_ground(self, plant, world) -> None:
        """A checker of `TILE` squares 4 m around the feet of the run, on a plain base."""
        feet = np.vstack([self.log["initial_feet"], self.log["planned_feet"],
                          self.log["touchdown_feet"]])[:, :2]
        lo = np.floor((feet.min(0) - 4.0) / TILE).astype(int)
        hi = np.ceil((feet.max(0) + 4.0) / TILE).astype(int)
        size = (hi - lo) * TILE
        centre = 0.5 * (lo + hi) * TILE
        plant.RegisterVisualGeometry(world, _pose(centre[0], centre[1], -0.05),
                                     Box(size[0] + 8.0, size[1] + 8.0, 0.1), "ground",
                                     GROUND_COLORS[0])
        for i in range(lo[0], hi[0]):
            for j in range(lo[1], hi[1]):
                if (i + j) % 2:
                    plant.RegisterVisualGeometry(
                        world, _pose((i + 0.5) * TILE, (j + 0.5) * TILE, 0.0005),
                        Box(TILE, TILE, 0.001), f"tile_{i}_{j}", GROUND_COLORS[1])

    @staticmethod
    def _add_outline(plant, world, X_WF: RigidTransform, length: float, width: float,
                     name: str) -> None:
        """Four thin bars around a sole footprint (frame F at the sole centre)."""
        h = 0.004
        for k, (x, y, sx, sy) in enumerate((
                (0.5 * length, 0.0, OUTLINE, width + OUTLINE),
                (-0.5 * length, 0.0, OUTLINE, width + OUTLINE),
                (0.0, 0.5 * width, length + OUTLINE, OUTLINE),
                (0.0, -0.5 * width, length + OUTLINE, OUTLINE))):
            plant.RegisterVisualGeometry(world, X_WF @ _pose(x, y, 0.0), Box(sx, sy, h),
                                         f"{name}_{k}", NOMINAL_COLOR)

    @staticmethod
    def _add_arrow(plant, length: float):
        """A free body carrying an arrow along its +z with the tip at its origin (m)."""
        instance = plant.AddModelInstance("push_arrow")
        body = plant.AddRigidBody("push_arrow", instance,
                                  SpatialInertia.SolidSphereWithMass(1e-3, 0.01))
        head = min(0.15, 0.4 * length)
        shaft = length - head
        plant.RegisterVisualGeometry(body, _pose(0.0, 0.0, -head - 0.5 * shaft),
                                     Cylinder(0.03, shaft), "shaft", PUSH_COLOR)
        plant.RegisterVisualGeometry(body, _pose(0.0, 0.0, -head), _cone_mesh(0.07, head),
                                     "head", PUSH_COLOR)
        return body

    def _color_robot(self, plant, scene_graph) -> None:
        inspector = scene_graph.model_inspector()
        for index in plant.GetBodyIndices(self.instance):
            for gid in plant.GetVisualGeometriesForBody(plant.get_body(index)):
                props = inspector.GetPerceptionProperties(gid)
                if props is None:
                    continue
                props = PerceptionProperties(props)
                props.UpdateProperty("phong", "diffuse", Rgba(*ROBOT_COLOR))
                # kReplace is not offered for perception properties
                scene_graph.RemoveRole(plant.get_source_id(), gid, Role.kPerception)
                scene_graph.AssignRole(plant.get_source_id(), gid, props, RoleAssign.kNew)

    def _timed_geometries(self) -> list:
        ids = [gid for _, gid in self.footholds]
        if self.arrow is not None:
            ids += self.plant.GetVisualGeometriesForBody(self.arrow)
        return ids

    def _camera_targets(self) -> np.ndarray:
        """The pelvis position (m, world) at each logged sample, Gaussian-smoothed in time."""
        context = self.plant.CreateDefaultContext()
        p = np.empty((len(self.q), 3))
        for k, q in enumerate(self.q):
            self.plant.SetPositions(context, self.instance, q)
            p[k] = self.plant.EvalBodyPoseInWorld(context, self.pelvis).translation()
        dt = float(np.median(np.diff(self.q_t))) if len(self.q_t) > 1 else 1.0
        half = math.ceil(3.0 * CAMERA_SMOOTHING / dt)
        kernel = np.exp(-0.5 * (np.arange(-half, half + 1) * dt / CAMERA_SMOOTHING) ** 2)
        padded = np.pad(p, ((half, half), (0, 0)), mode="edge")
        return np.column_stack([np.convolve(padded[:, i], kernel / kernel.sum(), mode="valid")
                                for i in range(3)])

    # per frame

    @property
    def t_end(self) -> float:
        return float(self.q_t[-1])

    def positions(self, t: float) -> np.ndarray:
        """q at time t (s): linear interpolation of the logged samples, quaternion renormalised."""
        k = int(np.clip(np.searchsorted(self.q_t, t, side="right") - 1, 0, len(self.q_t) - 1))
        if k + 1 < len(self.q_t):
            a = (t - self.q_t[k]) / (self.q_t[k + 1] - self.q_t[k])
            q = (1.0 - a) * self.q[k] + a * self.q[k + 1]
        else:
            q = self.q[k].copy()
        q[self._quaternion] /= np.linalg.norm(q[self._quaternion])
        return q

    def push_at(self, t: float, span: float = 0.0) -> np.ndarray:
        """The push force (N, world) at time t or, when `span` > 0, the largest over [t, t +
        span) (a frame's interval: a push shorter than a frame still shows), each logged
        sample held until the next."""
        first = max(int(np.searchsorted(self.push_t, t + 1e-9, side="right")) - 1, 0)
        last = int(np.searchsorted(self.push_t, t + span - 1e-9, side="right")) - 1
        window = self.push_force[first:max(first, last) + 1]
        return window[np.argmax(np.linalg.norm(window, axis=1))]

    def camera_pose(self, t: float) -> RigidTransform:
        """Looks at the smoothed pelvis from `CAMERA_OFFSET` (Drake camera: +z forward, +y down)."""
        target = np.array([np.interp(t, self.q_t, self.camera_targets[:, i]) for i in range(3)])
        eye = target + self.scale * CAMERA_OFFSET
        z = (target - eye) / np.linalg.norm(target - eye)
        x = np.cross(z, [0.0, 0.0, 1.0])
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        return RigidTransform(RotationMatrix(np.column_stack([x, y, z])), eye)

    def _show(self, gid, visible: bool) -> None:
        if self.shown[gid] == visible:
            return
        source = self.plant.get_source_id()
        if visible:
            self.scene_graph.AssignRole(self.sg_context, source, gid, self.perception[gid],
                                        RoleAssign.kNew)
        else:
            self.scene_graph.RemoveRole(self.sg_context, source, gid, Role.kPerception)
        self.shown[gid] = visible

    def frame(self, t: float, span: float = 0.0) -> np.ndarray:
        """The (height, width, 3) uint8 image of the scene at time t (s); the push arrow shows
        when the push acts within [t, t + span)."""
        self.plant.SetPositions(self.plant_context, self.instance, self.positions(t))
        for t_on, gid in self.footholds:
            self._show(gid, t >= t_on)
        if self.arrow is not None:
            force = self.push_at(t, span)
            pushed = bool(np.linalg.norm(force) > 0)
            for gid in self.plant.GetVisualGeometriesForBody(self.arrow):
                self._show(gid, pushed)
            if pushed:
                X_WB = self.plant.EvalBodyPoseInWorld(self.plant_context, self.push_body)
                point = X_WB @ np.asarray(self.log["push_point"], dtype=float)
                axis = force / np.linalg.norm(force)
                X_WA = RigidTransform(RotationMatrix.MakeFromOneVector(axis, 2),
                                      point - PUSH_GAP * self.scale * axis)
                self.plant.SetFreeBodyPose(self.plant_context, self.arrow, X_WA)
        query = self.scene_graph.get_query_output_port().Eval(self.sg_context)
        image = query.RenderColorImage(self.camera, self.scene_graph.world_frame_id(),
                                       self.camera_pose(t))
        return np.array(image.data)[:, :, :3].copy()


# -- writing ------------------------------------------------------------------------------


def _caption(frame: np.ndarray, text: str) -> np.ndarray:
    from PIL import Image, ImageDraw, ImageFont

    image = Image.fromarray(frame)
    size = max(12, frame.shape[0] // 24)
    try:
        font = ImageFont.load_default(size=size)
    except TypeError:  # pillow without FreeType
        font = ImageFont.load_default()
    ImageDraw.Draw(image).text((size // 2, size // 3), text, fill=(20, 20, 20), font=font)
    return np.asarray(image)


def _label(t: float, push: np.ndarray) -> str:
    force = float(np.linalg.norm(push))
    return f"t = {t:5.2f} s" + (f"   push {force:.0f} N" if force > 0 else "")


def _gif_palette(frames: list[np.ndarray]):
    """One 128-colour palette (a pillow "P" image) for every frame: 92 colours from a sample
    of the frames, and shades of the marker colours, which cover too few pixels to get their
    own."""
    from PIL import Image

    sample = Image.fromarray(np.concatenate(frames, axis=0)).quantize(
        colors=92, method=Image.Quantize.MEDIANCUT)
    shades = np.linspace(0.35, 1.35, 12)[:, None]
    markers = [np.clip(255.0 * shades * c[:3], 0.0, 255.0)
               for c in (PUSH_COLOR, NOMINAL_COLOR, FOOTHOLD_COLOR)]
    colours = np.vstack([np.reshape(sample.getpalette()[:3 * 92], (-1, 3)), *markers])
    palette = Image.new("P", (1, 1))
    palette.putpalette(colours.astype(np.uint8).ravel().tolist())
    return palette


def _write_gif(frames, out: Path, fps: float, palette) -> None:
    """Frames quantised to `palette` without dithering (small files). GIF frame durations are
    whole centiseconds: they alternate to keep the mean frame rate `fps`."""
    from PIL import Image

    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE)
              for f in frames]
    ends = np.round(100.0 * np.arange(1, len(images) + 1) / fps).astype(int)
    durations = (10 * np.diff(ends, prepend=0)).tolist()
    images[0].save(out, save_all=True, append_images=images[1:], duration=durations, loop=0,
                   optimize=False)


def _write_mp4(frames, out: Path, fps: float) -> None:
    with imageio.get_writer(out, format="FFMPEG", fps=fps, codec="libx264", quality=7,
                            pixelformat="yuv420p", macro_block_size=2) as writer:
        for f in frames:
            writer.append_data(f)


def render_run(run_dir: str | Path, out: str | Path,
               options: RenderOptions | None = None) -> dict:
    """Render RUN_DIR/log.npz to `out` (.mp4 or .gif); returns what was written and the wall
    time (s). Frames are streamed to the file (a GIF keeps them quantised, 1 byte a pixel)."""
    options = options or RenderOptions()
    options.validate()
    out = check_video_path(out)
    wall = time.perf_counter()
    renderer = RunRenderer(load_run_log(run_dir), int(options.width), int(options.height))
    n = math.floor(renderer.t_end * options.fps / options.speed + 1e-9) + 1
    times = np.arange(n) * options.speed / options.fps
    span = options.speed / options.fps
    frames = (_caption(renderer.frame(t, span), _label(t, renderer.push_at(t, span)))
              for t in times)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".gif":
        pushed = np.flatnonzero(np.linalg.norm(renderer.push_force, axis=1) > 0)
        sample = [*np.linspace(0.0, renderer.t_end, 6), *renderer.push_t[pushed[:1]]]
        _write_gif(frames, out, options.fps, _gif_palette([renderer.frame(t) for t in sample]))
    else:
        _write_mp4(frames, out, options.fps)
    return {"out": str(out), "frames": n, "fps": options.fps, "width": int(options.width),
            "height": int(options.height), "speed": options.speed,
            "simulated_s": renderer.t_end, "wall_s": time.perf_counter() - wall,
            "bytes": out.stat().st_size}
