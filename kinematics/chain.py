"""A serial arm defined by a URDF: its pytorch-kinematics chain, and batched forward kinematics of that chain in a
compiled kernel (pytorch-kinematics' own costs ~0.8 ms a call in Python and ~3 us a configuration, where the
collision checks place the arm's capsules at thousands of configurations per candidate)."""

from __future__ import annotations

import functools
import itertools
import math
from xml.etree import ElementTree as ET

import numpy as np
import pytorch_kinematics as pk
import torch
from pytorch_kinematics.urdf_parser_py.urdf import URDF

from kinematics.compiled import kernel
from kinematics.se3 import check_configurations, invert


@kernel()
def chain_frames(q, parent_T_frame, joint, axes, out):  # fmt: skip
    """Every frame's pose in the root into out [B, F, 4, 4] for configurations q [B, dof] (float64): frame f is
    `parent_T_frame[f]` [F, 4, 4] (its pose at q = 0 in the frame before it) turned by joint `joint[f]` (-1:
    fixed) about its unit axis `axes[joint[f]]` [dof, 3]. The arrays are read by index, not through views of a
    frame (each view costs its reference count's atomic operations, `kinematics.compiled`)."""
    L, R = np.empty((3, 4)), np.empty((3, 3))  # L: parent_T_frame[f] @ [R(axis, q), 0; 0, 1]
    for b in range(q.shape[0]):
        for f in range(parent_T_frame.shape[0]):
            j = joint[f]
            if j < 0:
                for r in range(3):
                    for k in range(4):
                        L[r, k] = parent_T_frame[f, r, k]
            else:
                x, y, z = axes[j, 0], axes[j, 1], axes[j, 2]
                c, s = math.cos(q[b, j]), math.sin(q[b, j])
                t = 1.0 - c
                R[0, 0], R[0, 1], R[0, 2] = t * x * x + c, t * x * y - s * z, t * x * z + s * y
                R[1, 0], R[1, 1], R[1, 2] = t * x * y + s * z, t * y * y + c, t * y * z - s * x
                R[2, 0], R[2, 1], R[2, 2] = t * x * z - s * y, t * y * z + s * x, t * z * z + c
                for r in range(3):
                    for k in range(3):
                        L[r, k] = (
                            parent_T_frame[f, r, 0] * R[0, k]
                            + parent_T_frame[f, r, 1] * R[1, k]
                            + parent_T_frame[f, r, 2] * R[2, k]
                        )
                    L[r, 3] = parent_T_frame[f, r, 3]
            if f == 0:
                for r in range(3):
                    for k in range(4):
                        out[b, f, r, k] = L[r, k]
            else:
                for r in range(3):
                    for k in range(4):
                        out[b, f, r, k] = (
                            out[b, f - 1, r, 0] * L[0, k]
                            + out[b, f - 1, r, 1] * L[1, k]
                            + out[b, f - 1, r, 2] * L[2, k]
                        )
                    out[b, f, r, 3] += out[b, f - 1, r, 3]  # the parent's origin
            out[b, f, 3, 0], out[b, f, 3, 1], out[b, f, 3, 2], out[b, f, 3, 3] = 0.0, 0.0, 0.0, 1.0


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

    @functools.cached_property
    def _frame_tables(self) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
        """The chain's frame names, root first, and `chain_frames`' parent_T_frame, joint and axes: read off the
        float64 chain, its frames at q = 0 and its joints."""
        chain = self.chain(torch.float64)
        names = chain.get_frame_names(exclude_fixed=False)
        at_zero = chain.forward_kinematics(torch.zeros(1, self.dof, dtype=torch.float64), end_only=False)
        root_T_frame = [at_zero[name].get_matrix()[0] for name in names]
        parent_T_frame = [root_T_frame[0]] + [invert(a) @ b for a, b in itertools.pairwise(root_T_frame)]
        joints = [chain.find_frame(name).joint for name in names]
        joint = [-1 if j.joint_type == "fixed" else self.joint_names.index(j.name) for j in joints]
        axes = np.zeros((self.dof, 3))
        for j in joints:
            if j.joint_type != "fixed":
                axes[self.joint_names.index(j.name)] = j.axis.to(torch.float64).numpy()
        return names, torch.stack(parent_T_frame).numpy(), np.array(joint, dtype=np.int64), axes

    def frames(self, q: torch.Tensor) -> dict[str, torch.Tensor]:
        """Every link's pose [..., 4, 4] in `root`, root to tip, for configurations q [..., dof] (computed in
        float64, returned in q's dtype)."""
        names, parent_T_frame, joint, axes = self._frame_tables
        flat = q.detach().reshape(-1, self.dof).to(torch.float64).contiguous()
        out = np.empty((flat.shape[0], len(names), 4, 4))
        chain_frames(flat.numpy(), parent_T_frame, joint, axes, out)
        root_T_frame = torch.from_numpy(out).to(q.dtype).reshape(*q.shape[:-1], len(names), 4, 4)
        return {name: root_T_frame[..., f, :, :] for f, name in enumerate(names)}

    def link_positions(self, q: torch.Tensor) -> torch.Tensor:
        """Origins of every link from root to tip [..., L, 3] in `root` (for drawing the arm)."""
        check_configurations(q, self.dof)
        return torch.stack([frame[..., :3, 3] for frame in self.frames(q).values()], -2)

    def forward(self, q: torch.Tensor) -> torch.Tensor:
        """Joint values [..., dof] -> pose of `tip` in `root` [..., 4, 4], in q's dtype."""
        check_configurations(q, self.dof)
        return self.frames(q)[self.tip]
