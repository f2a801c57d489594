"""A serial arm defined by a URDF, with batched forward kinematics through pytorch-kinematics."""

from __future__ import annotations

import math
from xml.etree import ElementTree as ET

import pytorch_kinematics as pk
import torch
from pytorch_kinematics.urdf_parser_py.urdf import URDF

from kinematics.se3 import check_configurations


def kinematic_urdf(urdf: str) -> bytes:
    """The URDF without its links' visual, collision and inertial elements: what forward kinematics needs, which
    pytorch-kinematics parses in a fraction of the time it takes over the bodies."""
    try:
        robot = ET.fromstring(urdf)
    except ET.ParseError as error:
        raise ValueError(f"urdf: not well-formed XML: {error}") from error
    for link in robot.iter("link"):
        for element in [e for e in link if e.tag in ("visual", "collision", "inertial")]:
            link.remove(element)
    return ET.tostring(robot)


class SerialArm:
    """The chain of a URDF from link `root` to link `tip`: joint names, limits, and forward kinematics.

    Joint limits are read from the URDF text in float64 (pytorch-kinematics rounds the numbers it parses to
    float32). Continuous joints have limits (-inf, inf); `continuous` marks them.
    """

    def __init__(self, urdf: str, tip: str, root: str):
        self.urdf = urdf
        self.root = root
        self.tip = tip
        self._chains: dict[torch.dtype, pk.SerialChain] = {}
        self._kinematic = kinematic_urdf(urdf)
        try:
            joints = {j.name: j for j in URDF.from_xml_string(self._kinematic).joints}
            names = pk.build_serial_chain_from_urdf(self._kinematic, tip, root).get_joint_parameter_names()
        except Exception as error:  # the parsers raise assorted types; report them as one
            raise ValueError(f"urdf: cannot build a chain from {root!r} to {tip!r}: {error}") from error
        moving = [joints[name] for name in names]
        unsupported = [j.name for j in moving if j.type not in ("revolute", "continuous")]
        if unsupported:
            raise ValueError(f"urdf: only revolute and continuous joints are supported, not {unsupported}")
        self.joint_names: list[str] = names
        self.dof = len(names)
        self.continuous = torch.tensor([j.type == "continuous" for j in moving])
        self.joint_limits = torch.tensor(
            [[-math.inf, math.inf] if j.type == "continuous" else [j.limit.lower, j.limit.upper] for j in moving],
            dtype=torch.float64,
        )
        self.sampling_limits = self.joint_limits.clone()
        self.sampling_limits[self.continuous] = torch.tensor([-math.pi, math.pi], dtype=torch.float64)

    def chain(self, dtype: torch.dtype = torch.float64) -> pk.SerialChain:
        """The pytorch-kinematics chain of this arm in `dtype` (built once per dtype from `urdf`).

        Its `low`/`high` are replaced by the exact limits: the library reads a continuous joint's as (0, 0).
        """
        if dtype not in self._chains:
            chain = pk.build_serial_chain_from_urdf(self._kinematic, self.tip, self.root).to(dtype=dtype)
            chain.low = self.joint_limits[:, 0].to(dtype)
            chain.high = self.joint_limits[:, 1].to(dtype)
            self._chains[dtype] = chain
        return self._chains[dtype]

    def within_limits(self, q: torch.Tensor, tolerance: float = 0.0) -> torch.Tensor:
        """[..., dof] -> [...]: every joint value within its limits (continuous joints always are)."""
        limits = self.joint_limits.to(q.dtype)
        return ((q >= limits[:, 0] - tolerance) & (q <= limits[:, 1] + tolerance)).all(-1)

    def link_positions(self, q: torch.Tensor) -> torch.Tensor:
        """Origins of every link from root to tip [..., L, 3] in `root` (for drawing the arm)."""
        check_configurations(q, self.dof)
        flat = q.reshape(-1, self.dof)
        frames = self.chain(q.dtype).forward_kinematics(flat, end_only=False)
        positions = torch.stack([frames[name].get_matrix()[:, :3, 3] for name in frames], 1)
        return positions.reshape(*q.shape[:-1], -1, 3)

    def forward(self, q: torch.Tensor) -> torch.Tensor:
        """Joint values [..., dof] -> pose of `tip` in `root` [..., 4, 4], in q's dtype."""
        check_configurations(q, self.dof)
        flat = q.reshape(-1, self.dof)
        root_T_tip = self.chain(q.dtype).forward_kinematics(flat, end_only=True).get_matrix()
        return root_T_tip.reshape(*q.shape[:-1], 4, 4)
