"""The 7-DOF human arm: anthropometric sizes, anatomical joint limits, rest pose, cost weights, palm frame.

Base frame (URDF root `<side>_shoulder`): the shoulder centre, x forward, y left, z up. At zero the arm hangs
straight down, the palm facing the body and the thumb forward. Joint order and positive directions:
shoulder flexion (arm forwards), abduction (arm sideways, away from the body), internal rotation, elbow flexion,
forearm pronation, wrist flexion (towards the palm), ulnar deviation (towards the little finger).
The left arm is the mirror image of the right through the x-z plane.
"""

from __future__ import annotations

import math

import torch

from kinematics.bodies import human_body
from kinematics.chain import SerialArm
from kinematics.se3 import check_transforms, compose, invert
from kinematics.solution import IKSolution
from kinematics.srs_ik import SRSGeometry, check_dtype, solutions_per_target, solve, solve_dense, swivel_angle
from kinematics.urdf import JointSpec, emit_urdf

# Segment lengths as fractions of stature (Drillis and Contini, tabled by Winter).
UPPER_ARM_RATIO = 0.186
FOREARM_RATIO = 0.146
HAND_RATIO = 0.108
SHOULDER_HEIGHT_RATIO = 0.818
SHOULDER_WIDTH_RATIO = 0.259
# The palm frame (centre of the grip) along the fingers and out of the palm, as fractions of hand length.
GRIP_ALONG_RATIO = 0.4
GRIP_OUT_RATIO = 0.2

JOINTS = (
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "elbow_flexion",
    "forearm_pronation",
    "wrist_flexion",
    "wrist_deviation",
)
# Range of motion in degrees (AAOS): (min, max) in the positive directions of the module docstring.
# Shoulder adduction is not in the AAOS table; 30 degrees (Kendall) lets the hand cross the body.
RANGE_OF_MOTION_DEG = (
    (-60.0, 180.0),  # extension 60 / flexion 180
    (-30.0, 180.0),  # adduction 30 / abduction 180
    (-90.0, 70.0),  # external 90 / internal 70
    (0.0, 150.0),  # elbow flexion
    (-80.0, 80.0),  # supination 80 / pronation 80
    (-70.0, 80.0),  # extension 70 / flexion 80
    (-20.0, 30.0),  # radial 20 / ulnar 30
)
# Relaxed forearm-forward pose: upper arm near the body, elbow bent, thumb up.
REST_DEG = (10.0, 15.0, 0.0, 80.0, 0.0, 0.0, 0.0)
WEIGHTS = (1.0, 1.0, 0.6, 0.6, 0.4, 0.3, 0.3)

# Axis of each joint (right arm) in its frame at zero; the left arm's axes are -M a with M = diag(1, -1, 1).
RIGHT_AXES = ((0, -1, 0), (-1, 0, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1), (1, 0, 0), (0, 1, 0))
# Euler signs of the closed form (shoulder Ry Rx Rz, wrist Rz Rx Ry) for each side; the elbow is fixed about -y.
SIGNS = {"right": (-1, -1, 1, 1, 1, 1, 1), "left": (-1, 1, -1, 1, -1, -1, 1)}


class HumanArm(SerialArm):
    """A person's arm of a given stature (metres) and side, with the palm frame as the tool.

    Palm frame: origin at the centre of the grip, z out of the palm towards the object, x along the fingers.
    `rest` (q*) and `weights` (w) define the ergonomic cost `sqrt(sum w (q - q*)^2)`; both are radians-based
    tensors [7] and may be overridden.
    """

    def __init__(
        self,
        stature: float = 1.75,
        side: str = "right",
        rest: torch.Tensor | None = None,
        weights: torch.Tensor | None = None,
    ):
        if not (isinstance(stature, int | float) and math.isfinite(stature) and stature > 0):
            raise ValueError(f"stature: expected finite metres > 0, got {stature!r}")
        if side not in SIGNS:
            raise ValueError(f"side: expected 'right' or 'left', got {side!r}")
        self.stature = float(stature)
        self.side = side
        self.upper_arm = UPPER_ARM_RATIO * stature
        self.forearm = FOREARM_RATIO * stature
        self.hand = HAND_RATIO * stature
        self.shoulder_height = SHOULDER_HEIGHT_RATIO * stature
        self.shoulder_width = SHOULDER_WIDTH_RATIO * stature
        mirror = 1.0 if side == "right" else -1.0
        axes = [(-x, y, -z) if side == "left" else (x, y, z) for x, y, z in RIGHT_AXES]
        limits = [(math.radians(lo), math.radians(hi)) for lo, hi in RANGE_OF_MOTION_DEG]
        prefix = f"{side}_"
        links = [
            f"{prefix}shoulder",
            f"{prefix}shoulder_flexion_link",
            f"{prefix}shoulder_abduction_link",
            f"{prefix}upper_arm",
            f"{prefix}forearm",
            f"{prefix}forearm_pronation_link",
            f"{prefix}wrist_flexion_link",
            f"{prefix}hand",
        ]
        origins = [(0.0, 0.0, 0.0)] * 3 + [(0.0, 0.0, -self.upper_arm), (0.0, 0.0, 0.0)]
        origins += [(0.0, 0.0, -self.forearm), (0.0, 0.0, 0.0)]
        specs = [
            JointSpec(
                name=prefix + joint,
                parent=links[i],
                child=links[i + 1],
                kind="revolute",
                xyz=origins[i],
                axis=axes[i],
                lower=limits[i][0],
                upper=limits[i][1],
                velocity=3.0,
            )
            for i, joint in enumerate(JOINTS)
        ]
        # Palm: x along the fingers (-z of the hand), z out of the palm (towards the body at zero: +y right).
        self.hand_T_palm = torch.tensor(
            [
                [0.0, -mirror, 0.0, 0.0],
                [0.0, 0.0, mirror, mirror * GRIP_OUT_RATIO * self.hand],
                [-1.0, 0.0, 0.0, -GRIP_ALONG_RATIO * self.hand],
                [0.0, 0.0, 0.0, 1.0],
            ],
            dtype=torch.float64,
        )
        specs.append(
            JointSpec(
                name=f"{prefix}palm_joint",
                parent=links[-1],
                child=f"{prefix}palm",
                kind="fixed",
                xyz=tuple(self.hand_T_palm[:3, 3].tolist()),
                rpy=(0.0, math.pi / 2, mirror * math.pi / 2),
            )
        )
        body, geometry = human_body(
            side, self.stature, self.upper_arm, self.forearm, self.hand, self.shoulder_height, self.shoulder_width
        )
        self.body_joints, self.bodies = body, geometry  # the torso's and head's fixed joints; every link's solids
        urdf = emit_urdf(f"human_{side}_arm", links[0], specs + body, geometry)
        super().__init__(urdf, f"{prefix}palm", links[0])
        self.geometry = SRSGeometry(self.upper_arm, self.forearm, SIGNS[side], self.joint_limits)
        self._palm_T_hand_by_dtype: dict[torch.dtype, torch.Tensor] = {}
        self.rest = torch.tensor([math.radians(v) for v in REST_DEG], dtype=torch.float64) if rest is None else rest
        self.weights = torch.tensor(WEIGHTS, dtype=torch.float64) if weights is None else weights
        for name, value in (("rest", self.rest), ("weights", self.weights)):
            if not isinstance(value, torch.Tensor) or value.shape != (7,) or not torch.isfinite(value).all():
                raise ValueError(f"{name}: expected a finite tensor of shape [7]")
        if not self.within_limits(self.rest.to(torch.float64)):
            raise ValueError("rest: the rest configuration lies outside the joint limits")
        if (self.weights < 0).any():
            raise ValueError("weights: cost weights must be non-negative")

    def inverse(
        self, base_T_palm: torch.Tensor, swivel_samples: int = 16, dtype: torch.dtype | None = None
    ) -> IKSolution:
        """Closed-form IK of palm poses [..., 4, 4] in the shoulder frame: q [..., N, 7], valid [..., N], and each
        solution's swivel angle and swivel sample spacing [..., N] (zero for a target without a solution).

        N = swivel_samples x (shoulder branches x wrist branches that the limits allow). Every valid solution
        is within the joint limits and reaches its target; an unreachable target has no valid solution. `dtype`
        is the IK's (the poses' by default): given, the hand frames are composed element by element in the poses'
        dtype (`compose`; for float64 poses as the planner's compiled sums compose them, `kinematics.srs_sums`)
        and rounded to it once.
        """
        check_transforms(base_T_palm, "base_T_palm")
        check_dtype(base_T_palm, "base_T_palm")
        self._solutions_per_target(swivel_samples)
        batch = base_T_palm.shape[:-2]
        base_T_hand = self._hand_frames(base_T_palm.reshape(-1, 4, 4), dtype)
        solution = solve_dense(base_T_hand[:, :3, :3], base_T_hand[:, :3, 3], self.geometry, swivel_samples)
        assert solution.swivel is not None and solution.swivel_step is not None  # the closed form gives both
        N = solution.valid.shape[-1]
        return IKSolution(
            q=solution.q.reshape(*batch, N, 7),
            valid=solution.valid.reshape(*batch, N),
            swivel=solution.swivel.reshape(*batch, N),
            swivel_step=solution.swivel_step.reshape(*batch, N),
        )

    def inverse_solvable(
        self, base_T_palm: torch.Tensor, swivel_samples: int = 16, dtype: torch.dtype | None = None
    ) -> tuple[torch.Tensor, IKSolution]:
        """`inverse` of palm poses [B, 4, 4], kept for the targets that have a solution only: their indices [M]
        and their solutions [M, N]; every other target has none. A plan's targets are mostly out of reach or of
        the joint limits, and so need neither the memory nor the copies of `inverse`'s dense result. `dtype` as in
        `inverse`.

        The poses are not checked (a planner's are products of checked object poses and grasps: checking each
        of them cost a fifth of the IK); `inverse` checks its own."""
        self._solutions_per_target(swivel_samples)
        base_T_hand = self._hand_frames(base_T_palm, dtype)
        return solve(base_T_hand[:, :3, :3], base_T_hand[:, :3, 3], self.geometry, swivel_samples)

    def _hand_frames(self, base_T_palm: torch.Tensor, dtype: torch.dtype | None) -> torch.Tensor:
        """Hand frames [B, 4, 4] of palm poses [B, 4, 4] in their dtype; with `dtype`, made as
        `kinematics.srs_sums.target_sums` makes them (`compose`: `@` may sum in another order where the BLAS
        differs, at a tenth more time on large batches) and rounded to it once."""
        palm_T_hand = self.palm_T_hand(base_T_palm.dtype)
        if dtype is None:
            return base_T_palm @ palm_T_hand
        check_dtype(torch.empty(0, dtype=dtype), "dtype")
        return compose(base_T_palm, palm_T_hand).to(dtype)

    def palm_T_hand(self, dtype: torch.dtype) -> torch.Tensor:
        """The hand frame (the closed form's wrist frame) in the palm frame, in `dtype` (made once per dtype)."""
        if dtype not in self._palm_T_hand_by_dtype:
            self._palm_T_hand_by_dtype[dtype] = invert(self.hand_T_palm.to(dtype))
        return self._palm_T_hand_by_dtype[dtype]

    def _solutions_per_target(self, swivel_samples: int) -> int:
        if not isinstance(swivel_samples, int) or swivel_samples < 1:
            raise ValueError(f"swivel_samples: expected a positive integer, got {swivel_samples!r}")
        return solutions_per_target(self.geometry, swivel_samples)

    def swivel(self, q: torch.Tensor) -> torch.Tensor:
        """Swivel angle [...] in [0, 2pi) of configurations [..., 7], in the convention of `inverse`."""
        return swivel_angle(q, self.geometry)
