"""Capsule models of the person and the PR2, from the solids of their URDF bodies (`kinematics.bodies`): each
solid's bounding capsule (`capsules.shapes`), fixed in its link, placed by the links' frames, with batched
capsule-capsule gaps (`capsules.distance`, the robot side's code too).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import torch

from capsules import distance
from capsules.shapes import bounding_capsules, without_contained
from kinematics.capsule_bounds import least_gaps
from kinematics.human import HumanArm
from kinematics.urdf import LinkGeometry, rpy_matrix


@dataclass(frozen=True)
class CapsuleSet:
    """Capsules fixed in links: `links` [C] the link of each, `start` and `end` [C, 3] its segment in that link,
    `radius` [C] (metres, float64)."""

    links: tuple[str, ...]
    start: torch.Tensor
    end: torch.Tensor
    radius: torch.Tensor

    def __len__(self) -> int:
        return len(self.links)

    def of(self, links: Iterable[str]) -> CapsuleSet:
        """The capsules of `links` only, in this set's order."""
        wanted = set(links)
        keep = [i for i, link in enumerate(self.links) if link in wanted]
        index = torch.tensor(keep, dtype=torch.long)
        return CapsuleSet(tuple(self.links[i] for i in keep), self.start[index], self.end[index], self.radius[index])

    def placed(
        self, frames: Mapping[str, torch.Tensor], reference_T_root: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Segments [..., C, 3] in the frames' root, or in the reference of `reference_T_root` [4, 4] where given:
        `frames[link]` [..., 4, 4] is each link's pose in the root. Entry by entry: batched 3 x 3 products are
        slower than the arithmetic."""
        poses = torch.stack([frames[link] for link in self.links], -3)  # [..., C, 4, 4]
        rotation, origin = poses[..., :3, :3], poses[..., :3, 3]
        segments = []
        for points in (self.start.to(poses.dtype), self.end.to(poses.dtype)):
            placed = origin + sum(rotation[..., :, k] * points[:, k, None] for k in range(3))
            if reference_T_root is not None:
                placed = placed @ reference_T_root[:3, :3].T.to(poses.dtype) + reference_T_root[:3, 3].to(poses.dtype)
            segments.append(placed)
        return segments[0], segments[1]


def link_capsules(bodies: Mapping[str, LinkGeometry]) -> CapsuleSet:
    """The bounding capsules of every link's solids, those inside another of the same link left out."""
    links, starts, ends, radii = [], [], [], []
    for link, geometry in bodies.items():
        solids = [
            capsule
            for shape in geometry.shapes
            for capsule in bounding_capsules(shape.kind, shape.size, rpy_matrix(shape.rpy).tolist(), shape.xyz)
        ]
        for start, end, radius in without_contained(solids):
            links.append(link)
            starts.append(start)
            ends.append(end)
            radii.append(radius)
    return CapsuleSet(
        tuple(links),
        torch.tensor(starts, dtype=torch.float64),
        torch.tensor(ends, dtype=torch.float64),
        torch.tensor(radii, dtype=torch.float64),
    )


def gaps(
    first_segments: tuple[torch.Tensor, torch.Tensor],
    first_radius: torch.Tensor,
    second_segments: tuple[torch.Tensor, torch.Tensor],
    second_radius: torch.Tensor,
) -> torch.Tensor:
    """Gaps [A, B] (metres, negative where they overlap) between placed capsules: segments [A, 3] with radii [A],
    and [B, 3] with [B]."""
    (start1, end1), (start2, end2) = first_segments, second_segments
    return distance.pairwise(start1, end1, first_radius, start2, end2, second_radius, torch)


def body_frames(arm: HumanArm) -> dict[str, torch.Tensor]:
    """The poses [4, 4] of the person's links off the arm's chain (torso, head), in the shoulder frame."""
    frames = {arm.root: torch.eye(4, dtype=torch.float64)}
    for joint in arm.body_joints:  # each joint's parent comes before it
        parent_T_child = torch.eye(4, dtype=torch.float64)
        parent_T_child[:3, :3] = torch.from_numpy(rpy_matrix(joint.rpy))
        parent_T_child[:3, 3] = torch.tensor(joint.xyz, dtype=torch.float64)
        frames[joint.child] = frames[joint.parent] @ parent_T_child
    del frames[arm.root]
    return frames


def least_gap(
    first: CapsuleSet,
    first_segments: tuple[torch.Tensor, torch.Tensor],
    first_at: torch.Tensor,
    second: CapsuleSet,
    second_segments: tuple[torch.Tensor, torch.Tensor],
    second_at: torch.Tensor,
    below: float,
    checked: torch.Tensor | None = None,
) -> torch.Tensor:
    """The least gap [n] over the `checked` [A, B] pairs (all by default) of n pairs of placed sets, the first
    placed as `first_at` [n] of its segments [m, A, 3] and the second as `second_at` [n] of [b, B, 3] (float64):
    exact where it is below `below`, otherwise a lower bound of it that is not. Only the capsule pairs whose
    bounding spheres come closer than `below` get the exact distance (`kinematics.capsule_bounds`): most pairs of
    a person and a robot are far apart."""
    if checked is None:
        checked = torch.ones(len(first), len(second), dtype=torch.bool)
    arrays = []
    for capsules, (start, end) in ((first, first_segments), (second, second_segments)):
        radius = capsules.radius.to(start.dtype)
        arrays += [t.contiguous().numpy() for t in (start, end, radius, (start + end) / 2)]
        arrays.append(((end - start).norm(dim=-1) / 2 + radius).contiguous().numpy())
    gap = torch.empty(first_at.shape[0], dtype=first_segments[0].dtype)
    least_gaps(*arrays[:5], first_at.numpy(), *arrays[5:], second_at.numpy(), checked.numpy(), below, gap.numpy())
    return gap
