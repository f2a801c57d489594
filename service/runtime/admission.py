"""Admission: how big a request's search is, counted from its TSR bounds without building any grid, and the
server's limits on it. Plain arithmetic, so that a server refuses an oversized request before any work."""

from __future__ import annotations

import math
from dataclasses import dataclass

from kinematics.tsr import grid_counts
from service.runtime.errors import LimitError
from service.runtime.problems import object_spec
from service.runtime.settings import LimitSettings, Settings
from service.wire import ObjectSpec, ProblemSpec, RegionSpec, Resolution, TSRSpec

ONE_POSE = RegionSpec(counts=(1, 1, 1), orientations=1)  # the region of an evaluation


def grid_points(tsr: TSRSpec, resolution: Resolution) -> int:
    """Points of a TSR's deterministic grid at `resolution`, without building it."""
    return math.prod(grid_counts(tsr.Bw, [resolution.metres] * 3 + [resolution.radians] * 3))


@dataclass(frozen=True)
class SearchSize:
    """Grasps, handover poses, candidates (poses x robot grasps) and human IK targets of a search."""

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


def check_limits(size: SearchSize, limits: LimitSettings) -> None:
    """LimitError for the first of the limits that `size` exceeds."""
    poses, robot, human = size.handover_poses, size.robot_grasps, size.human_grasps
    checks = (
        ("max_candidates", size.candidates, "candidates", f"{poses:,} handover poses x {robot:,} robot grasps"),
        ("max_human_ik_targets", size.human_ik_targets, "human IK targets", f"{human:,} human grasps"),
    )
    for name, value, what, why in checks:
        limit = getattr(limits, name)
        if value > limit:
            raise LimitError(
                f"the search has {value:,} {what} ({why}), above this server's limit of {limit:,} "
                f"(limits.{name}, {Settings.env_name('limits', name)})"
            )


def admit(spec: ProblemSpec, region: RegionSpec, limits: LimitSettings) -> None:
    """RequestError for an unknown object, LimitError for a search over the limits (arithmetic only)."""
    check_limits(search_size(spec, object_spec(spec), region), limits)
