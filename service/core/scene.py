"""The handover scene: the person, the PR2's base across from them, and the handover region in front of them.

`world` is on the floor between the person's feet at their default place, x forward, z up; the person may be
moved and turned (`x`, `y`, `heading`). The shoulder frame is the human arm's base (x forward, y left, z up).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import torch

from kinematics import HumanArm, PR2Arm
from kinematics.se3 import make_transform, rot_z
from kinematics.so3 import super_fibonacci

# Handover region in the person's frame, as fractions of stature: (min, max) of x (forward), y (left), z (up).
REGION_RATIOS = ((0.14, 0.32), (-0.24, 0.08), (0.48, 0.76))


def planar_transform(x: float, y: float, heading: float, z: float = 0.0) -> torch.Tensor:
    """A pose on the floor: position (x, y, z) and yaw `heading` about z, float64."""
    return make_transform(
        rot_z(torch.tensor(heading, dtype=torch.float64)), torch.tensor([x, y, z], dtype=torch.float64)
    )


# The arms are immutable once built and cost tens of milliseconds to build (URDF text, pytorch-kinematics chains):
# every problem with the same person or torso shares one. Bounded, for requests that vary the stature.
@lru_cache(maxsize=32)
def human_arm(stature: float, side: str) -> HumanArm:
    return HumanArm(stature=stature, side=side)


@lru_cache(maxsize=32)
def pr2_arm(torso: float) -> PR2Arm:
    return PR2Arm(torso=torso)


@dataclass(frozen=True)
class Person:
    """A person standing at (x, y) in `world`, facing `heading` (radians from +x), using one arm."""

    stature: float
    side: str
    x: float
    y: float
    heading: float

    @property
    def arm(self) -> HumanArm:
        return human_arm(self.stature, self.side)

    @property
    def world_T_person(self) -> torch.Tensor:
        return self._world_T_person.clone()

    @property
    def world_T_shoulder(self) -> torch.Tensor:
        """The arm's shoulder: at shoulder height, half the shoulder width to the arm's side."""
        return self._world_T_shoulder.clone()

    # Made once per person (a plan asks for them dozens of times); the properties hand out copies.
    @cached_property
    def _world_T_person(self) -> torch.Tensor:
        return planar_transform(self.x, self.y, self.heading)

    @cached_property
    def _world_T_shoulder(self) -> torch.Tensor:
        arm = self.arm
        lateral = -arm.shoulder_width / 2 if self.side == "right" else arm.shoulder_width / 2
        person_T_shoulder = make_transform(
            torch.eye(3, dtype=torch.float64), torch.tensor([0.0, lateral, arm.shoulder_height], dtype=torch.float64)
        )
        return self._world_T_person @ person_T_shoulder


@dataclass(frozen=True)
class RobotPlacement:
    """The PR2's base in `world`, heading `heading` (radians from +x), and its torso lift (m)."""

    x: float
    y: float
    heading: float
    torso: float

    @property
    def arm(self) -> PR2Arm:
        return pr2_arm(self.torso)

    @property
    def world_T_base(self) -> torch.Tensor:
        return self._world_T_base.clone()

    @cached_property
    def _world_T_base(self) -> torch.Tensor:  # made once per placement; the property hands out copies
        return planar_transform(self.x, self.y, self.heading)


@dataclass(frozen=True)
class HandoverRegion:
    """Candidate handover poses: a box of positions in front of the person (scaled by stature), times a
    super-Fibonacci grid of object orientations; `counts` are points per axis (x, y, z)."""

    counts: tuple[int, int, int]
    orientations: int

    def positions(self, person: Person) -> torch.Tensor:
        """Positions [P, 3] in `world`."""
        if len(self.counts) != 3 or any(not isinstance(n, int) or n < 1 for n in self.counts):
            raise ValueError(f"region counts: expected three positive integers, got {self.counts!r}")
        axes: list[torch.Tensor] = []
        for (low, high), count in zip(REGION_RATIOS, self.counts, strict=True):
            low, high = low * person.stature, high * person.stature
            if person.side == "left" and len(axes) == 1:
                low, high = -high, -low  # mirror the lateral range for a left arm
            axes.append(
                torch.linspace(low, high, count, dtype=torch.float64)
                if count > 1
                else torch.tensor([(low + high) / 2], dtype=torch.float64)
            )
        person_p = torch.cartesian_prod(*axes).reshape(-1, 3)
        world_T_person = person.world_T_person
        return person_p @ world_T_person[:3, :3].T + world_T_person[:3, 3]

    def poses(self, person: Person) -> torch.Tensor:
        """`world_T_object` [P * O, 4, 4]: every position with every orientation (orientation varies fastest)."""
        positions = self.positions(person)
        rotations = super_fibonacci(self.orientations)
        return make_transform(
            rotations.unsqueeze(0).expand(positions.shape[0], -1, -1, -1),
            positions.unsqueeze(1).expand(-1, rotations.shape[0], -1),
        ).reshape(-1, 4, 4)
