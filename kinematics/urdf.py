"""URDF text for a serial chain described by its joints, so any robotics tool can load the project's models."""

from __future__ import annotations

from dataclasses import dataclass
from xml.etree import ElementTree as ET


@dataclass(frozen=True)
class JointSpec:
    """One URDF joint: `origin` places the child link in the parent link at zero joint value."""

    name: str
    parent: str
    child: str
    kind: str  # "revolute", "continuous" or "fixed"
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    lower: float = 0.0
    upper: float = 0.0
    velocity: float = 1.0
    effort: float = 30.0


def _numbers(values: tuple[float, ...]) -> str:
    return " ".join(repr(float(v)) for v in values)


def emit_urdf(robot_name: str, root: str, joints: list[JointSpec]) -> str:
    """URDF of a tree of joints (parents must be `root` or a child named earlier), links without inertia."""
    known = {root}
    robot = ET.Element("robot", name=robot_name)
    ET.SubElement(robot, "link", name=root)
    for joint in joints:
        if joint.parent not in known:
            raise ValueError(f"joint {joint.name!r}: parent link {joint.parent!r} is not defined before it")
        if joint.kind not in ("revolute", "continuous", "fixed"):
            raise ValueError(f"joint {joint.name!r}: unsupported kind {joint.kind!r}")
        known.add(joint.child)
        ET.SubElement(robot, "link", name=joint.child)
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
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
