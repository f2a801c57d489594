"""A small URDF reader for the robot side: the serial chain between two links, and its forward kinematics.

`read_chain(urdf, root, tip)` walks the URDF's tree from `tip` up to `root` and gives the moving joints in order
from the root: name, origin (in the previous moving joint's child link; the fixed joints between composed in),
axis (a unit vector in the joint's frame), limits (None for a continuous joint) and velocity limit, and the fixed
transform from the last moving joint's child link to `tip`. Revolute, continuous and fixed joints only; rotations
of origins are URDF's `rpy` (`Rz(yaw) Ry(pitch) Rx(roll)`). Any problem raises `UrdfError` naming it.

Only the standard library's `xml.etree` and numpy: no torch, no ROS (any robot_description works).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple, Union
from xml.etree import ElementTree as ET

import numpy as np

from clients.errors import ClientError

MOVING = ("revolute", "continuous")
SUPPORTED = (*MOVING, "fixed")
KNOWN = (*SUPPORTED, "prismatic", "floating", "planar")


class UrdfError(ClientError, ValueError):
    """A URDF the reader cannot use: malformed XML, no chain between the links, an unsupported joint, a bad number."""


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


def matrix_rpy(rotation: np.ndarray) -> Tuple[float, float, float]:
    """URDF roll, pitch, yaw of a rotation [3, 3] (pitch in [-pi/2, pi/2]; at +-pi/2, roll carries the rest)."""
    pitch = math.atan2(-rotation[2, 0], math.hypot(rotation[0, 0], rotation[1, 0]))
    if math.hypot(rotation[0, 0], rotation[1, 0]) < 1e-12:  # gimbal lock: only roll -+ yaw is defined
        return math.atan2(-rotation[1, 2], rotation[1, 1]), pitch, 0.0
    return math.atan2(rotation[2, 1], rotation[2, 2]), pitch, math.atan2(rotation[1, 0], rotation[0, 0])


def transform(xyz: Sequence[float], rpy: Sequence[float]) -> np.ndarray:
    """The homogeneous transform [4, 4] of a URDF origin."""
    matrix = np.eye(4)
    matrix[:3, :3], matrix[:3, 3] = rpy_matrix(rpy), xyz
    return matrix


def axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """The rotation [3, 3] by `angle` about the unit vector `axis` (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


@dataclass(frozen=True, eq=False)
class Joint:
    """A moving joint of the chain: `origin` [4, 4] places its frame at zero in the previous moving joint's child
    link (the chain's root for the first), `axis` [3] is a unit vector in that frame, `limits` (lower, upper) in
    radians or None for a continuous joint, `velocity` its velocity limit in rad/s (inf where the URDF gives none)."""

    name: str
    kind: str
    origin: np.ndarray
    axis: np.ndarray
    limits: Optional[Tuple[float, float]]
    velocity: float

    @property
    def xyz(self) -> Tuple[float, float, float]:
        x, y, z = self.origin[:3, 3].tolist()
        return x, y, z

    @property
    def rpy(self) -> Tuple[float, float, float]:
        return matrix_rpy(self.origin[:3, :3])


@dataclass(frozen=True, eq=False)
class Chain:
    """The serial chain from link `root` to link `tip`: its moving `joints` in order and `tip_origin` [4, 4], the
    pose of `tip` in the last moving joint's child link. Arrays per joint: `lower`, `upper` (-inf, inf for a
    continuous joint), `velocity_limits`, `continuous`."""

    root: str
    tip: str
    joints: Tuple[Joint, ...]
    tip_origin: np.ndarray
    joint_names: Tuple[str, ...] = field(init=False)
    continuous: np.ndarray = field(init=False)
    lower: np.ndarray = field(init=False)
    upper: np.ndarray = field(init=False)
    velocity_limits: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        derived = {
            "joint_names": tuple(j.name for j in self.joints),
            "continuous": np.array([j.limits is None for j in self.joints], dtype=bool),
            "lower": np.array([-math.inf if j.limits is None else j.limits[0] for j in self.joints]),
            "upper": np.array([math.inf if j.limits is None else j.limits[1] for j in self.joints]),
            "velocity_limits": np.array([j.velocity for j in self.joints]),
        }
        for name, value in derived.items():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
            object.__setattr__(self, name, value)

    @property
    def dof(self) -> int:
        return len(self.joints)

    def forward(self, q: Union[Sequence[float], np.ndarray]) -> Tuple[np.ndarray, np.ndarray]:
        """Joint values [dof] -> the pose of `tip` in `root` [4, 4] and the geometric Jacobian [6, dof] of `tip`'s
        origin there (linear rows first, then angular)."""
        values = np.asarray(q, dtype=np.float64)
        if values.shape != (self.dof,):
            raise ValueError(f"expected {self.dof} joint values, got shape {values.shape}")
        pose = np.eye(4)
        axes, origins = [], []
        for joint, angle in zip(self.joints, values.tolist()):
            pose = pose @ joint.origin
            axes.append(pose[:3, :3] @ joint.axis)
            origins.append(pose[:3, 3].copy())
            turn = np.eye(4)
            turn[:3, :3] = axis_rotation(joint.axis, angle)
            pose = pose @ turn
        pose = pose @ self.tip_origin
        tip = pose[:3, 3]
        columns = [np.concatenate([np.cross(a, tip - o), a]) for a, o in zip(axes, origins)]
        jacobian = np.array(columns).T if columns else np.zeros((6, 0))
        return pose, jacobian


def _numbers(element: ET.Element, attribute: str, default: str, count: int, where: str) -> List[float]:
    text = element.get(attribute, default)
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise UrdfError(f"{where}: expected {count} finite numbers in {attribute}=, got {text!r}")
    return values


def _number(element: ET.Element, attribute: str, where: str) -> Optional[float]:
    text = element.get(attribute)
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if math.isnan(value):
        raise UrdfError(f"{where}: expected a number in {attribute}=, got {text!r}")
    return value


def _link(joint: ET.Element, tag: str, where: str) -> str:
    element = joint.find(tag)
    name = None if element is None else element.get("link")
    if not name:
        raise UrdfError(f"{where}: no <{tag} link=...>")
    return name


def _origin(joint: ET.Element, where: str) -> np.ndarray:
    element = joint.find("origin")
    if element is None:
        return np.eye(4)
    return transform(_numbers(element, "xyz", "0 0 0", 3, where), _numbers(element, "rpy", "0 0 0", 3, where))


def _moving(joint: ET.Element, kind: str, origin: np.ndarray, where: str) -> Joint:
    name = joint.get("name", "")
    if joint.find("mimic") is not None:
        raise UrdfError(f"{where}: mimic joints are not supported")
    axis_element = joint.find("axis")
    axis = np.array(_numbers(axis_element, "xyz", "1 0 0", 3, where) if axis_element is not None else [1.0, 0.0, 0.0])
    norm = float(np.linalg.norm(axis))
    if norm < 1e-9:
        raise UrdfError(f"{where}: the axis is zero")
    limit = joint.find("limit")
    velocity = _number(limit, "velocity", where) if limit is not None else None
    if velocity is None:
        if kind == "revolute":
            raise UrdfError(f"{where}: a revolute joint needs <limit lower=... upper=... velocity=...>")
        velocity = math.inf
    if not velocity > 0:
        raise UrdfError(f"{where}: the velocity limit must be positive, got {velocity!r}")
    limits: Optional[Tuple[float, float]] = None
    if kind == "revolute":
        assert limit is not None
        lower, upper = (_number(limit, bound, where) for bound in ("lower", "upper"))
        lower, upper = 0.0 if lower is None else lower, 0.0 if upper is None else upper  # URDF's defaults
        if not (math.isfinite(lower) and math.isfinite(upper) and lower <= upper):
            raise UrdfError(f"{where}: expected finite limits with lower <= upper, got [{lower}, {upper}]")
        limits = (lower, upper)
    return Joint(name, kind, origin, axis / norm, limits, velocity)


def read_chain(urdf: Union[str, bytes], root: str, tip: str) -> Chain:
    """The chain of `urdf` (its text) from link `root` to link `tip`; UrdfError naming the problem if there is none."""
    try:
        robot = ET.fromstring(urdf)
    except ET.ParseError as error:
        raise UrdfError(f"urdf: malformed XML: {error}") from error
    if robot.tag != "robot":
        raise UrdfError(f"urdf: expected a <robot> document, got <{robot.tag}>")
    links = {link.get("name") for link in robot.findall("link")}
    for name, what in ((root, "root"), (tip, "tip")):
        if name not in links:
            raise UrdfError(f"urdf: no link {name!r} (the chain's {what}) in robot {robot.get('name')!r}")
    parent_joint: Dict[str, ET.Element] = {}
    for joint in robot.findall("joint"):
        where = f"urdf: joint {joint.get('name')!r}"
        child = _link(joint, "child", where)
        if child in parent_joint:
            other = parent_joint[child].get("name")
            raise UrdfError(f"{where}: link {child!r} is already the child of joint {other!r}")
        parent_joint[child] = joint
    path: List[ET.Element] = []  # the joints from tip up to root
    link = tip
    while link != root:
        above = parent_joint.get(link)
        if above is None or len(path) > len(parent_joint):
            raise UrdfError(f"urdf: no chain from link {root!r} to link {tip!r} (link {link!r} is not below {root!r})")
        path.append(above)
        link = _link(above, "parent", f"urdf: joint {above.get('name')!r}")
    joints: List[Joint] = []
    fixed = np.eye(4)  # the fixed joints since the last moving one
    for joint in reversed(path):
        where = f"urdf: joint {joint.get('name')!r}"
        kind = joint.get("type", "")
        if kind not in SUPPORTED:
            known = "" if kind in KNOWN else " (no URDF joint type)"
            raise UrdfError(f"{where}: type {kind!r}{known} is not supported (only {', '.join(SUPPORTED)})")
        origin = fixed @ _origin(joint, where)
        if kind == "fixed":
            fixed = origin
        else:
            joints.append(_moving(joint, kind, origin, where))
            fixed = np.eye(4)
    return Chain(root, tip, tuple(joints), fixed)
