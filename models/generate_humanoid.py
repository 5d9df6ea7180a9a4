"""Generate the humanoid models and `README.md` from one table of numbers.

Two robots of one family, each a `Variant` of the same link table:

* `humanoid.sdf`: ESCHER's size and layout (the paper's robot), 77.5 kg,
  1.82 m, a floating pelvis and 32 revolute joints (6-DoF legs, a 3-DoF
  waist, 7-DoF arms and a 3-DoF neck), so nq = 39 and nv = 38;
* `small_humanoid.sdf`: every length x 0.75 and every link mass x 0.5
  (40 kg, 1.365 m), a 1-DoF waist (yaw), 4-DoF arms and no neck (head and
  hands welded): 21 revolute joints, nq = 28 and nv = 27, with its own names.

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

# Geometry (m) of the ESCHER-sized humanoid, zero configuration, model frame on the ground
# below the pelvis; a variant multiplies every length by its `length_scale`.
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

# Contact (SAP, point contact), the same for every variant.
MU = 1.0
FOOT_STIFFNESS = 5.0e5  # N/m per corner sphere
BODY_STIFFNESS = 1.0e5  # N/m, fall-detection geometry
RELAXATION_TIME = 0.002  # s, SAP linear dissipation

AXIS_NAMES = {"z": "yaw", "y": "pitch", "x": "roll"}
#: Waist joint per axis: link mass (kg), lower, upper (rad), effort (N m), velocity (rad/s),
#: reflected inertia (kg m^2), at the ESCHER size.
WAIST_JOINTS = {"z": (1.0, -1.0, 1.0, 200, 6, 0.12), "y": (1.0, -0.5, 0.9, 250, 6, 0.12),
                "x": (0.0, -0.5, 0.5, 250, 6, 0.12)}


@dc.dataclass(frozen=True)
class Variant:
    """One robot of the family: its sizes relative to the ESCHER-sized table, names and DoFs.

    Lengths scale by `length_scale`, link masses by `mass_scale` (the torso
    takes the remainder of `total_mass`), effort limits by mass x length and
    reflected inertias by mass x length^2. Link names start with the side
    prefixes `sides` (left, right); `foot` names the foot link ({p}: the
    prefix). `waist` lists the waist joint axes from the pelvis to the torso;
    without `neck` the head is welded to the torso, without `wrists` the hand
    to the forearm.
    """

    name: str  # model name and file stem
    description: str  # README: what the robot is
    total_mass: float  # kg
    length_scale: float = 1.0
    mass_scale: float = 1.0
    sides: tuple[str, str] = ("l", "r")
    pelvis: str = "pelvis"
    torso: str = "torso"
    foot: str = "{p}_ankle_roll_link"
    waist: tuple[str, ...] = ("z", "y", "x")
    neck: bool = True
    wrists: bool = True

    def prefix(self, side: str) -> str:
        return self.sides[0] if side == "left" else self.sides[1]

    def length(self, x: float) -> float:
        return x * self.length_scale

    def lengths(self, xs: tuple[float, ...]) -> tuple[float, ...]:
        return tuple(x * self.length_scale for x in xs)

    @property
    def effort_scale(self) -> float:
        return self.mass_scale * self.length_scale

    @property
    def inertia_scale(self) -> float:
        return self.mass_scale * self.length_scale**2


HUMANOID = Variant("humanoid", "A humanoid of ESCHER's size and layout (the paper's robot)", 77.5)
SMALL_HUMANOID = Variant(
    "small_humanoid",
    "A smaller humanoid of the same family, every length x 0.75 and every link mass x 0.5, with "
    "a 1-DoF waist (yaw), 4-DoF arms and no neck (head and hands welded) and its own names",
    40.0, length_scale=0.75, mass_scale=0.5, sides=("left", "right"), pelvis="base_link",
    torso="chest", foot="{p}_foot", waist=("z",), neck=False, wrists=False)
VARIANTS = (HUMANOID, SMALL_HUMANOID)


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
    joint_axis: str | None  # "x" | "y" | "z"; None: welded to the parent (or the floating base)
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
    sole: str = ""  # a foot: the name of its sole frame

    @property
    def joint(self) -> str:
        return self.joint_name or self.name.removesuffix("_link")

    @property
    def revolute(self) -> bool:
        return self.parent is not None and self.joint_axis is not None


def _link(v: Variant, name: str, parent: str | None, axis: str | None, origin, mass: float,
          com, box, geoms=(), lower: float = 0.0, upper: float = 0.0, effort: float = 0.0,
          velocity: float = 0.0, reflected: float = 0.0, gear: float = 1.0, joint: str = "",
          sole: str = "") -> Link:
    """A link of the ESCHER-sized table (lengths, masses, efforts at that size) scaled to `v`."""
    geoms = [Geom(g.shape, v.lengths(g.size), v.lengths(g.xyz), g.name) for g in geoms]
    return Link(name, parent, axis, v.lengths(origin), mass * v.mass_scale, v.lengths(com),
                v.lengths(box), geoms, lower, upper, effort * v.effort_scale, velocity,
                reflected * v.inertia_scale, gear, joint, sole)


def _mirror(s: float, lo: float, hi: float) -> tuple[float, float]:
    """Joint limits (lo, hi) of a roll or yaw joint on side s (+1 left, -1 right).

    Positive roll on the left limbs is abduction, so the right's limits are mirrored.
    """
    return (lo, hi) if s > 0 else (-hi, -lo)


def _leg(v: Variant, side: str) -> list[Link]:
    s = 1.0 if side == "left" else -1.0
    p = v.prefix(side)
    y = s * HIP_Y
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
        _link(v, f"{p}_hip_yaw_link", v.pelvis, "z", hip, 1.2, (0, 0, 0.04), (0.1, 0.1, 0.1),
              [], *_mirror(s, -0.5, 0.7), 150, 8, 0.08, 100),
        _link(v, f"{p}_hip_roll_link", f"{p}_hip_yaw_link", "x", hip, 1.8, (0, 0, 0),
              (0.12, 0.1, 0.1), [], *_mirror(s, -0.4, 0.8), 250, 8, 0.12, 100),
        _link(v, f"{p}_hip_pitch_link", f"{p}_hip_roll_link", "y", hip, 7.5, (0, 0, -0.17),
              (0.14, 0.14, THIGH), [Geom("capsule", (0.065, 0.26), (0, 0, -0.21))],
              -1.8, 0.6, 300, 8, 0.12, 100),
        _link(v, f"{p}_knee_link", f"{p}_hip_pitch_link", "y", knee, 4.0, (0, 0, -0.16),
              (0.11, 0.11, SHANK), [Geom("capsule", (0.05, 0.18), (0, 0, -0.18))],
              0.0, 2.4, 300, 10, 0.12, 100),
        _link(v, f"{p}_ankle_pitch_link", f"{p}_knee_link", "y", ankle, 0.6, (0, 0, 0),
              (0.06, 0.08, 0.06), [], -1.0, 0.7, 200, 10, 0.06, 100),
        _link(v, v.foot.format(p=p), f"{p}_ankle_pitch_link", "x", ankle, 1.6,
              (SOLE_X, 0, -0.05), (sx, sy, 0.06), corners, -0.5, 0.5, 120, 10, 0.06, 100,
              joint=f"{p}_ankle_roll", sole=f"{p}_sole"),
    ]


def _arm(v: Variant, side: str) -> list[Link]:
    s = 1.0 if side == "left" else -1.0
    p = v.prefix(side)
    y = s * SHOULDER_Y
    shoulder = (0.0, y, SHOULDER_Z)
    elbow = (0.0, y, SHOULDER_Z - UPPER_ARM)
    wrist = (0.0, y, SHOULDER_Z - UPPER_ARM - FOREARM)
    out = [
        _link(v, f"{p}_shoulder_pitch_link", v.torso, "y", shoulder, 1.2, (0, 0, 0),
              (0.1, 0.1, 0.1), [], -3.0, 1.5, 100, 6, 0.04, 100),
        _link(v, f"{p}_shoulder_roll_link", f"{p}_shoulder_pitch_link", "x", shoulder, 1.0,
              (0, 0, -0.03), (0.09, 0.09, 0.1), [], *_mirror(s, -0.3, 2.5), 100, 6, 0.04, 100),
        _link(v, f"{p}_shoulder_yaw_link", f"{p}_shoulder_roll_link", "z", shoulder, 2.2,
              (0, 0, -0.13), (0.09, 0.09, UPPER_ARM),
              [Geom("capsule", (0.045, 0.18), (0, 0, -0.15))],
              *_mirror(s, -1.5, 1.5), 80, 6, 0.03, 100),
        _link(v, f"{p}_elbow_link", f"{p}_shoulder_yaw_link", "y", elbow, 1.4, (0, 0, -0.12),
              (0.08, 0.08, FOREARM), [Geom("capsule", (0.04, 0.16), (0, 0, -0.13))],
              -2.4, 0.0, 80, 6, 0.03, 100),
    ]
    hand = dict(mass=0.6, com=(0, 0, -0.08), box=(0.08, 0.05, 0.14),
                geoms=[Geom("sphere", (0.05,), (0, 0, -0.08))])
    if not v.wrists:
        return [*out, _link(v, f"{p}_hand", f"{p}_elbow_link", None, wrist, **hand,
                            joint=f"{p}_wrist")]
    return [
        *out,
        _link(v, f"{p}_wrist_yaw_link", f"{p}_elbow_link", "z", wrist, 0.3, (0, 0, 0),
              (0.06, 0.06, 0.05), [], -1.5, 1.5, 30, 8, 0.01, 100),
        _link(v, f"{p}_wrist_pitch_link", f"{p}_wrist_yaw_link", "y", wrist, 0.3, (0, 0, 0),
              (0.06, 0.06, 0.05), [], -1.2, 1.2, 30, 8, 0.01, 100),
        _link(v, f"{p}_wrist_roll_link", f"{p}_wrist_pitch_link", "x", wrist, **hand,
              lower=-1.2, upper=1.2, effort=30, velocity=8, reflected=0.01, gear=100),
    ]


def _waist(v: Variant) -> list[Link]:
    """The waist joints from the pelvis to the torso (the last one moves the torso)."""
    out, parent = [], v.pelvis
    for k, axis in enumerate(v.waist):
        mass, lower, upper, effort, velocity, reflected = WAIST_JOINTS[axis]
        joint = f"waist_{AXIS_NAMES[axis]}"
        if k + 1 < len(v.waist):
            out.append(_link(v, f"{joint}_link", parent, axis, (0, 0, WAIST_Z), mass, (0, 0, 0),
                             (0.12, 0.12, 0.08), [], lower, upper, effort, velocity, reflected,
                             100))
            parent = out[-1].name
        else:
            out.append(_link(v, v.torso, parent, axis, (0, 0, WAIST_Z), 0.0, (-0.01, 0, 0.24),
                             (0.24, 0.36, 0.42), [Geom("box", (0.24, 0.36, 0.42), (0, 0, 0.25))],
                             lower, upper, effort, velocity, reflected, 100, joint))
    return out


def _head(v: Variant) -> list[Link]:
    head = dict(mass=4.0, com=(0.01, 0, 0.17), box=(0.2, 0.18, 0.24),
                geoms=[Geom("sphere", (0.11,), (0.01, 0, 0.19))])
    if not v.neck:
        return [_link(v, "head", v.torso, None, (0, 0, NECK_Z), **head, joint="neck")]
    return [
        _link(v, "neck_yaw_link", v.torso, "z", (0, 0, NECK_Z), 0.4, (0, 0, 0.02),
              (0.06, 0.06, 0.06), [], -1.2, 1.2, 20, 6, 0.01, 100),
        _link(v, "neck_pitch_link", "neck_yaw_link", "y", (0, 0, NECK_Z), 0.4, (0, 0, 0.03),
              (0.06, 0.06, 0.06), [], -0.6, 0.8, 20, 6, 0.01, 100),
        _link(v, "head", "neck_pitch_link", "x", (0, 0, NECK_Z), **head, lower=-0.5, upper=0.5,
              effort=20, velocity=6, reflected=0.01, gear=100, joint="neck_roll"),
    ]


def links(v: Variant = HUMANOID) -> list[Link]:
    """Every link of the variant, parents first; the torso mass makes up `total_mass`."""
    out = [_link(v, v.pelvis, None, None, (0.0, 0.0, HIP_Z), 10.0, (0, 0, 0.05),
                 (0.2, 0.3, 0.16), [Geom("box", (0.2, 0.3, 0.16), (0, 0, 0.05))])]
    out += _waist(v) + _head(v)
    for side in ("left", "right"):
        out += _leg(v, side)
    for side in ("left", "right"):
        out += _arm(v, side)
    torso = next(link for link in out if link.name == v.torso)
    torso.mass = round(v.total_mass - sum(link.mass for link in out), 6)
    return out


def box_inertia(mass: float, box: tuple[float, float, float]) -> tuple[float, float, float]:
    """Principal moments (kg m^2) of a solid box about its centre."""
    lx, ly, lz = box
    return (mass * (ly**2 + lz**2) / 12, mass * (lx**2 + lz**2) / 12, mass * (lx**2 + ly**2) / 12)


def standing_height(v: Variant = HUMANOID) -> float:
    """Top of the head in the zero configuration, soles on z = 0 (m)."""
    head = next(link for link in links(v) if link.name == "head")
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


def _link_sdf(v: Variant, link: Link) -> str:
    ixx, iyy, izz = box_inertia(link.mass, link.box)
    stiffness = FOOT_STIFFNESS if link.sole else BODY_STIFFNESS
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
    sole = v.lengths(SOLE)
    sole_x, ankle_z = v.length(SOLE_X), v.length(ANKLE_Z)
    if link.sole:
        parts += [
            '      <visual name="sole_visual">',
            f"        <pose>{_fmt(sole_x, 0, -ankle_z + sole[2] / 2)} 0 0 0</pose>",
            f"        <geometry><box><size>{_fmt(*sole)}</size></box></geometry>",
            "      </visual>",
        ]
    parts.append("    </link>")
    if link.sole:
        parts.append(f'    <frame name="{link.sole}" attached_to="{link.name}">'
                     f"<pose relative_to=\"{link.name}\">{_fmt(sole_x, 0, -ankle_z)} 0 0 0</pose>"
                     "</frame>")
    return "\n".join(parts)


def _joint_sdf(link: Link) -> str:
    if not link.revolute:
        return "\n".join([
            f'    <joint name="{link.joint}" type="fixed">',
            f"      <parent>{link.parent}</parent>",
            f"      <child>{link.name}</child>",
            "    </joint>",
        ])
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


def sdf_text(v: Variant = HUMANOID) -> str:
    """The SDFormat model of a variant as a string."""
    all_links = links(v)
    body = [_link_sdf(v, link) for link in all_links]
    body += [_joint_sdf(link) for link in all_links if link.parent]
    members = "\n".join(f"      <drake:member>{link.name}</drake:member>" for link in all_links)
    return "\n".join([
        '<?xml version="1.0"?>',
        "<!-- Generated by models/generate_humanoid.py: edit that script, not this file. -->",
        '<sdf version="1.9" xmlns:drake="http://drake.mit.edu">',
        f'  <model name="{v.name}">',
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


def _readme_section(v: Variant) -> list[str]:
    """The README section of one variant: a summary, then its link and joint tables."""
    all_links = links(v)
    rows = []
    for link in all_links:
        ixx, iyy, izz = box_inertia(link.mass, link.box)
        geoms = ", ".join(f"{g.shape} {'x'.join(f'{x:g}' for x in g.size)}" for g in link.geoms)
        if link.sole:
            sole = "x".join(f"{x:g}" for x in v.lengths(SOLE))
            geoms = f"4 corner spheres r={v.length(CORNER_RADIUS):g} (sole {sole})"
        parent = link.parent or "(floating base)"
        if link.parent and not link.revolute:
            parent += f" (welded: `{link.joint}`)"
        rows.append(f"| {link.name} | {parent} | {link.mass:.3f} | "
                    f"{_fmt(*link.com)} | {ixx:.4f} {iyy:.4f} {izz:.4f} | {geoms or '-'} |")
    joints = [f"| {link.joint} | {link.joint_axis} | {link.lower:g} | {link.upper:g} | "
              f"{link.effort:g} | {link.velocity:g} | {link.reflected_inertia:g} |"
              for link in all_links if link.revolute]
    total = sum(link.mass for link in all_links)
    n = len(joints)
    feet = [link for link in all_links if link.sole]
    sole = v.lengths(SOLE)
    return [
        f"## {v.name}.sdf",
        "",
        f"{v.description}: a floating pelvis (`{v.pelvis}`) and {n} revolute joints, "
        f"nq = {7 + n}, nv = {6 + n}.",
        "",
        f"- Total mass: {total:.3f} kg. Standing height (top of the head, straight legs): "
        f"{standing_height(v):.3f} m.",
        f"- Legs: hip at y = +-{v.length(HIP_Y):g} m, thigh {v.length(THIGH):g} m, shank "
        f"{v.length(SHANK):g} m, ankle {v.length(ANKLE_Z):g} m above the sole.",
        f"- Soles: {sole[0]:g} x {sole[1]:g} m; the frames "
        f"{'/'.join(f'`{link.sole}`' for link in feet)} (on the feet "
        f"{'/'.join(f'`{link.name}`' for link in feet)}) sit at the sole centre on its bottom "
        f"face, {v.length(SOLE_X):g} m ahead of the ankle. Contact is four spheres of radius "
        f"{v.length(CORNER_RADIUS):g} m whose lowest points are the sole corners.",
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
        "### Links",
        "",
        "| link | parent | mass (kg) | CoM in link frame (m) | Ixx Iyy Izz (kg m^2) | collision |",
        "|---|---|---|---|---|---|",
        *rows,
        "",
        "### Joints",
        "",
        "Axes are in the parent frame (all link frames are aligned in the zero configuration).",
        "",
        "| joint | axis | lower (rad) | upper (rad) | effort (N m) | velocity (rad/s) | "
        "reflected inertia (kg m^2) |",
        "|---|---|---|---|---|---|---|",
        *joints,
        "",
    ]


def readme_text() -> str:
    """models/README.md, with every variant's tables generated from the same numbers."""
    return "\n".join([
        "# models",
        "",
        "The robot models are generated by `generate_humanoid.py` (run",
        "`python models/generate_humanoid.py` after changing a number; `tests/test_model.py`",
        "checks that the files match the script). Both are variants of one link table:",
        "",
        "| model | robot configuration (`RobotConfig` YAML) | scenarios |",
        "|---|---|---|",
        "| `humanoid.sdf` | `humanoid.yaml`, the defaults of `RobotConfig` | `diagrams/` but "
        "`small_*` |",
        "| `small_humanoid.sdf` | `small_humanoid.yaml` | `diagrams/small_walk.yaml`, "
        "`small_push.yaml` |",
        "",
        "A scenario walks a robot through its `robot:` section: either the path of a",
        "`RobotConfig` YAML file (`robot: models/small_humanoid.yaml`, absolute or relative to",
        "the repository root) or the fields themselves (`model_path`, the names of the pelvis,",
        "torso, feet and sole frames, the nominal posture, the fall height, the reach and the",
        "gyration radius; see `RobotConfig` in `drake_dcm/robot/config.py`). A scenario without",
        "a `robot:` section walks `humanoid.sdf`. Mass, joint and effort limits and the sole",
        "corners come from the model; the names and joint seeds are checked against it, and the",
        "scenario against the robot (`reference.com_height`, the plan's step width and steps,",
        "`mpc.reachability`, `push.body`), each error naming the field.",
        "",
        *[line for v in VARIANTS for line in _readme_section(v)],
    ])


def main() -> None:
    for v in VARIANTS:
        (HERE / f"{v.name}.sdf").write_text(sdf_text(v))
    (HERE / "README.md").write_text(readme_text())


if __name__ == "__main__":
    main()
