"""Generate `humanoid.sdf` and `README.md` from one table of numbers.

The humanoid is of ESCHER's size and layout: 77.5 kg, 1.82 m, a floating
pelvis and 32 revolute joints (6-DoF legs, a 3-DoF waist, 7-DoF arms and a
3-DoF neck), so nq = 39 and nv = 38.

In the zero configuration every link frame is aligned with the model frame and
sits on its parent joint's axis; the legs are straight and the soles lie on
z = 0. Inertias are those of solid boxes of the listed size. Run

    python models/generate_humanoid.py

after changing a number; `tests/test_model.py` checks that the committed files
match this script.
"""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

HERE = Path(__file__).resolve().parent
TOTAL_MASS = 77.5  # kg, ESCHER (paper, section V); the torso takes the remainder

# Geometry (m), zero configuration, model frame on the ground below the pelvis.
HIP_Y = 0.10  # lateral hip offset
THIGH = 0.44  # hip to knee
SHANK = 0.44  # knee to ankle
ANKLE_Z = 0.08  # ankle height above the sole
HIP_Z = ANKLE_Z + THIGH + SHANK  # hip joint centre height (straight legs) = 0.96
SOLE = (0.25, 0.14, 0.04)  # sole box length, width, thickness
SOLE_X = 0.03  # sole centre ahead of the ankle
CORNER_RADIUS = 0.01  # contact spheres at the sole corners
WAIST_Z = HIP_Z + 0.12
NECK_Z = HIP_Z + 0.56
SHOULDER_Y, SHOULDER_Z = 0.22, HIP_Z + 0.50
UPPER_ARM, FOREARM = 0.30, 0.27

# Contact (SAP, point contact).
MU = 1.0
FOOT_STIFFNESS = 5.0e5  # N/m per corner sphere
BODY_STIFFNESS = 1.0e5  # N/m, fall-detection geometry
RELAXATION_TIME = 0.002  # s, SAP linear dissipation


@dc.dataclass
class Geom:
    """A box, sphere or capsule in the link frame (collision and visual)."""

    shape: str  # "box" | "sphere" | "capsule"
    size: tuple[float, ...]  # box (lx, ly, lz); sphere (r,); capsule (r, length)
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str = "body"


@dc.dataclass
class Link:
    name: str
    parent: str | None
    joint_axis: str | None  # "x" | "y" | "z"
    origin: tuple[float, float, float]  # link frame in the model frame, zero configuration
    mass: float
    com: tuple[float, float, float]  # in the link frame
    box: tuple[float, float, float]  # solid box for the inertia
    geoms: list[Geom] = dc.field(default_factory=list)
    lower: float = 0.0  # joint limits (rad)
    upper: float = 0.0
    effort: float = 0.0  # N m
    velocity: float = 0.0  # rad/s
    reflected_inertia: float = 0.0  # kg m^2 (rotor inertia x gear ratio^2)
    gear_ratio: float = 1.0
    joint_name: str = ""  # default: the link name without "_link"

    @property
    def joint(self) -> str:
        return self.joint_name or self.name.removesuffix("_link")


def _leg(side: str) -> list[Link]:
    s = 1.0 if side == "left" else -1.0
    p = side[0]
    y = s * HIP_Y
    # Mirror the roll and yaw limits: positive roll on the left leg is abduction.
    def mirror(lo: float, hi: float) -> tuple[float, float]:
        return (lo, hi) if s > 0 else (-hi, -lo)

    hip = (0.0, y, HIP_Z)
    knee = (0.0, y, HIP_Z - THIGH)
    ankle = (0.0, y, ANKLE_Z)
    sx, sy, _ = SOLE
    corners = []
    for cx in (1, -1):
        for cy in (1, -1):
            corners.append(Geom("sphere", (CORNER_RADIUS,),
                                (SOLE_X + cx * sx / 2, cy * sy / 2, -ANKLE_Z + CORNER_RADIUS),
                                f"corner_{'front' if cx > 0 else 'back'}_"
                                f"{'left' if cy > 0 else 'right'}"))
    return [
        Link(f"{p}_hip_yaw_link", "pelvis", "z", hip, 1.2, (0, 0, 0.04), (0.1, 0.1, 0.1),
             [], *mirror(-0.5, 0.7), 150, 8, 0.08, 100),
        Link(f"{p}_hip_roll_link", f"{p}_hip_yaw_link", "x", hip, 1.8, (0, 0, 0), (0.12, 0.1, 0.1),
             [], *mirror(-0.4, 0.8), 250, 8, 0.12, 100),
        Link(f"{p}_hip_pitch_link", f"{p}_hip_roll_link", "y", hip, 7.5, (0, 0, -0.17),
             (0.14, 0.14, THIGH), [Geom("capsule", (0.065, 0.26), (0, 0, -0.21))],
             -1.8, 0.6, 300, 8, 0.12, 100),
        Link(f"{p}_knee_link", f"{p}_hip_pitch_link", "y", knee, 4.0, (0, 0, -0.16),
             (0.11, 0.11, SHANK), [Geom("capsule", (0.05, 0.18), (0, 0, -0.18))],
             0.0, 2.4, 300, 10, 0.12, 100),
        Link(f"{p}_ankle_pitch_link", f"{p}_knee_link", "y", ankle, 0.6, (0, 0, 0),
             (0.06, 0.08, 0.06), [], -1.0, 0.7, 200, 10, 0.06, 100),
        Link(f"{p}_ankle_roll_link", f"{p}_ankle_pitch_link", "x", ankle, 1.6,
             (SOLE_X, 0, -0.05), (sx, sy, 0.06), corners, -0.5, 0.5, 120, 10, 0.06, 100),
    ]


def _arm(side: str) -> list[Link]:
    s = 1.0 if side == "left" else -1.0
    p = side[0]
    y = s * SHOULDER_Y

    def mirror(lo: float, hi: float) -> tuple[float, float]:
        return (lo, hi) if s > 0 else (-hi, -lo)

    shoulder = (0.0, y, SHOULDER_Z)
    elbow = (0.0, y, SHOULDER_Z - UPPER_ARM)
    wrist = (0.0, y, SHOULDER_Z - UPPER_ARM - FOREARM)
    return [
        Link(f"{p}_shoulder_pitch_link", "torso", "y", shoulder, 1.2, (0, 0, 0), (0.1, 0.1, 0.1),
             [], -3.0, 1.5, 100, 6, 0.04, 100),
        Link(f"{p}_shoulder_roll_link", f"{p}_shoulder_pitch_link", "x", shoulder, 1.0,
             (0, 0, -0.03), (0.09, 0.09, 0.1), [], *mirror(-0.3, 2.5), 100, 6, 0.04, 100),
        Link(f"{p}_shoulder_yaw_link", f"{p}_shoulder_roll_link", "z", shoulder, 2.2,
             (0, 0, -0.13), (0.09, 0.09, UPPER_ARM),
             [Geom("capsule", (0.045, 0.18), (0, 0, -0.15))],
             *mirror(-1.5, 1.5), 80, 6, 0.03, 100),
        Link(f"{p}_elbow_link", f"{p}_shoulder_yaw_link", "y", elbow, 1.4, (0, 0, -0.12),
             (0.08, 0.08, FOREARM), [Geom("capsule", (0.04, 0.16), (0, 0, -0.13))],
             -2.4, 0.0, 80, 6, 0.03, 100),
        Link(f"{p}_wrist_yaw_link", f"{p}_elbow_link", "z", wrist, 0.3, (0, 0, 0),
             (0.06, 0.06, 0.05), [], -1.5, 1.5, 30, 8, 0.01, 100),
        Link(f"{p}_wrist_pitch_link", f"{p}_wrist_yaw_link", "y", wrist, 0.3, (0, 0, 0),
             (0.06, 0.06, 0.05), [], -1.2, 1.2, 30, 8, 0.01, 100),
        Link(f"{p}_wrist_roll_link", f"{p}_wrist_pitch_link", "x", wrist, 0.6, (0, 0, -0.08),
             (0.08, 0.05, 0.14), [Geom("sphere", (0.05,), (0, 0, -0.08))],
             -1.2, 1.2, 30, 8, 0.01, 100),
    ]


def links() -> list[Link]:
    """Every link of the humanoid, parents first; the torso mass makes the total 77.5 kg."""
    out = [
        Link("pelvis", None, None, (0.0, 0.0, HIP_Z), 10.0, (0, 0, 0.05), (0.2, 0.3, 0.16),
             [Geom("box", (0.2, 0.3, 0.16), (0, 0, 0.05))]),
        Link("waist_yaw_link", "pelvis", "z", (0, 0, WAIST_Z), 1.0, (0, 0, 0), (0.12, 0.12, 0.08),
             [], -1.0, 1.0, 200, 6, 0.12, 100),
        Link("waist_pitch_link", "waist_yaw_link", "y", (0, 0, WAIST_Z), 1.0, (0, 0, 0),
             (0.12, 0.12, 0.08), [], -0.5, 0.9, 250, 6, 0.12, 100),
        Link("torso", "waist_pitch_link", "x", (0, 0, WAIST_Z), 0.0, (-0.01, 0, 0.24),
             (0.24, 0.36, 0.42), [Geom("box", (0.24, 0.36, 0.42), (0, 0, 0.25))],
             -0.5, 0.5, 250, 6, 0.12, 100, "waist_roll"),
        Link("neck_yaw_link", "torso", "z", (0, 0, NECK_Z), 0.4, (0, 0, 0.02), (0.06, 0.06, 0.06),
             [], -1.2, 1.2, 20, 6, 0.01, 100),
        Link("neck_pitch_link", "neck_yaw_link", "y", (0, 0, NECK_Z), 0.4, (0, 0, 0.03),
             (0.06, 0.06, 0.06), [], -0.6, 0.8, 20, 6, 0.01, 100),
        Link("head", "neck_pitch_link", "x", (0, 0, NECK_Z), 4.0, (0.01, 0, 0.17),
             (0.2, 0.18, 0.24), [Geom("sphere", (0.11,), (0.01, 0, 0.19))],
             -0.5, 0.5, 20, 6, 0.01, 100, "neck_roll"),
    ]
    for side in ("left", "right"):
        out += _leg(side)
    for side in ("left", "right"):
        out += _arm(side)
    torso = next(link for link in out if link.name == "torso")
    torso.mass = round(TOTAL_MASS - sum(link.mass for link in out), 6)
    return out


def box_inertia(mass: float, box: tuple[float, float, float]) -> tuple[float, float, float]:
    """Principal moments (kg m^2) of a solid box about its centre."""
    lx, ly, lz = box
    return (mass * (ly**2 + lz**2) / 12, mass * (lx**2 + lz**2) / 12, mass * (lx**2 + ly**2) / 12)


def standing_height() -> float:
    """Top of the head in the zero configuration, soles on z = 0 (m)."""
    head = next(link for link in links() if link.name == "head")
    g = head.geoms[0]
    return head.origin[2] + g.xyz[2] + g.size[0]


def _fmt(*v: float) -> str:
    return " ".join(f"{x:.6g}" for x in v)


def _geometry(g: Geom) -> str:
    if g.shape == "box":
        return f"<box><size>{_fmt(*g.size)}</size></box>"
    if g.shape == "sphere":
        return f"<sphere><radius>{_fmt(g.size[0])}</radius></sphere>"
    r, length = g.size
    return f"<capsule><radius>{_fmt(r)}</radius><length>{_fmt(length)}</length></capsule>"


def _link_sdf(link: Link) -> str:
    ixx, iyy, izz = box_inertia(link.mass, link.box)
    is_foot = link.name.endswith("ankle_roll_link")
    stiffness = FOOT_STIFFNESS if is_foot else BODY_STIFFNESS
    parts = [
        f'    <link name="{link.name}">',
        f"      <pose>{_fmt(*link.origin)} 0 0 0</pose>",
        "      <inertial>",
        f"        <pose>{_fmt(*link.com)} 0 0 0</pose>",
        f"        <mass>{_fmt(link.mass)}</mass>",
        f"        <inertia><ixx>{ixx:.6g}</ixx><iyy>{iyy:.6g}</iyy><izz>{izz:.6g}</izz>"
        "<ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia>",
        "      </inertial>",
    ]
    for g in link.geoms:
        parts += [
            f'      <collision name="{g.name}">',
            f"        <pose>{_fmt(*g.xyz)} 0 0 0</pose>",
            f"        <geometry>{_geometry(g)}</geometry>",
            "        <drake:proximity_properties>",
            f"          <drake:mu_static>{MU}</drake:mu_static>",
            f"          <drake:mu_dynamic>{MU}</drake:mu_dynamic>",
            f"          <drake:point_contact_stiffness>{stiffness:.6g}"
            "</drake:point_contact_stiffness>",
            f"          <drake:relaxation_time>{RELAXATION_TIME}</drake:relaxation_time>",
            "        </drake:proximity_properties>",
            "      </collision>",
            f'      <visual name="{g.name}_visual">',
            f"        <pose>{_fmt(*g.xyz)} 0 0 0</pose>",
            f"        <geometry>{_geometry(g)}</geometry>",
            "      </visual>",
        ]
    if is_foot:
        sz = SOLE[2]
        parts += [
            '      <visual name="sole_visual">',
            f"        <pose>{_fmt(SOLE_X, 0, -ANKLE_Z + sz / 2)} 0 0 0</pose>",
            f"        <geometry><box><size>{_fmt(*SOLE)}</size></box></geometry>",
            "      </visual>",
        ]
    parts.append("    </link>")
    if is_foot:
        side = link.name[0]
        parts.append(f'    <frame name="{side}_sole" attached_to="{link.name}">'
                     f"<pose relative_to=\"{link.name}\">{_fmt(SOLE_X, 0, -ANKLE_Z)} 0 0 0</pose>"
                     "</frame>")
    return "\n".join(parts)


def _joint_sdf(link: Link) -> str:
    axis = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}[link.joint_axis]
    rotor = link.reflected_inertia / link.gear_ratio**2
    return "\n".join([
        f'    <joint name="{link.joint}" type="revolute">',
        f"      <parent>{link.parent}</parent>",
        f"      <child>{link.name}</child>",
        "      <axis>",
        f"        <xyz>{axis}</xyz>",
        f"        <limit><lower>{link.lower:.6g}</lower><upper>{link.upper:.6g}</upper>"
        f"<effort>{link.effort:.6g}</effort><velocity>{link.velocity:.6g}</velocity></limit>",
        "        <dynamics><damping>0</damping><friction>0</friction></dynamics>",
        "      </axis>",
        f"      <drake:rotor_inertia>{rotor:.6g}</drake:rotor_inertia>",
        f"      <drake:gear_ratio>{link.gear_ratio:.6g}</drake:gear_ratio>",
        "    </joint>",
    ])


def sdf_text() -> str:
    """The SDFormat model as a string."""
    all_links = links()
    body = [_link_sdf(link) for link in all_links]
    body += [_joint_sdf(link) for link in all_links if link.parent]
    members = "\n".join(f"      <drake:member>{link.name}</drake:member>" for link in all_links)
    return "\n".join([
        '<?xml version="1.0"?>',
        "<!-- Generated by models/generate_humanoid.py: edit that script, not this file. -->",
        '<sdf version="1.9" xmlns:drake="http://drake.mit.edu">',
        '  <model name="humanoid">',
        *body,
        '    <drake:collision_filter_group name="no_self_collision">',
        members,
        "      <drake:ignored_collision_filter_group>no_self_collision"
        "</drake:ignored_collision_filter_group>",
        "    </drake:collision_filter_group>",
        "  </model>",
        "</sdf>",
        "",
    ])


def readme_text() -> str:
    """models/README.md, with the tables generated from the same numbers."""
    all_links = links()
    rows = []
    for link in all_links:
        ixx, iyy, izz = box_inertia(link.mass, link.box)
        geoms = ", ".join(f"{g.shape} {'x'.join(f'{v:g}' for v in g.size)}" for g in link.geoms)
        if link.name.endswith("ankle_roll_link"):
            sole = "x".join(f"{v:g}" for v in SOLE)
            geoms = f"4 corner spheres r={CORNER_RADIUS:g} (sole {sole})"
        rows.append(f"| {link.name} | {link.parent or '(floating base)'} | {link.mass:.3f} | "
                    f"{_fmt(*link.com)} | {ixx:.4f} {iyy:.4f} {izz:.4f} | {geoms or '-'} |")
    joints = []
    for link in all_links:
        if link.parent:
            joints.append(f"| {link.joint} | {link.joint_axis} | {link.lower:g} | {link.upper:g} | "
                          f"{link.effort:g} | {link.velocity:g} | {link.reflected_inertia:g} |")
    total = sum(link.mass for link in all_links)
    n_joints = sum(1 for link in all_links if link.parent)
    return "\n".join([
        "# models",
        "",
        "`humanoid.sdf` is generated by `generate_humanoid.py` (run",
        "`python models/generate_humanoid.py` after changing a number; `tests/test_model.py`",
        "checks that the files match the script).",
        "",
        "A humanoid of ESCHER's size and layout (the paper's robot): a floating pelvis and "
        f"{n_joints} revolute joints, nq = {7 + n_joints}, nv = {6 + n_joints}.",
        "",
        f"- Total mass: {total:.3f} kg. Standing height (top of the head, straight legs): "
        f"{standing_height():.3f} m.",
        f"- Legs: hip at y = +-{HIP_Y:g} m, thigh {THIGH:g} m, shank {SHANK:g} m, ankle "
        f"{ANKLE_Z:g} m above the sole.",
        f"- Soles: {SOLE[0]:g} x {SOLE[1]:g} m; the frames `l_sole`/`r_sole` sit at the sole "
        f"centre on its bottom face, {SOLE_X:g} m ahead of the ankle. Contact is four spheres of "
        f"radius {CORNER_RADIUS:g} m whose lowest points are the sole corners.",
        f"- Contact: mu = {MU:g}; point-contact stiffness {FOOT_STIFFNESS:g} N/m per foot sphere, "
        f"{BODY_STIFFNESS:g} N/m for the other bodies; SAP relaxation time {RELAXATION_TIME:g} s.",
        "- Collision geometry on the pelvis, torso, head, thighs, shanks, arms and hands is there "
        "to detect falls (a body other than a foot touching the ground); self-collisions are "
        "filtered (`no_self_collision` group).",
        "- Inertias are those of solid boxes (size in the script) about the link CoM.",
        "- Each joint has a reflected actuator inertia "
        "(`drake:rotor_inertia` x `drake:gear_ratio`^2) "
        "and an effort limit (`<limit><effort>`), which Drake takes as the actuator limit. "
        "No `drake:controller_gains`: the joints are driven by torques only.",
        "",
        "## Links",
        "",
        "| link | parent | mass (kg) | CoM in link frame (m) | Ixx Iyy Izz (kg m^2) | collision |",
        "|---|---|---|---|---|---|",
        *rows,
        "",
        "## Joints",
        "",
        "Axes are in the parent frame (all link frames are aligned in the zero configuration).",
        "",
        "| joint | axis | lower (rad) | upper (rad) | effort (N m) | velocity (rad/s) | "
        "reflected inertia (kg m^2) |",
        "|---|---|---|---|---|---|---|",
        *joints,
        "",
    ])


def main() -> None:
    (HERE / "humanoid.sdf").write_text(sdf_text())
    (HERE / "README.md").write_text(readme_text())


if __name__ == "__main__":
    main()
