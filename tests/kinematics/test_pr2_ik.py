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


def reference_refine(arm: PR2Arm, d: torch.Tensor, rotation: torch.Tensor, low: torch.Tensor, high: torch.Tensor):
    """The golden-section search of the roll as torch operations over every target in step, all of them for every
    step until each one's best violation is 0 (the implementation before the compiled one)."""
    golden = (math.sqrt(5.0) - 1.0) / 2.0

    def evaluate(roll: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        q, violation = pr2_ik._branches(arm, d, rotation, roll[:, None])
        violation, branch = violation[:, 0].min(-1)
        return q[torch.arange(roll.shape[0]), 0, branch], violation

    left, right = high - golden * (high - low), low + golden * (high - low)
    (q_left, f_left), (q_right, f_right) = evaluate(left), evaluate(right)
    best_q, best_f = torch.where((f_left <= f_right)[:, None], q_left, q_right), torch.minimum(f_left, f_right)
    for _ in range(pr2_ik.REFINE_ITERATIONS):
        if not bool(best_f.any()):
            break
        keep = f_left <= f_right
        low, high = torch.where(keep, low, left), torch.where(keep, right, high)
        new = torch.where(keep, high - golden * (high - low), low + golden * (high - low))
        q_new, f_new = evaluate(new)
        better = f_new < best_f
        best_q, best_f = torch.where(better[:, None], q_new, best_q), torch.where(better, f_new, best_f)
        left, right, f_left, f_right = (
            torch.where(keep, new, right),
            torch.where(keep, left, new),
            torch.where(keep, f_new, f_right),
            torch.where(keep, f_left, f_new),
        )
    return best_q, best_f


def test_the_compiled_refinement_is_the_golden_section_search_each_target_on_its_own(pr2):
    """The refinement (`pr2_kernel.refine`, each target stopping once within its limits) gives, to the bit, the
    torch search that steps every target until all are within their limits, for targets it solves and for a pose
    just out of reach (the elbow 0.05 rad past its limit, which takes every step), and a target's answer alone is
    its answer in the batch."""
    q = torch.tensor([-0.5, 0.3, -1.0, -1.2, 0.5, -0.8, 0.2], dtype=torch.float64)
    q[3] = pr2.joint_limits[3, 0] - 0.05
    out_of_reach = pr2.forward(q)
    targets = torch.cat((reachable_poses(pr2, 400, 35, 0.5), out_of_reach[None]))
    d, rotation = pr2_ik._wrist_centre(pr2, targets)
    low, high = (float(v) for v in pr2.joint_limits[2])
    centre = low + (high - low) * torch.rand(
        targets.shape[0], generator=torch.Generator().manual_seed(3), dtype=torch.float64
    )
    step = (high - low) / (pr2_ik.ROLL_SAMPLES - 1)
    bracket = (centre - step).clamp_min(low), (centre + step).clamp_max(high)
    q_compiled, f_compiled = pr2_ik._refine(pr2, d, rotation, *bracket)
    q_reference, f_reference = reference_refine(pr2, d, rotation, *bracket)
    assert torch.equal(q_compiled, q_reference) and torch.equal(f_compiled, f_reference)
    solved = f_compiled == 0
    assert 20 < int(solved.sum()) < targets.shape[0] - 20 and f_compiled[-1] > 0
    for i in (0, int(solved.nonzero()[0]), targets.shape[0] - 1):
        alone = pr2_ik._refine(pr2, d[i : i + 1], rotation[i : i + 1], bracket[0][i : i + 1], bracket[1][i : i + 1])
        assert torch.equal(alone[0][0], q_compiled[i]) and torch.equal(alone[1][0], f_compiled[i])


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
