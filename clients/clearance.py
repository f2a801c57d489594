"""The robot side's check of a trajectory against the person: the PR2's capsules from its URDF, the person's
from the plan, and the gaps between them along the trajectory at a stated time resolution.

- The PR2's capsules: the bounding capsule of every collision solid (box, cylinder, sphere) of the links of the
  arm's chain (`clients.urdf.ChainLink`), by the same rule as the planner's (`capsules.shapes`); a link whose
  collision is a mesh cannot be checked, and the check says so.
- The person's capsules: the plan's `person_capsules`, in `world` (the body at the planned placement, the arm in
  its likeliest configuration at the handover), each with the PR2 links it is not checked against (the hand
  against the gripper: the grasp conflicts decided them).
- The arm's root in `world` follows from the plan: `world_T_tool` and the forward kinematics of `robot_q`.
- The trajectory is sampled every `step_s` seconds between its points by cubic Hermite interpolation of their
  positions and velocities, and at every point.

numpy only; the distances are `capsules.distance`, the planner's code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Sequence, Tuple

import numpy as np

from capsules import distance
from capsules.shapes import bounding_capsules, without_contained
from clients.messages import JointTrajectory
from clients.urdf import Chain
from service.wire import Capsule, PlannedPose


@dataclass(frozen=True)
class CapsuleSet:
    """Capsules: `links` [C] the link of each, `start` and `end` [C, 3] (in the link, or placed), `radius` [C]."""

    links: Tuple[str, ...]
    start: np.ndarray
    end: np.ndarray
    radius: np.ndarray


@dataclass(frozen=True)
class Closest:
    """The closest robot-person pair at `time_s` along a trajectory and their gap (metres)."""

    robot_link: str
    person_link: str
    distance: float
    time_s: float


def robot_capsules(arm: Chain) -> CapsuleSet:
    """The bounding capsules of the collision solids of the chain's links (those inside another of the same link
    left out); ValueError naming a link whose collision is not a box, cylinder or sphere."""
    links: List[str] = []
    rows = []
    for link in arm.links:
        if link.unusable:
            raise ValueError(f"the PR2's capsules: {link.unusable}")
        solids = [
            capsule
            for kind, size, rotation, centre in link.solids
            for capsule in bounding_capsules(kind, size, rotation.tolist(), centre.tolist())
        ]
        for capsule in without_contained(solids):
            links.append(link.name)
            rows.append(capsule)
    return CapsuleSet(
        tuple(links),
        np.array([start for start, _, _ in rows]).reshape(-1, 3),
        np.array([end for _, end, _ in rows]).reshape(-1, 3),
        np.array([radius for _, _, radius in rows]),
    )


def person_capsules(capsules: Sequence[Capsule]) -> Tuple[CapsuleSet, List[Tuple[str, ...]]]:
    """The plan's person capsules (in `world`) and, for each, the robot links it is not checked against."""
    points = [[[p.x, p.y, p.z] for p in (c.start, c.end)] for c in capsules]
    array = np.array(points).reshape(-1, 2, 3)
    placed = CapsuleSet(
        tuple(c.link for c in capsules), array[:, 0], array[:, 1], np.array([c.radius for c in capsules])
    )
    return placed, [tuple(c.unchecked_with) for c in capsules]


def pose_matrix(pose: PlannedPose) -> np.ndarray:
    """The transform [4, 4] of a wire pose."""
    x, y, z, w = (getattr(pose.orientation, name) for name in "xyzw")
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    matrix = np.eye(4)
    matrix[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    matrix[:3, 3] = [pose.position.x, pose.position.y, pose.position.z]
    return matrix


def samples(trajectory: JointTrajectory, step_s: float) -> Tuple[np.ndarray, np.ndarray]:
    """Times [T] and configurations [T, dof] along the trajectory: every point, and between two points every
    `step_s` (cubic Hermite in each joint's position and velocity)."""
    points = trajectory.points
    times = [points[0].time_from_start.to_seconds()]
    configurations = [np.asarray(points[0].positions)]
    for before, after in zip(points, points[1:]):
        t0, t1 = before.time_from_start.to_seconds(), after.time_from_start.to_seconds()
        duration = t1 - t0
        count = max(1, math.ceil(duration / step_s - 1e-9))
        u = (np.arange(1, count + 1) / count)[:, None]
        p0, p1 = np.asarray(before.positions), np.asarray(after.positions)
        v0, v1 = (np.asarray(p.velocities or [0.0] * len(p.positions)) * duration for p in (before, after))
        h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
        configurations.append(h00 * p0 + h10 * v0 + h01 * p1 + h11 * v1)
        times.extend((t0 + u[:, 0] * duration).tolist())
    return np.array(times), np.vstack([np.atleast_2d(q) for q in configurations])


def closest_along(
    arm: Chain,
    robot: CapsuleSet,
    world_T_root: np.ndarray,
    person: CapsuleSet,
    unchecked: Sequence[Tuple[str, ...]],
    times: np.ndarray,
    q: np.ndarray,
    clearance: float,
) -> Tuple[Closest, Closest]:
    """The closest pair over the whole trajectory (configurations q [T, dof] at `times` [T]), and the first sample
    closer than `clearance` (its closest pair), or that closest pair again if none is."""
    poses = arm.link_poses(q)
    frames = np.stack([world_T_root @ poses[link] for link in robot.links], 1)  # [T, C, 4, 4]
    start = (frames[..., :3, :3] @ robot.start[None, :, :, None])[..., 0] + frames[..., :3, 3]
    end = (frames[..., :3, :3] @ robot.end[None, :, :, None])[..., 0] + frames[..., :3, 3]
    gap = distance.pairwise(start, end, robot.radius, person.start[None], person.end[None], person.radius, np)
    skipped = np.array([[link in others for others in unchecked] for link in robot.links])  # [C, P]
    gap = np.where(skipped, np.inf, gap)  # [T, C, P]
    flat = gap.reshape(gap.shape[0], -1)
    least = flat.min(-1)

    def at(sample: int) -> Closest:
        i, j = divmod(int(flat[sample].argmin()), len(person.links))
        return Closest(robot.links[i], person.links[j], float(gap[sample, i, j]), float(times[sample]))

    overall = at(int(least.argmin()))
    close = np.flatnonzero(least < clearance)
    return overall, at(int(close[0])) if close.size else overall
