"""Discrete grasp sets: a TSR set turned into a batch of grasp poses in the object frame."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch

from kinematics.tsr import TSR


@dataclass(frozen=True)
class GraspSet:
    """Grasps [K]: `object_T_grasp` [K, 4, 4] (float64) and, for each, the index of its TSR in `names`."""

    object_T_grasp: torch.Tensor
    tsr_index: torch.Tensor
    names: tuple[str, ...]

    def __len__(self) -> int:
        return self.object_T_grasp.shape[0]

    def name(self, k: int) -> str:
        return self.names[int(self.tsr_index[k])]


def discretise(tsrs: Sequence[TSR], resolution: Sequence[float]) -> GraspSet:
    """Every TSR's deterministic grid at `resolution` (largest spacing: metres, radians), concatenated."""
    if not tsrs:
        raise ValueError("grasps: the TSR set is empty")
    poses, index = [], []
    for i, tsr in enumerate(tsrs):
        grid = tsr.grid(resolution=resolution)
        poses.append(tsr.to_transform(grid))
        index.append(torch.full((grid.shape[0],), i, dtype=torch.long))
    return GraspSet(torch.cat(poses), torch.cat(index), tuple(t.name for t in tsrs))
