"""Generate the WABIAN-2-class humanoid URDF from its documented dimensions.

The URDF in ``urdf/wabian2.urdf`` is produced by this module from ``urdf/wabian2_dimensions.yaml``,
so every number in the model has one documented home and a source. Regenerate with::

    launch_scripts/friction_walk generate-urdf

Inertias are those of the solid primitive (box or cylinder) with the segment's mass, so that the
collision shape, the mass distribution and the visual agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence
from xml.sax.saxutils import quoteattr

import yaml

from friction_walk.paths import URDF_DIMENSIONS
from friction_walk.errors import FrictionWalkError

Vec3 = Sequence[float]

#: Camera optical frame orientation (z forward, x right, y down) relative to a REP 103 body frame.
OPTICAL_RPY = (-math.pi / 2.0, 0.0, -math.pi / 2.0)

_COLORS = {
    "structure": (0.75, 0.75, 0.78, 1.0),
    "actuator": (0.25, 0.25, 0.30, 1.0),
    "sole": (0.10, 0.10, 0.10, 1.0),
    "sensor": (0.15, 0.15, 0.15, 1.0),
}


class UrdfGenerationError(FrictionWalkError):
    """The dimensions file is malformed."""


@dataclass(frozen=True)
class Shape:
    """A primitive: ``box`` (size) or ``cylinder`` (radius, length along the local z axis)."""

    kind: str
    dims: tuple[float, ...]
    xyz: Vec3 = (0.0, 0.0, 0.0)
    color: str = "structure"

    def inertia(self, mass: float) -> tuple[float, float, float]:
        """Principal moments [kg·m²] of the solid primitive of this ``mass``, about its centre."""
        if self.kind == "box":
            a, b, c = self.dims
            return (mass * (b * b + c * c) / 12.0, mass * (a * a + c * c) / 12.0, mass * (a * a + b * b) / 12.0)
        r, h = self.dims
        lateral = mass * (3.0 * r * r + h * h) / 12.0
        return (lateral, lateral, mass * r * r / 2.0)

    def geometry_xml(self) -> str:
        if self.kind == "box":
            return '<box size="%s"/>' % _fmt(self.dims)
        return '<cylinder radius="%s" length="%s"/>' % (_num(self.dims[0]), _num(self.dims[1]))


@dataclass
class Link:
    name: str
    mass: float
    shape: Shape | None = None
    collide: bool = True


@dataclass
class Joint:
    name: str
    parent: str
    child: str
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    axis: Vec3 | None = None  # None = fixed joint
    limits: Sequence[float] = ()  # lower, upper [rad], velocity [rad/s], effort [N·m]


@dataclass
class RobotSpec:
    name: str
    links: list[Link] = field(default_factory=list)
    joints: list[Joint] = field(default_factory=list)


def _num(x: float) -> str:
    return repr(float(round(x, 12)))


def _fmt(v: Sequence[float]) -> str:
    return " ".join(_num(x) for x in v)


def _mirror(v: Vec3, side: str) -> tuple[float, float, float]:
    return (v[0], v[1] if side == "l" else -v[1], v[2])


def _side_limits(lim: Sequence[float], side: str, mirrored: bool) -> list[float]:
    """Mirror a joint range for the right side when the axis sense flips with the side."""
    lo, hi, vel, eff = lim
    if side == "r" and mirrored:
        lo, hi = -hi, -lo
    return [lo, hi, vel, eff]


def build_spec(dims: dict) -> RobotSpec:
    """Turn the dimensions dictionary into links and joints."""
    try:
        return _build_spec(dims)
    except (KeyError, TypeError, ValueError) as exc:
        msg = f"malformed robot dimensions: {exc!r}"
        raise UrdfGenerationError(msg) from exc


def _build_spec(d: dict) -> RobotSpec:
    spec = RobotSpec(name="wabian2")
    add_link, add_joint = spec.links.append, spec.joints.append
    base = d["base"]
    add_link(Link("base_link", base["mass"], Shape("box", tuple(base["box"]), base["box_center"])))

    leg = d["leg"]
    m, lim = leg["masses"], leg["limits"]
    l1, l2, ha = leg["thigh_length"], leg["shank_length"], leg["ankle_height"]
    sole = leg["sole"]
    sc = leg["sole_center"]
    for s in ("l", "r"):
        add_link(Link(f"{s}_hip_yaw_link", m["hip_yaw_link"], Shape("cylinder", (0.05, 0.06), (0, 0, 0.03), "actuator"), False))
        add_link(Link(f"{s}_hip_roll_link", m["hip_roll_link"], Shape("box", (0.10, 0.08, 0.08), (0, 0, 0), "actuator"), False))
        add_link(Link(f"{s}_thigh", m["thigh"], Shape("cylinder", (leg["thigh_radius"], l1), (0, 0, -l1 / 2))))
        add_link(Link(f"{s}_shank", m["shank"], Shape("cylinder", (leg["shank_radius"], l2), (0, 0, -l2 / 2))))
        add_link(Link(f"{s}_ankle_pitch_link", m["ankle_pitch_link"], Shape("box", (0.06, 0.06, 0.06), (0, 0, 0), "actuator"), False))
        foot_c = _mirror((sc[0], sc[1], -ha + sole[2] / 2.0), s)
        add_link(Link(f"{s}_foot", m["foot"], Shape("box", tuple(sole), foot_c, "sole")))
        add_link(Link(f"{s}_sole", d["frame_mass"]))
        add_joint(Joint(f"{s}_hip_yaw", "base_link", f"{s}_hip_yaw_link", _mirror(leg["hip_offset"], s), axis=(0, 0, 1),
                        limits=_side_limits(lim["hip_yaw"], s, True)))
        add_joint(Joint(f"{s}_hip_roll", f"{s}_hip_yaw_link", f"{s}_hip_roll_link", axis=(1, 0, 0),
                        limits=_side_limits(lim["hip_roll"], s, True)))
        add_joint(Joint(f"{s}_hip_pitch", f"{s}_hip_roll_link", f"{s}_thigh", axis=(0, 1, 0),
                        limits=_side_limits(lim["hip_pitch"], s, False)))
        add_joint(Joint(f"{s}_knee_pitch", f"{s}_thigh", f"{s}_shank", (0, 0, -l1), axis=(0, 1, 0),
                        limits=_side_limits(lim["knee_pitch"], s, False)))
        add_joint(Joint(f"{s}_ankle_pitch", f"{s}_shank", f"{s}_ankle_pitch_link", (0, 0, -l2), axis=(0, 1, 0),
                        limits=_side_limits(lim["ankle_pitch"], s, False)))
        add_joint(Joint(f"{s}_ankle_roll", f"{s}_ankle_pitch_link", f"{s}_foot", axis=(1, 0, 0),
                        limits=_side_limits(lim["ankle_roll"], s, True)))
        add_joint(Joint(f"{s}_sole_joint", f"{s}_foot", f"{s}_sole", (0, 0, -ha)))

    trunk = d["trunk"]
    tm, tl = trunk["masses"], trunk["limits"]
    add_link(Link("trunk_yaw_link", tm["trunk_yaw_link"], Shape("cylinder", (0.06, 0.06), (0, 0, 0), "actuator"), False))
    add_link(Link("torso", tm["torso"], Shape("box", tuple(trunk["torso_box"]), trunk["torso_box_center"])))
    add_joint(Joint("trunk_yaw", "base_link", "trunk_yaw_link", trunk["waist_offset"], axis=(0, 0, 1), limits=tl["trunk_yaw"]))
    add_joint(Joint("trunk_roll", "trunk_yaw_link", "torso", axis=(1, 0, 0), limits=tl["trunk_roll"]))

    arm = d["arm"]
    am, al = arm["masses"], arm["limits"]
    lu, lf = arm["upper_arm_length"], arm["forearm_length"]
    for s in ("l", "r"):
        add_link(Link(f"{s}_shoulder_pitch_link", am["shoulder_pitch_link"], Shape("cylinder", (0.04, 0.06), (0, 0, 0), "actuator"), False))
        add_link(Link(f"{s}_shoulder_roll_link", am["shoulder_roll_link"], Shape("box", (0.07, 0.07, 0.07), (0, 0, 0), "actuator"), False))
        add_link(Link(f"{s}_upper_arm", am["upper_arm"], Shape("cylinder", (arm["upper_arm_radius"], lu), (0, 0, -lu / 2))))
        add_link(Link(f"{s}_forearm", am["forearm"], Shape("cylinder", (arm["forearm_radius"], lf), (0, 0, -lf / 2))))
        add_joint(Joint(f"{s}_shoulder_pitch", "torso", f"{s}_shoulder_pitch_link", _mirror(arm["shoulder_offset"], s),
                        axis=(0, 1, 0), limits=_side_limits(al["shoulder_pitch"], s, False)))
        add_joint(Joint(f"{s}_shoulder_roll", f"{s}_shoulder_pitch_link", f"{s}_shoulder_roll_link", axis=(1, 0, 0),
                        limits=_side_limits(al["shoulder_roll"], s, True)))
        add_joint(Joint(f"{s}_shoulder_yaw", f"{s}_shoulder_roll_link", f"{s}_upper_arm", axis=(0, 0, 1),
                        limits=_side_limits(al["shoulder_yaw"], s, True)))
        add_joint(Joint(f"{s}_elbow_pitch", f"{s}_upper_arm", f"{s}_forearm", (0, 0, -lu), axis=(0, 1, 0),
                        limits=_side_limits(al["elbow_pitch"], s, False)))

    head = d["head"]
    hm, hl = head["masses"], head["limits"]
    add_link(Link("neck_yaw_link", hm["neck_yaw_link"], Shape("cylinder", (0.04, 0.05), (0, 0, 0), "actuator"), False))
    add_link(Link("head", hm["head"], Shape("box", tuple(head["head_box"]), head["head_box_center"], "sensor")))
    add_link(Link("multisense/head", d["frame_mass"]))
    add_joint(Joint("neck_yaw", "torso", "neck_yaw_link", head["neck_offset"], axis=(0, 0, 1), limits=hl["neck_yaw"]))
    add_joint(Joint("neck_pitch", "neck_yaw_link", "head", axis=(0, 1, 0), limits=hl["neck_pitch"]))
    add_joint(Joint("multisense/head_joint", "head", "multisense/head", head["camera_center"]))
    half_b = head["stereo_baseline"] / 2.0
    for cam, y in (("left", half_b), ("right", -half_b)):
        add_link(Link(f"multisense/{cam}_camera_frame", d["frame_mass"]))
        add_link(Link(f"multisense/{cam}_camera_optical_frame", d["frame_mass"]))
        add_joint(Joint(f"multisense/{cam}_camera_joint", "multisense/head", f"multisense/{cam}_camera_frame", (0, y, 0)))
        add_joint(Joint(f"multisense/{cam}_camera_optical_joint", f"multisense/{cam}_camera_frame",
                        f"multisense/{cam}_camera_optical_frame", rpy=OPTICAL_RPY))
    return spec


def _link_xml(link: Link) -> str:
    out = [f"  <link name={quoteattr(link.name)}>"]
    sh = link.shape
    if sh is not None:
        ixx, iyy, izz = sh.inertia(link.mass)
        color = _COLORS[sh.color]
        out.append(f'    <inertial><origin xyz="{_fmt(sh.xyz)}" rpy="0 0 0"/><mass value="{_num(link.mass)}"/>'
                   f'<inertia ixx="{_num(ixx)}" ixy="0" ixz="0" iyy="{_num(iyy)}" iyz="0" izz="{_num(izz)}"/></inertial>')
        out.append(f'    <visual><origin xyz="{_fmt(sh.xyz)}" rpy="0 0 0"/><geometry>{sh.geometry_xml()}</geometry>'
                   f'<material name="{sh.color}"><color rgba="{_fmt(color)}"/></material></visual>')
        if link.collide:
            out.append(f'    <collision><origin xyz="{_fmt(sh.xyz)}" rpy="0 0 0"/><geometry>{sh.geometry_xml()}</geometry></collision>')
    else:
        # An explicit zero inertial: without it PyBullet would invent a 1 kg mass for the frame.
        out.append(f'    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{_num(link.mass)}"/>'
                   '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>')
    out.append("  </link>")
    return "\n".join(out)


def _joint_xml(j: Joint) -> str:
    kind = "fixed" if j.axis is None else "revolute"
    out = [f"  <joint name={quoteattr(j.name)} type=\"{kind}\">",
           f"    <parent link={quoteattr(j.parent)}/><child link={quoteattr(j.child)}/>",
           f'    <origin xyz="{_fmt(j.xyz)}" rpy="{_fmt(j.rpy)}"/>']
    if j.axis is not None:
        lo, hi, vel, eff = j.limits
        out.append(f'    <axis xyz="{_fmt(j.axis)}"/>')
        out.append(f'    <limit lower="{_num(lo)}" upper="{_num(hi)}" velocity="{_num(vel)}" effort="{_num(eff)}"/>')
    out.append("  </joint>")
    return "\n".join(out)


def spec_to_urdf(spec: RobotSpec) -> str:
    header = ("<?xml version=\"1.0\"?>\n"
              "<!-- GENERATED by friction_walk.model.urdf_gen from urdf/wabian2_dimensions.yaml: edit that\n"
              "     file and run `launch_scripts/friction_walk generate-urdf`, do not edit this one. -->\n")
    body = [_link_xml(link) for link in spec.links] + [_joint_xml(j) for j in spec.joints]
    return header + f'<robot name="{spec.name}">\n' + "\n".join(body) + "\n</robot>\n"


def generate_urdf(dimensions_file: Path = URDF_DIMENSIONS) -> str:
    """The URDF text for the dimensions in ``dimensions_file``."""
    try:
        dims = yaml.safe_load(Path(dimensions_file).read_text())
    except (OSError, yaml.YAMLError) as exc:
        msg = f"cannot read robot dimensions {dimensions_file}: {exc}"
        raise UrdfGenerationError(msg) from exc
    if not isinstance(dims, dict):
        msg = f"{dimensions_file}: expected a mapping of robot dimensions"
        raise UrdfGenerationError(msg)
    return spec_to_urdf(build_spec(dims))
