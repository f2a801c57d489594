"""Admission limits: how big a request's search is, counted from its TSR bounds without building any grid.

`service.api.plan_size` gives the same numbers but builds the grids, which a request with a fine resolution
makes arbitrarily large; these counts are plain arithmetic, so a server can refuse such a request first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from kinematics.tsr import grid_counts
from service.schema import ObjectSpec, ProblemSpec, RegionSpec, Resolution, TSRSpec
from service.settings import Settings


def grid_points(tsr: TSRSpec, resolution: Resolution) -> int:
    """Points of a TSR's deterministic grid at `resolution`, without building it."""
    return math.prod(grid_counts(tsr.Bw, [resolution.metres] * 3 + [resolution.radians] * 3))


@dataclass(frozen=True)
class SearchSize:
    """The keys of `service.api.plan_size`."""

    human_grasps: int
    robot_grasps: int
    handover_poses: int
    candidates: int
    human_ik_targets: int


def search_size(spec: ProblemSpec, obj: ObjectSpec, region: RegionSpec) -> SearchSize:
    """The size of a search over `region` (an evaluation is a region of one pose)."""
    human = sum(grid_points(t, spec.human_resolution) for t in obj.human_grasps)
    robot = sum(grid_points(t, spec.robot_resolution) for t in obj.robot_grasps)
    nx, ny, nz = region.counts
    poses = nx * ny * nz * region.orientations
    return SearchSize(
        human_grasps=human,
        robot_grasps=robot,
        handover_poses=poses,
        candidates=poses * robot,
        human_ik_targets=poses * human + human * len(spec.goals),
    )


class LimitError(ValueError):
    """A search larger than a server limit; the message names the limit, its setting and both numbers."""


def check_limits(size: SearchSize, settings: Settings) -> None:
    """LimitError for the first of the settings' limits that `size` exceeds."""
    poses, robot, human = size.handover_poses, size.robot_grasps, size.human_grasps
    limits = (
        ("max_candidates", size.candidates, "candidates", f"{poses:,} handover poses x {robot:,} robot grasps"),
        ("max_human_ik_targets", size.human_ik_targets, "human IK targets", f"{human:,} human grasps"),
    )
    for name, value, what, why in limits:
        limit = getattr(settings, name)
        if value > limit:
            raise LimitError(
                f"the search has {value:,} {what} ({why}), above this server's limit of {limit:,} "
                f"({name}, {Settings.env_name(name)})"
            )
