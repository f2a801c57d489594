"""What the viewer draws, computed from the wire answers: poses as viser takes them, the person's available arm
configurations as coloured line segments, the person's grasp of a plan with its configurations, and the collision
capsules of a plan (the person's as the plan carries them, the PR2's at its configuration) as triangle meshes,
with the plan's closest robot-person pair."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import torch
from pydantic import BaseModel

from capsules.distance import closest_points, pairwise
from clients.clearance import CapsuleSet
from clients.clearance import person_capsules as plan_person_capsules
from service.core.collision import robot_links
from service.core.scene import Person
from service.runtime.poses import matrix_to_pose
from service.runtime.problems import person, robot
from service.wire import Configuration, EvaluateResponse, GraspChoice, LinkPair, PersonSpec, Plan, RobotSpec

# The capsule mesh: rings of points around the axis, per hemisphere from the pole (not counted) to the equator.
AROUND = 16
LATITUDES = 4

# Probability colour ramp, from unlikely to likely (RGB 0-255).
UNLIKELY = np.array([70.0, 110.0, 200.0])
LIKELY = np.array([230.0, 40.0, 40.0])


@dataclass(frozen=True)
class Placement:
    """A frame as viser places a node: quaternion (w, x, y, z) and position, in the parent node."""

    wxyz: tuple[float, float, float, float]
    position: tuple[float, float, float]


def placement(pose: BaseModel) -> Placement:
    """A wire pose (a request's `Pose`, or a pose of an answer, of the same fields) as a placement."""
    fields = pose.model_dump()
    q, p = fields["orientation"], fields["position"]
    return Placement((q["w"], q["x"], q["y"], q["z"]), (p["x"], p["y"], p["z"]))


def matrix_placement(a_T_b: torch.Tensor) -> Placement:
    """A 4x4 transform as a placement (quaternion with w >= 0)."""
    return placement(matrix_to_pose(a_T_b))


@cache
def _person(spec: PersonSpec) -> Person:
    """The person a spec describes, with their arm's kinematics built once."""
    return person(spec)


def world_T_shoulder(spec: PersonSpec) -> Placement:
    """Where the person's arm (the human URDF's root) is in `world`."""
    return matrix_placement(_person(spec).world_T_shoulder)


def world_T_base(spec: RobotSpec) -> Placement:
    """Where the PR2's `base_link` (the PR2 URDF's root) is in `world`."""
    return matrix_placement(robot(spec).world_T_base)


def probability_colours(probability: np.ndarray) -> np.ndarray:
    """RGB [N, 3] (0-255) for probabilities [N], scaled to the largest (the likeliest is the reddest)."""
    if probability.ndim != 1:
        raise ValueError(f"probability: expected a vector, got shape {probability.shape}")
    top = probability.max() if probability.size else 1.0
    share = (probability / top if top > 0 else np.zeros_like(probability))[:, None]
    return (UNLIKELY + share * (LIKELY - UNLIKELY)).round().astype(np.uint8)


def arm_segments(spec: PersonSpec, configurations: list[Configuration]) -> tuple[np.ndarray, np.ndarray]:
    """The arm of every configuration as line segments from the shoulder to the palm in `world`: points
    [N * (L - 1), 2, 3] and colours by probability [N * (L - 1), 2, 3]."""
    if not configurations:
        raise ValueError("configurations: expected at least one")
    who = _person(spec)
    q = torch.tensor([c.q for c in configurations], dtype=torch.float64)
    links = who.arm.link_positions(q)  # [N, L, 3] in the shoulder frame
    world_T_shoulder = who.world_T_shoulder
    points = links @ world_T_shoulder[:3, :3].T + world_T_shoulder[:3, 3]
    # Keep the joints where the arm bends: coincident link origins (the spherical joints) give empty segments.
    moving = torch.cat((torch.tensor([True]), (points[0, 1:] - points[0, :-1]).norm(dim=-1) > 1e-9))
    points = points[:, moving]
    segments = torch.stack((points[:, :-1], points[:, 1:]), dim=2).reshape(-1, 2, 3)
    colours = probability_colours(np.array([c.probability for c in configurations]))
    per_segment = np.repeat(colours, points.shape[1] - 1, axis=0)
    return segments.numpy().astype(np.float32), np.repeat(per_segment[:, None], 2, axis=1)


@dataclass(frozen=True)
class PersonChoice:
    """One of a plan's human grasps: its configuration at the handover (the likeliest of the grasp) and, with a
    goal, at the goal (the likeliest there), and what the model expects of it."""

    choice: GraspChoice
    handover_q: list[float]
    goal_q: list[float] | None


def person_choice(plan: Plan, evaluation: EvaluateResponse | None, index: int) -> PersonChoice:
    """The `index`-th likeliest grasp of a plan (0 the likeliest); its goal configuration from `evaluation`."""
    grasps = plan.grasp_distribution
    if not 0 <= index < len(grasps):
        raise ValueError(f"grasp index: expected 0 to {len(grasps) - 1}, got {index}")
    choice = grasps[index]
    goal_q = None
    if evaluation is not None:
        at_goal = [c for c in evaluation.goal_configurations if c.grasp_index == choice.grasp_index]
        if at_goal:
            goal_q = max(at_goal, key=lambda c: c.probability).q
    return PersonChoice(choice, choice.best_q, goal_q)


def person_capsules(plan: Plan) -> CapsuleSet:
    """The person's capsules in `world` as the plan carries them: the body, and the arm in the likeliest
    configuration."""
    return plan_person_capsules(plan.person_capsules)[0]


def robot_capsules(spec: RobotSpec, robot_q: list[float]) -> CapsuleSet:
    """The PR2's capsules at robot_q, placed as the planner places them (`service.core.collision.robot_links`)."""
    capsules, (start, end) = robot_links(robot(spec), torch.tensor(robot_q, dtype=torch.float64))
    return CapsuleSet(capsules.links, start.numpy(), end.numpy(), capsules.radius.numpy())


@cache
def _capsule_template() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One capsule along z of unit radius: each vertex's offset from its end of the segment [V, 3], whether that
    end is the segment's `end` (the upper hemisphere) [V], and the faces [F, 3] (counter-clockwise from outside).

    The vertices lie a little beyond the radius, so that every face is at least the radius from the segment: the
    mesh contains the capsule (one inside it would hide inside the person's solids, which are capsules too)."""
    upper = np.linspace(0.0, np.pi / 2, LATITUDES + 1)[1:]  # polar angles of the rings, the poles apart
    polar = np.concatenate((upper, np.pi - upper[::-1]))  # the equator twice: once at each end of the segment
    azimuth = np.linspace(0.0, 2 * np.pi, AROUND, endpoint=False)
    rings = np.stack(
        np.broadcast_arrays(
            np.sin(polar)[:, None] * np.cos(azimuth), np.sin(polar)[:, None] * np.sin(azimuth), np.cos(polar)[:, None]
        ),
        -1,
    ).reshape(-1, 3)
    directions = np.concatenate(([[0.0, 0.0, 1.0]], rings, [[0.0, 0.0, -1.0]]))
    at_end = np.concatenate(([True], np.repeat(np.arange(2 * LATITUDES) < LATITUDES, AROUND), [False]))
    ring = 1 + np.arange(2 * LATITUDES * AROUND).reshape(2 * LATITUDES, AROUND)  # vertex indices [rings, AROUND]
    following = np.roll(ring, -1, axis=1)
    above, below, above_next, below_next = ring[:-1], ring[1:], following[:-1], following[1:]
    bottom = len(directions) - 1
    faces = np.concatenate(
        (
            np.stack(np.broadcast_arrays(0, ring[0], following[0]), -1),
            np.stack((above, below, below_next), -1).reshape(-1, 3),
            np.stack((above, below_next, above_next), -1).reshape(-1, 3),
            np.stack(np.broadcast_arrays(ring[-1], bottom, following[-1]), -1),
        )
    )
    # Hemisphere faces: their planes' distance from the centre; the band's: from the axis, cos(pi / AROUND).
    hemisphere = at_end[faces].all(-1) | ~at_end[faces].any(-1)
    corners = directions[faces[hemisphere]]  # [f, 3 corners, 3]
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    planes = np.abs((normal * corners[:, 0]).sum(-1)) / np.linalg.norm(normal, axis=-1)
    return directions / min(planes.min(), np.cos(np.pi / AROUND)), at_end, faces


def capsule_mesh(capsules: CapsuleSet) -> tuple[np.ndarray, np.ndarray]:
    """Triangle meshes of the capsules, each just containing its capsule (every vertex at the same multiple, a
    little over 1, of its capsule's radius from the segment, every face at least the radius from it): vertices
    [C, V, 3] and faces [C, F, 3] indexing the vertices flattened to [C * V, 3]."""
    offsets, at_end, faces = _capsule_template()
    axis = capsules.end - capsules.start
    length = np.linalg.norm(axis, axis=-1, keepdims=True)
    z = np.where(length > 1e-12, axis / np.where(length > 1e-12, length, 1.0), [0.0, 0.0, 1.0])
    helper = np.where(np.abs(z[:, :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    basis = np.stack((x, np.cross(z, x), z), 1)  # [C, 3, 3]: the capsule's axes (rows) in `world`
    anchors = np.where(at_end[None, :, None], capsules.end[:, None], capsules.start[:, None])  # [C, V, 3]
    vertices = anchors + capsules.radius[:, None, None] * np.einsum("vk,ckd->cvd", offsets, basis)
    return vertices, faces[None] + len(offsets) * np.arange(len(capsules.links))[:, None, None]


@dataclass(frozen=True)
class ClosestPoints:
    """The plan's closest robot-person pair (`LinkPair`) and where their capsules come closest: `robot_point`
    and `person_point` [3] on the two capsules' surfaces, in `world`."""

    pair: LinkPair
    robot_point: np.ndarray
    person_point: np.ndarray


def closest_points_of(plan: Plan, robot: CapsuleSet, person: CapsuleSet) -> ClosestPoints | None:
    """Where the plan's closest pair (its robot link's capsules against its person link's) come closest; None if
    the plan has no closest pair."""
    pair = plan.closest
    if pair is None:
        return None
    mine = np.array([link == pair.robot_link for link in robot.links])
    theirs = np.array([link == pair.person_link for link in person.links])
    if not mine.any() or not theirs.any():
        raise ValueError(f"closest pair: no capsules of {pair.robot_link!r} and {pair.person_link!r}")
    ends = (robot.start[mine], robot.end[mine], robot.radius[mine], person.start[theirs], person.end[theirs])
    gap = pairwise(*ends, person.radius[theirs], np)
    i, j = np.unravel_index(int(gap.argmin()), gap.shape)
    on_robot, on_person = closest_points(ends[0][i], ends[1][i], ends[3][j], ends[4][j], np)
    apart = on_person - on_robot
    length = float(np.linalg.norm(apart))
    towards = apart / length if length > 1e-12 else np.zeros(3)
    return ClosestPoints(
        pair, on_robot + robot.radius[mine][i] * towards, on_person - person.radius[theirs][j] * towards
    )
