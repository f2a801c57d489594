"""The PR2's closed-form IK: it finds what is reachable (joints at their limits included), every solution verified
by forward kinematics in float64, deterministic and independent of the batch, and the choice farthest from limits."""

import math

import pytest
import torch

from kinematics import PR2Arm, pr2_ik
from kinematics.pr2_ik import farthest_from_limits, solve_pr2
from kinematics.se3 import make_transform, pose_error
from tests.conftest import random_configurations


def reachable_poses(arm: PR2Arm, count: int, seed: int, at_limit: float) -> torch.Tensor:
    """Tool poses of random configurations, each limited joint at one of its limits with probability `at_limit`."""
    q = random_configurations(arm.sampling_limits, count, seed)
    generator = torch.Generator().manual_seed(seed + 1)
    pinned = (torch.rand(count, 7, generator=generator) < at_limit) & ~arm.continuous
    upper = torch.rand(count, 7, generator=generator) < 0.5
    limit = torch.where(upper, arm.sampling_limits[:, 1], arm.sampling_limits[:, 0])
    return arm.forward(torch.where(pinned, limit, q))


def assert_verified(arm: PR2Arm, targets: torch.Tensor, q: torch.Tensor, valid: torch.Tensor) -> None:
    assert q.dtype == torch.float64
    assert arm.within_limits(q)[valid].all()
    target, solution = valid.nonzero(as_tuple=True)
    distance, angle = pose_error(arm.forward(q[target, solution]), targets[target])
    # Exact but for rounding, and for values clamped into a limit they passed by at most LIMIT_TOLERANCE (1e-5 rad).
    assert distance.max() <= 2e-5 and angle.max() <= 2e-5


@pytest.mark.parametrize(("seed", "at_limit"), [(31, 0.0), (32, 0.2)])
def test_finds_at_least_999_in_1000_reachable_poses(pr2, seed, at_limit):
    targets = reachable_poses(pr2, 2000, seed, at_limit)
    solution = solve_pr2(pr2, targets)
    assert solution.valid.any(-1).float().mean() >= 0.999
    assert_verified(pr2, targets, solution.q, solution.valid)
    continuous = solution.q[..., pr2.continuous]
    assert ((continuous >= -math.pi) & (continuous < math.pi)).all()


def test_more_than_one_solution_per_pose_over_the_roll_samples(pr2):
    solution = solve_pr2(pr2, reachable_poses(pr2, 200, 33, 0.0))
    assert solution.valid.sum(-1).float().median() >= 4


def test_deterministic_and_each_pose_answered_on_its_own(pr2):
    targets = reachable_poses(pr2, 64, 34, 0.3)
    batch, again = solve_pr2(pr2, targets), solve_pr2(pr2, targets)
    assert torch.equal(batch.q, again.q) and torch.equal(batch.valid, again.valid)
    for i in (0, 17, 63):
        alone = solve_pr2(pr2, targets[i])
        assert torch.equal(alone.valid, batch.valid[i])
        torch.testing.assert_close(alone.q[alone.valid], batch.q[i][batch.valid[i]], atol=1e-12, rtol=0)


def test_the_refinement_stopping_once_every_target_is_within_its_limits_changes_no_solution(pr2, monkeypatch):
    """The golden-section refinement stops once every target it refines has a solution within the limits: a target
    that only refinement solves gets the same solution alone (where the refinement stops early) as beside a pose
    just out of reach (the elbow 0.05 rad past its limit), whose refinement runs every step."""
    evaluations: list[int] = []
    branches = pr2_ik._branches
    monkeypatch.setattr(pr2_ik, "_branches", lambda *args: evaluations.append(1) or branches(*args))
    every_step = 1 + 2 + pr2_ik.REFINE_ITERATIONS  # the samples, the first bracket, then one per step
    q = torch.tensor([-0.5, 0.3, -1.0, -1.2, 0.5, -0.8, 0.2], dtype=torch.float64)
    q[3] = pr2.joint_limits[3, 0] - 0.05
    out_of_reach = pr2.forward(q)
    evaluations.clear()
    assert not solve_pr2(pr2, out_of_reach).valid.any() and len(evaluations) == every_step
    targets = reachable_poses(pr2, 2000, 35, 0.5)
    solution = solve_pr2(pr2, targets)
    refined = (~solution.valid[:, :-1].any(-1) & solution.valid[:, -1]).nonzero().squeeze(-1)
    stopped_early = 0
    for i in refined[:40].tolist():
        evaluations.clear()
        alone = solve_pr2(pr2, targets[i])
        if len(evaluations) == every_step:
            continue
        beside = solve_pr2(pr2, torch.stack((targets[i], out_of_reach)))
        assert bool(alone.valid[-1]) and bool(beside.valid[0, -1])
        torch.testing.assert_close(alone.q[-1], beside.q[0, -1], atol=1e-12, rtol=0)
        stopped_early += 1
    assert stopped_early >= 1


def test_unreachable_poses_have_no_solution(pr2):
    far = make_transform(torch.eye(3, dtype=torch.float64), torch.tensor([3.0, 0.0, 1.0], dtype=torch.float64))
    behind = make_transform(torch.eye(3, dtype=torch.float64), torch.tensor([-0.6, -0.2, 1.0], dtype=torch.float64))
    assert not solve_pr2(pr2, torch.stack((far, behind))).valid.any()


def test_chooses_the_valid_solution_farthest_from_the_limits(pr2):
    targets = reachable_poses(pr2, 50, 35, 0.0)
    solution = solve_pr2(pr2, targets)
    ok, chosen = farthest_from_limits(pr2, solution)
    assert torch.equal(ok, solution.valid.any(-1))
    limits = pr2.joint_limits[[0, 1, 2, 3, 5]]
    for i in ok.nonzero().squeeze(-1).tolist():
        candidates = solution.q[i][solution.valid[i]][:, [0, 1, 2, 3, 5]]
        margin = torch.minimum(candidates - limits[:, 0], limits[:, 1] - candidates) / (limits[:, 1] - limits[:, 0])
        best = candidates[margin.amin(-1).argmax()]
        torch.testing.assert_close(chosen[i, [0, 1, 2, 3, 5]], best, atol=0, rtol=0)
    assert_verified(pr2, targets[ok], chosen[ok][:, None], torch.ones(int(ok.sum()), 1, dtype=torch.bool))


def test_finds_poses_the_numeric_solver_finds(pr2):
    targets = reachable_poses(pr2, 300, 36, 0.2)
    numeric = pr2.inverse(targets, seed=0, retries=20, early_stop=False)
    closed = solve_pr2(pr2, targets)
    assert not (numeric.valid.any(-1) & ~closed.valid.any(-1)).any()
