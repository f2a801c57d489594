"""Body and arm collision between the person and the PR2, on the capsule models of `kinematics.capsules`.

- The person's body (torso with the legs, the neck and the other arm hanging at rest; the head) is fixed by the
  scene; the planned arm's links (upper arm, forearm, hand) follow each configuration of the person.
- The PR2's links (base, torso, the right arm's links, the gripper) follow its configuration.
- A PR2 configuration is clear when every robot capsule is at least `body_clearance` from every capsule of the
  person's body; a configuration of the person is clear of the PR2 at a robot configuration when every capsule
  of the arm is at least `body_clearance` from every robot capsule, except the hand against the gripper and the
  wrist roll link: those two hold the same object, and the grasp conflicts (`service.core.conflicts`, at the
  request's `clearance`) decide them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import torch

from kinematics.capsules import CapsuleSet, body_frames, gaps, least_gap, link_capsules
from service.core.problem import Problem
from service.core.scene import Person, RobotPlacement, human_arm, pr2_arm

# The robot links that the hand meets by holding the object: the grasp conflicts' gripper spheres cover them.
HAND_GRIPPER_LINKS = ("r_wrist_roll_link", "r_gripper_tool_frame")
BODY_LINKS = ("torso", "head")


@lru_cache(maxsize=32)
def person_capsules(stature: float, side: str) -> tuple[CapsuleSet, CapsuleSet]:
    """The person's body (torso, head) and the planned arm's links (upper arm, forearm, hand)."""
    arm = human_arm(stature, side)
    every = link_capsules(arm.bodies)
    return every.of(BODY_LINKS), every.of(f"{side}_{link}" for link in ("upper_arm", "forearm", "hand"))


@lru_cache(maxsize=32)
def robot_capsules(torso: float) -> CapsuleSet:
    return link_capsules(pr2_arm(torso).bodies)


def person_body(person: Person) -> tuple[CapsuleSet, tuple[torch.Tensor, torch.Tensor]]:
    """The body's capsules and their segments [B, 3] in `world`."""
    body, _ = person_capsules(person.stature, person.side)
    world_T_shoulder = person.world_T_shoulder
    frames = {link: world_T_shoulder @ pose for link, pose in body_frames(person.arm).items()}
    return body, body.placed(frames)


def person_arm(person: Person, q: torch.Tensor) -> tuple[CapsuleSet, tuple[torch.Tensor, torch.Tensor]]:
    """The arm's capsules and their segments [..., A, 3] in `world` for configurations q [..., 7]."""
    _, arm_capsules = person_capsules(person.stature, person.side)
    return arm_capsules, arm_capsules.placed(person.arm.frames(q), person.world_T_shoulder)


def robot_links(robot: RobotPlacement, q: torch.Tensor) -> tuple[CapsuleSet, tuple[torch.Tensor, torch.Tensor]]:
    """The PR2's capsules and their segments [..., C, 3] in `world` for configurations q [..., 7]."""
    capsules = robot_capsules(robot.torso)
    return capsules, capsules.placed(robot.arm.frames(q), robot.world_T_base)


def robot_clear(problem: Problem, q: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """[...]: the PR2 configurations q [..., 7] that are `valid` [...] and at least `body_clearance` from the
    person's body (forward kinematics of the valid ones only)."""
    assert problem.body_clearance is not None
    clear = torch.zeros_like(valid)
    index = valid.nonzero(as_tuple=True)
    if index[0].numel():
        body, (body_start, body_end) = person_body(problem.person)
        robot, robot_segments = robot_links(problem.robot, q[index].to(torch.float64))
        at = torch.arange(robot_segments[0].shape[0])
        body_at = torch.zeros_like(at)
        body_segments = (body_start[None], body_end[None])
        gap = least_gap(robot, robot_segments, at, body, body_segments, body_at, problem.body_clearance)
        clear[index] = gap >= problem.body_clearance
    return clear


def _checked_pairs(arm: CapsuleSet, robot: CapsuleSet) -> torch.Tensor:
    """[A, C]: the (arm, robot) capsule pairs the arm check counts (not the hand against the gripper)."""
    hand = torch.tensor([link.endswith("_hand") for link in arm.links])
    gripper = torch.tensor([link in HAND_GRIPPER_LINKS for link in robot.links])
    return ~(hand[:, None] & gripper[None, :])


def arm_clear(
    problem: Problem,
    arm_segments: tuple[torch.Tensor, torch.Tensor],
    arm_at: torch.Tensor,
    robot_segments: tuple[torch.Tensor, torch.Tensor],
    robot_at: torch.Tensor,
) -> torch.Tensor:
    """[n]: for n (arm, PR2) pairs, the arm placed as `arm_at` [n] of segments [m, A, 3] and the PR2 as `robot_at`
    [n] of segments [b, C, 3], whether the arm is at least `body_clearance` from the PR2 (its gripper excepted
    for the hand)."""
    assert problem.body_clearance is not None
    _, arm = person_capsules(problem.person.stature, problem.person.side)
    robot = robot_capsules(problem.robot.torso)
    checked = _checked_pairs(arm, robot)
    gap = least_gap(arm, arm_segments, arm_at, robot, robot_segments, robot_at, problem.body_clearance, checked)
    return gap >= problem.body_clearance


def person_clear(problem: Problem, person_q: torch.Tensor, valid: torch.Tensor, robot_q: torch.Tensor) -> torch.Tensor:
    """[b, M]: the person's configurations person_q [b, M, 7] that are `valid` [b, M] and whose arm is at least
    `body_clearance` from the PR2 at robot_q [b, 7] (its gripper excepted for the hand)."""
    clear = torch.zeros_like(valid)
    row, column = valid.nonzero(as_tuple=True)
    if row.numel():
        _, arm_segments = person_arm(problem.person, person_q[row, column].to(torch.float64))  # [n, A, 3]
        _, robot_segments = robot_links(problem.robot, robot_q.to(torch.float64))  # [b, C, 3]
        clear[row, column] = arm_clear(problem, arm_segments, torch.arange(row.shape[0]), robot_segments, row)
    return clear


@dataclass(frozen=True)
class ClosestPair:
    """The closest robot link and person link and their gap (metres, negative where the capsules overlap)."""

    robot_link: str
    person_link: str
    distance: float


@dataclass(frozen=True)
class PlacedCapsule:
    """A capsule of the person in `world` (segment `start`-`end` [3], `radius`), with the PR2 links that the
    arm check leaves to the grasp conflicts (`unchecked_with`)."""

    link: str
    start: torch.Tensor
    end: torch.Tensor
    radius: float
    unchecked_with: tuple[str, ...]


def person_in_world(person: Person, q: torch.Tensor) -> list[PlacedCapsule]:
    """The person's body and the arm at q [7], as capsules in `world`."""
    body, (body_start, body_end) = person_body(person)
    arm, (arm_start, arm_end) = person_arm(person, q.to(torch.float64))
    rows = zip(
        body.links + arm.links,
        torch.cat((body_start, arm_start)),
        torch.cat((body_end, arm_end)),
        torch.cat((body.radius, arm.radius)).tolist(),
        strict=True,
    )
    return [
        PlacedCapsule(link, start, end, radius, HAND_GRIPPER_LINKS if link.endswith("_hand") else ())
        for link, start, end, radius in rows
    ]


def closest_pair(problem: Problem, robot_q: torch.Tensor, person: list[PlacedCapsule]) -> ClosestPair:
    """The closest pair between the PR2 at robot_q [7] and the person's capsules in `world` (`person_in_world`),
    each one's `unchecked_with` links left out as in `person_clear` (the hand against the gripper)."""
    robot, (robot_start, robot_end) = robot_links(problem.robot, robot_q.to(torch.float64))
    start, end = torch.stack([c.start for c in person]), torch.stack([c.end for c in person])
    radius = torch.tensor([c.radius for c in person], dtype=torch.float64)
    gap = gaps((start, end), radius, (robot_start, robot_end), robot.radius)  # [person, robot]
    unchecked = torch.tensor([[link in c.unchecked_with for link in robot.links] for c in person])
    gap = torch.where(unchecked, torch.inf, gap)
    flat = int(gap.argmin())
    i, j = divmod(flat, len(robot))
    return ClosestPair(robot.links[j], person[i].link, float(gap[i, j]))
