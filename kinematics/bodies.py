"""The models' bodies for their URDFs: visual and collision solids and masses of the person (arm, torso, head,
from stature) and of the PR2 (base, torso and right arm, sized after pr2_description's links).

Solids are boxes, cylinders and spheres (a capsule is a cylinder with two spheres), which every URDF parser reads.
Segment masses are fractions of body mass (Dempster, as tabled by Winter), body mass that of a body-mass index
of 22 kg/m^2 at the model's stature; the PR2's link masses are pr2_description's.
"""

from __future__ import annotations

import math

from kinematics.urdf import Colour, JointSpec, LinkGeometry, Shape, capsule

BODY_MASS_INDEX = 22.0  # kg/m^2
# Fractions of stature: heights above the floor, and the solids' sizes.
HIP_HEIGHT_RATIO = 0.530
CHIN_HEIGHT_RATIO = 0.870
HEAD_CENTRE_RATIO = 0.940
HEAD_RADIUS_RATIO = 0.060
NECK_RADIUS_RATIO = 0.030
CHEST_DEPTH_RATIO = 0.110
UPPER_ARM_RADIUS_RATIO = 0.025
FOREARM_RADIUS_RATIO = 0.020
HAND_BREADTH_RATIO = 0.050
HAND_THICKNESS_RATIO = 0.016
LEG_RADIUS_RATIO = 0.035
LEG_SPACING_RATIO = 0.055  # each leg's axis from the midline
# Fractions of body mass (Dempster): the arm's segments, head and neck, and the rest of the body (trunk, legs,
# the other arm) carried by the torso link.
MASS_FRACTIONS = {"upper_arm": 0.028, "forearm": 0.016, "hand": 0.006, "head": 0.081, "torso": 0.869}

SKIN: Colour = (0.87, 0.72, 0.60, 1.0)
CLOTHES: Colour = (0.25, 0.42, 0.65, 1.0)
PR2_GREY: Colour = (0.55, 0.57, 0.60, 1.0)
PR2_DARK: Colour = (0.20, 0.21, 0.23, 1.0)


def human_body(
    side: str,
    stature: float,
    upper_arm: float,
    forearm: float,
    hand: float,
    shoulder_height: float,
    shoulder_width: float,
) -> tuple[list[JointSpec], dict[str, LinkGeometry]]:
    """The fixed joints of the torso and head (from the arm's root `<side>_shoulder`) and every link's geometry.

    The torso frame is midway between the shoulders at shoulder height, oriented as the shoulder frame (x
    forward, z up); it carries the trunk, the legs down to the floor and the other arm hanging down.
    """
    H = stature
    mass = BODY_MASS_INDEX * H**2
    inward = shoulder_width / 2 if side == "right" else -shoulder_width / 2  # from this shoulder to the midline
    hip = H * HIP_HEIGHT_RATIO - shoulder_height  # heights in the torso frame, whose z = 0 is shoulder height
    chin = H * CHIN_HEIGHT_RATIO - shoulder_height
    # The chest: two upright capsules side by side, as deep as the chest, spanning its width between the arms.
    chest_width = shoulder_width - 2 * UPPER_ARM_RADIUS_RATIO * H
    half_depth = CHEST_DEPTH_RATIO * H / 2
    chest = [
        part
        for y in (chest_width / 2 - half_depth, half_depth - chest_width / 2)
        for part in capsule((0.0, y, hip + half_depth), (0.0, y, 0.02 * H - half_depth), half_depth)
    ]
    neck = Shape("cylinder", (NECK_RADIUS_RATIO * H, chin + 0.02 * H), (0.0, 0.0, chin / 2))
    leg_radius = LEG_RADIUS_RATIO * H
    legs = [
        part
        for y in (-LEG_SPACING_RATIO * H, LEG_SPACING_RATIO * H)
        for part in capsule((0.0, y, hip), (0.0, y, leg_radius - shoulder_height), leg_radius)
    ]
    # The other shoulder is at `inward` from the midline, as this one is at -inward.
    other_arm = capsule((0.0, inward, 0.0), (0.0, inward, -(upper_arm + forearm)), FOREARM_RADIUS_RATIO * H)
    prefix = f"{side}_"
    joints = [
        JointSpec("torso_joint", f"{prefix}shoulder", "torso", "fixed", xyz=(0.0, inward, 0.0)),
        JointSpec("head_joint", "torso", "head", "fixed", xyz=(0.0, 0.0, HEAD_CENTRE_RATIO * H - shoulder_height)),
    ]
    geometry = {
        "torso": LinkGeometry((*chest, neck, *legs, *other_arm), MASS_FRACTIONS["torso"] * mass, "clothes", CLOTHES),
        "head": LinkGeometry((Shape("sphere", (HEAD_RADIUS_RATIO * H,)),), MASS_FRACTIONS["head"] * mass, "skin", SKIN),
        f"{prefix}upper_arm": LinkGeometry(
            capsule((0.0, 0.0, 0.0), (0.0, 0.0, -upper_arm), UPPER_ARM_RADIUS_RATIO * H),
            MASS_FRACTIONS["upper_arm"] * mass,
            "skin",
            SKIN,
        ),
        f"{prefix}forearm": LinkGeometry(
            capsule((0.0, 0.0, 0.0), (0.0, 0.0, -forearm), FOREARM_RADIUS_RATIO * H),
            MASS_FRACTIONS["forearm"] * mass,
            "skin",
            SKIN,
        ),
        # Breadth along x (the thumb forwards at zero), thickness along y (the palm faces the body), length down.
        f"{prefix}hand": LinkGeometry(
            (Shape("box", (HAND_BREADTH_RATIO * H, HAND_THICKNESS_RATIO * H, hand), (0.0, 0.0, -hand / 2)),),
            MASS_FRACTIONS["hand"] * mass,
            "skin",
            SKIN,
        ),
    }
    return joints, geometry


def _along_y(radius: float, length: float, x: float = 0.0) -> Shape:
    """A cylinder whose axis is the link's y (a flex joint's axis)."""
    return Shape("cylinder", (radius, length), (x, 0.0, 0.0), (math.pi / 2, 0.0, 0.0))


def pr2_body() -> dict[str, LinkGeometry]:
    """The geometry of the PR2 model's links: the base and torso as boxes, the right arm as cylinders and capsules
    of pr2_description's link sizes, the gripper's palm and open fingers as boxes (fingers at the tips of the
    planner's gripper spheres)."""
    return {
        "base_link": LinkGeometry((Shape("box", (0.668, 0.668, 0.28), (0.0, 0.0, 0.14)),), 116.0, "pr2_dark", PR2_DARK),
        "torso_lift_link": LinkGeometry(
            (
                Shape("box", (0.3, 0.35, 0.75), (0.0, 0.0, -0.3)),
                Shape("box", (0.08, 0.08, 0.3), (0.0, 0.0, 0.22)),  # neck
                Shape("box", (0.2, 0.35, 0.15), (0.03, 0.0, 0.45)),  # head and its sensors
            ),
            36.248,
            "pr2_grey",
            PR2_GREY,
        ),
        "r_shoulder_pan_link": LinkGeometry(
            (Shape("cylinder", (0.12, 0.4), (0.0, 0.0, -0.1)),), 25.799, "pr2_grey", PR2_GREY
        ),
        "r_shoulder_lift_link": LinkGeometry((_along_y(0.12, 0.1),), 2.750, "pr2_dark", PR2_DARK),
        "r_upper_arm_roll_link": LinkGeometry(
            capsule((0.08, 0.0, 0.0), (0.37, 0.0, 0.0), 0.065), 6.118, "pr2_grey", PR2_GREY
        ),
        "r_elbow_flex_link": LinkGeometry((_along_y(0.06, 0.12),), 1.903, "pr2_dark", PR2_DARK),
        "r_forearm_roll_link": LinkGeometry(
            capsule((0.07, 0.0, 0.0), (0.29, 0.0, 0.0), 0.05), 2.680, "pr2_grey", PR2_GREY
        ),
        "r_wrist_flex_link": LinkGeometry((_along_y(0.035, 0.08),), 0.614, "pr2_dark", PR2_DARK),
        "r_wrist_roll_link": LinkGeometry(
            (Shape("box", (0.1, 0.1, 0.06), (0.07, 0.0, 0.0)),), 0.680, "pr2_grey", PR2_GREY
        ),
        "r_gripper_tool_frame": LinkGeometry(
            tuple(Shape("box", (0.065, 0.012, 0.025), (-0.0275, y, 0.0)) for y in (-0.042, 0.042)),
            0.431,
            "pr2_dark",
            PR2_DARK,
        ),
    }
