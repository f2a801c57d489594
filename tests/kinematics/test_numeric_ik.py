"""Numeric IK on pytorch-kinematics: verified solutions, limits, seeds, duplicates, any URDF."""

import math

import pytest
import torch

from kinematics import IKSolution, PoseError, PR2Arm, SerialArm, solve_numeric
from kinematics.se3 import make_transform, pose_error
from kinematics.urdf import JointSpec, emit_urdf
from tests.conftest import random_configurations


def assert_verified(arm, targets, solution):
    assert arm.within_limits(solution.q)[solution.valid].all()
    distance, angle = pose_error(arm.forward(solution.q), targets.unsqueeze(-3))
    assert distance[solution.valid].max() <= 1e-4 and angle[solution.valid].max() <= 1e-3


def test_pr2_ik_solves_reachable_poses_with_verified_solutions(pr2):
    q0 = random_configurations(pr2.sampling_limits, 400, seed=21)
    targets = pr2.forward(q0)
    solution = pr2.inverse(targets, seed=0)
    assert solution.q.shape == (400, 10, 7)
    assert solution.valid.any(-1).float().mean() >= 0.9
    assert_verified(pr2, targets, solution)
    continuous = solution.q[..., pr2.continuous]
    assert ((continuous >= -math.pi) & (continuous < math.pi)).all()


def test_seed_makes_the_solver_deterministic_and_changes_its_starts(pr2):
    targets = pr2.forward(random_configurations(pr2.sampling_limits, 50, seed=22))
    first, again = pr2.inverse(targets, seed=3), pr2.inverse(targets, seed=3)
    assert torch.equal(first.q, again.q) and torch.equal(first.valid, again.valid)
    other = pr2.inverse(targets, seed=4)
    assert not torch.equal(first.q, other.q)


def test_near_duplicate_solutions_are_merged(pr2):
    targets = pr2.forward(random_configurations(pr2.sampling_limits, 100, seed=23))
    solution = pr2.inverse(targets, seed=0, retries=12)
    difference = solution.q[:, :, None] - solution.q[:, None]
    difference[..., pr2.continuous] = (difference[..., pr2.continuous] + math.pi).remainder(2 * math.pi) - math.pi
    close = difference.abs().amax(-1) <= 1e-3
    both_valid = solution.valid[:, :, None] & solution.valid[:, None]
    off_diagonal = ~torch.eye(12, dtype=torch.bool)
    assert not (close & both_valid & off_diagonal).any()


def test_unreachable_pose_has_no_solution(pr2):
    far = make_transform(torch.eye(3, dtype=torch.float64), torch.tensor([3.0, 0.0, 1.0], dtype=torch.float64))
    assert not pr2.inverse(far).valid.any()


def test_works_on_any_urdf_chain():
    """A user's URDF: a planar 3-link arm with a continuous base joint."""
    joints = [
        JointSpec("base", "root", "l1", "continuous", axis=(0, 0, 1)),
        JointSpec("j2", "l1", "l2", "revolute", xyz=(0.5, 0, 0), axis=(0, 0, 1), lower=-2.5, upper=2.5),
        JointSpec("j3", "l2", "l3", "revolute", xyz=(0.4, 0, 0), axis=(0, 0, 1), lower=-2.5, upper=2.5),
        JointSpec("tool", "l3", "tip", "fixed", xyz=(0.2, 0, 0)),
    ]
    arm = SerialArm(emit_urdf("planar", "root", joints), tip="tip", root="root")
    assert arm.joint_names == ["base", "j2", "j3"]
    q0 = random_configurations(arm.sampling_limits, 100, seed=24)
    targets = arm.forward(q0)
    solution = solve_numeric(arm, targets, seed=1, retries=8, early_stop=False)
    assert solution.valid.any(-1).float().mean() >= 0.95
    assert_verified(arm, targets, solution)


def test_the_numeric_solver_agrees_with_the_closed_form_on_the_human_arm(right_arm):
    q0 = random_configurations(right_arm.joint_limits, 100, seed=25)
    targets = right_arm.forward(q0)
    numeric = solve_numeric(right_arm, targets, seed=0)
    closed = right_arm.inverse(targets)
    # One result type: the closed form adds the swivel angles and their spacing, numeric IK has none.
    assert isinstance(numeric, IKSolution) and isinstance(closed, IKSolution)
    assert numeric.swivel is None and numeric.swivel_step is None
    assert closed.swivel is not None and closed.swivel_step is not None and closed.swivel.shape == closed.valid.shape
    # Every target the numeric solver solves, the closed form solves too.
    assert (closed.valid.any(-1) | ~numeric.valid.any(-1)).all()
    assert_verified(right_arm, targets, numeric)


def test_bad_input_is_rejected(pr2):
    with pytest.raises(PoseError, match="NaN"):
        pr2.inverse(torch.full((4, 4), float("nan"), dtype=torch.float64))
    with pytest.raises(ValueError, match="retries"):
        pr2.inverse(torch.eye(4, dtype=torch.float64), retries=0)
    with pytest.raises(ValueError, match="torso"):
        PR2Arm(torso=1.0)
    with pytest.raises(ValueError, match="cannot build a chain"):
        SerialArm("<robot name='x'><link name='a'/></robot>", tip="b", root="a")
