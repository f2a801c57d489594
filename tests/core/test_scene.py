"""The scene: the person's shoulder, the robot across from them, the handover region and its orientations."""

import math

import torch

from service.core.scene import HandoverRegion, Person
from service.runtime import problems
from service.wire import PersonSpec, RobotSpec


def person(**fields) -> Person:
    """A person of the scene, the wire's defaults standing for the fields not given."""
    return problems.person(PersonSpec(**fields))


def test_default_shoulder_is_at_the_anthropometric_height_and_width():
    shoulder = person().world_T_shoulder
    torch.testing.assert_close(shoulder[:3, 3], torch.tensor([0.0, -0.259 * 1.75 / 2, 0.818 * 1.75]).double())
    left = person(side="left", stature=1.6).world_T_shoulder
    torch.testing.assert_close(left[:3, 3], torch.tensor([0.0, 0.259 * 1.6 / 2, 0.818 * 1.6]).double())


def test_moving_and_turning_the_person_moves_their_shoulder():
    turned = person(x=1.0, y=2.0, heading=math.pi / 2).world_T_shoulder
    # Facing +y, the right shoulder is on the +x side of the person.
    torch.testing.assert_close(turned[:3, 3], torch.tensor([1.0 + 0.259 * 1.75 / 2, 2.0, 0.818 * 1.75]).double())


def test_robot_stands_across_facing_the_person():
    base = problems.robot(RobotSpec()).world_T_base
    assert base[0, 3] > 0.8 and torch.allclose(base[:3, 0], torch.tensor([-1.0, 0.0, 0.0]).double(), atol=1e-12)


def test_handover_region_is_in_front_of_the_person_and_scales_with_stature():
    region = HandoverRegion(counts=(2, 3, 4), orientations=8)
    small, tall = region.positions(person(stature=1.5)), region.positions(person(stature=2.0))
    assert small.shape == (24, 3) and (small[:, 0] > 0).all()
    torch.testing.assert_close(tall, small * (2.0 / 1.5))
    poses = region.poses(person())
    assert poses.shape == (24 * 8, 4, 4)
    # Orientation varies fastest: the first eight poses share a position.
    assert torch.equal(poses[:8, :3, 3], poses[:1, :3, 3].expand(8, 3))
    # For a left arm the region is mirrored to the left.
    left = region.positions(person(side="left"))
    torch.testing.assert_close(left[:, 1].sort().values, (-region.positions(person())[:, 1]).sort().values)
