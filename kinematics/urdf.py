"""URDF text for a tree of joints, with each link's visual and collision shapes and the inertia of those shapes,
so that any robotics tool can load the project's models and draw them."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from xml.etree import ElementTree as ET

import numpy as np

Vector = tuple[float, float, float]
Colour = tuple[float, float, float, float]


@dataclass(frozen=True)
class JointSpec:
    """One URDF joint: `origin` places the child link in the parent link at zero joint value."""

    name: str
    parent: str
    child: str
    kind: str  # "revolute", "continuous" or "fixed"
    xyz: Vector = (0.0, 0.0, 0.0)
    rpy: Vector = (0.0, 0.0, 0.0)
    axis: Vector = (0.0, 0.0, 1.0)
    lower: float = 0.0
    upper: float = 0.0
    velocity: float = 1.0
    effort: float = 30.0


@dataclass(frozen=True)
class Shape:
    """A solid in its link: `kind` "box" (`size` the three sides), "cylinder" (`size` radius and length, the axis
    along z of its origin) or "sphere" (`size` the radius), centred at `xyz` and turned by URDF's `rpy`."""

    kind: str
    size: tuple[float, ...]
    xyz: Vector = (0.0, 0.0, 0.0)
    rpy: Vector = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        sizes = {"box": 3, "cylinder": 2, "sphere": 1}
        if self.kind not in sizes:
            raise ValueError(f"shape: unsupported kind {self.kind!r}; expected one of {sorted(sizes)}")
        if len(self.size) != sizes[self.kind] or not all(math.isfinite(s) and s > 0 for s in self.size):
            raise ValueError(f"{self.kind}: expected {sizes[self.kind]} finite sizes > 0, got {self.size!r}")

    @property
    def volume(self) -> float:
        if self.kind == "box":
            return math.prod(self.size)
        if self.kind == "cylinder":
            radius, length = self.size
            return math.pi * radius**2 * length
        return 4 / 3 * math.pi * self.size[0] ** 3

    def inertia(self, mass: float) -> np.ndarray:
        """The inertia tensor [3, 3] about the centre, in the shape's own frame, of a uniform solid of `mass`."""
        if self.kind == "box":
            x, y, z = self.size
            return mass / 12 * np.diag([y**2 + z**2, x**2 + z**2, x**2 + y**2])
        if self.kind == "cylinder":
            radius, length = self.size
            side = mass * (3 * radius**2 + length**2) / 12
            return np.diag([side, side, mass * radius**2 / 2])
        return np.eye(3) * 2 / 5 * mass * self.size[0] ** 2


@dataclass(frozen=True)
class LinkGeometry:
    """What a link looks like and weighs: `shapes` are both its visual and its collision geometry, drawn in
    `material` (`colour` RGBA); `mass` (kg) is spread over the shapes by volume, for the link's inertial."""

    shapes: tuple[Shape, ...]
    mass: float
    material: str
    colour: Colour

    def __post_init__(self) -> None:
        if not self.shapes:
            raise ValueError("link geometry: expected at least one shape")
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f"link geometry: expected a finite mass > 0 kg, got {self.mass!r}")


def rpy_matrix(rpy: Sequence[float]) -> np.ndarray:
    """The rotation [3, 3] of URDF roll, pitch, yaw: `Rz(yaw) @ Ry(pitch) @ Rx(roll)`."""
    (cr, cp, cy), (sr, sp, sy) = ([f(angle) for angle in rpy] for f in (math.cos, math.sin))
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _vector(values: Sequence[float] | np.ndarray) -> Vector:
    x, y, z = (float(v) for v in values)
    return x, y, z


def capsule(start: Sequence[float], end: Sequence[float], radius: float) -> tuple[Shape, ...]:
    """A capsule from `start` to `end` (link coordinates): a cylinder with a sphere at each end (URDF has no
    capsule that every parser reads)."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    axis = b - a
    length = float(np.linalg.norm(axis))
    if length == 0:
        raise ValueError("capsule: start and end coincide")
    x, y, z = axis / length
    # The cylinder's z onto the axis: pitch about y, then yaw about z.
    rpy = (0.0, math.acos(max(-1.0, min(1.0, z))), math.atan2(y, x))
    ends = [Shape("sphere", (radius,), _vector(point)) for point in (a, b)]
    return (Shape("cylinder", (radius, length), _vector((a + b) / 2), rpy), *ends)


def inertial(geometry: LinkGeometry) -> tuple[np.ndarray, np.ndarray]:
    """The centre of mass [3] and the inertia tensor about it [3, 3], in the link, of the shapes as uniform
    solids sharing the mass by volume (overlaps counted twice)."""
    volumes = np.array([shape.volume for shape in geometry.shapes])
    masses = geometry.mass * volumes / volumes.sum()
    centres = np.array([shape.xyz for shape in geometry.shapes])
    centre = masses @ centres / geometry.mass
    total = np.zeros((3, 3))
    for shape, mass, position in zip(geometry.shapes, masses, centres, strict=True):
        rotation = rpy_matrix(shape.rpy)
        offset = position - centre
        total += rotation @ shape.inertia(mass) @ rotation.T + mass * (
            offset @ offset * np.eye(3) - np.outer(offset, offset)
        )
    total[np.abs(total) < 1e-12 * np.abs(total).max()] = 0.0  # products of inertia that are rounding noise
    return centre, total


def _numbers(values: Sequence[float] | np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in values)


def _add_geometry(link: ET.Element, geometry: LinkGeometry) -> None:
    centre, inertia = inertial(geometry)
    element = ET.SubElement(link, "inertial")
    ET.SubElement(element, "origin", xyz=_numbers(centre), rpy="0.0 0.0 0.0")
    ET.SubElement(element, "mass", value=repr(geometry.mass))
    ET.SubElement(
        element,
        "inertia",
        {f"i{a}{b}": repr(float(inertia[i, j])) for i, a in enumerate("xyz") for j, b in enumerate("xyz") if j >= i},
    )
    for role in ("visual", "collision"):
        for shape in geometry.shapes:
            element = ET.SubElement(link, role)
            ET.SubElement(element, "origin", xyz=_numbers(shape.xyz), rpy=_numbers(shape.rpy))
            solid = ET.SubElement(ET.SubElement(element, "geometry"), shape.kind)
            if shape.kind == "box":
                solid.set("size", _numbers(shape.size))
            elif shape.kind == "cylinder":
                solid.set("radius", repr(shape.size[0]))
                solid.set("length", repr(shape.size[1]))
            else:
                solid.set("radius", repr(shape.size[0]))
            if role == "visual":
                material = ET.SubElement(element, "material", name=geometry.material)
                ET.SubElement(material, "color", rgba=_numbers(geometry.colour))


def emit_urdf(
    robot_name: str, root: str, joints: list[JointSpec], geometry: Mapping[str, LinkGeometry] | None = None
) -> str:
    """URDF of a tree of joints (parents must be `root` or a child named earlier); the links named in `geometry`
    get its visual, collision and inertial elements, the others a massless inertial."""
    geometry = geometry or {}
    known = {root}
    robot = ET.Element("robot", name=robot_name)
    links = {root: ET.SubElement(robot, "link", name=root)}
    for joint in joints:
        if joint.parent not in known:
            raise ValueError(f"joint {joint.name!r}: parent link {joint.parent!r} is not defined before it")
        if joint.kind not in ("revolute", "continuous", "fixed"):
            raise ValueError(f"joint {joint.name!r}: unsupported kind {joint.kind!r}")
        known.add(joint.child)
        links[joint.child] = ET.SubElement(robot, "link", name=joint.child)
        element = ET.SubElement(robot, "joint", name=joint.name, type=joint.kind)
        ET.SubElement(element, "parent", link=joint.parent)
        ET.SubElement(element, "child", link=joint.child)
        ET.SubElement(element, "origin", xyz=_numbers(joint.xyz), rpy=_numbers(joint.rpy))
        if joint.kind == "fixed":
            continue
        ET.SubElement(element, "axis", xyz=_numbers(joint.axis))
        limit = {"effort": repr(joint.effort), "velocity": repr(joint.velocity)}
        if joint.kind == "revolute":
            limit |= {"lower": repr(joint.lower), "upper": repr(joint.upper)}
        ET.SubElement(element, "limit", limit)
    unknown = sorted(set(geometry) - known)
    if unknown:
        raise ValueError(f"geometry for links that are not in the tree: {unknown}")
    for name, link in links.items():
        if name in geometry:
            _add_geometry(link, geometry[name])
        else:  # massless, said so: some parsers give a link without an inertial a mass of 1 kg
            element = ET.SubElement(link, "inertial")
            ET.SubElement(element, "mass", value="0.0")
            ET.SubElement(element, "inertia", dict.fromkeys(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), "0.0"))
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
