"""What the viewer draws, computed from the wire answers: poses as viser takes them, the person's available arm
configurations as coloured line segments, and the person's grasp of a plan with its configurations."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import torch
from pydantic import BaseModel

from service.core.scene import Person
from service.runtime.poses import matrix_to_pose
from service.runtime.problems import person, robot
from service.wire import Configuration, EvaluateResponse, GraspChoice, PersonSpec, Plan, RobotSpec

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
