"""Closed-form human-arm IK: coverage, exactness, limits, swivel density, bad input."""

import math
import multiprocessing

import numpy as np
import pytest
import torch

from kinematics import HumanArm, PoseError, srs_ik, srs_kernel
from kinematics.se3 import invert, make_transform, pose_error, rot_x, rot_y, rot_z
from kinematics.srs_ik import kernel_parameters
from tests.conftest import random_configurations

POSITION_TOLERANCE, ROTATION_TOLERANCE = 1e-4, 1e-3


def wrapped(angle: torch.Tensor) -> torch.Tensor:
    return (angle + math.pi).remainder(2 * math.pi) - math.pi


def assert_solutions_are_exact(arm: HumanArm, targets: torch.Tensor, solution) -> None:
    """Every valid solution lies within the limits and reaches its target, checked in float64."""
    q = solution.q.double()
    assert arm.within_limits(q)[solution.valid].all()
    distance, angle = pose_error(arm.forward(q), targets.double().unsqueeze(-3))
    assert distance[solution.valid].max() <= POSITION_TOLERANCE
    assert angle[solution.valid].max() <= ROTATION_TOLERANCE


@pytest.mark.parametrize("side", ["right", "left"])
def test_ik_of_10k_random_configurations(side):
    arm = HumanArm(side=side)
    q0 = random_configurations(arm.joint_limits, 10_000, seed=11)
    targets = arm.forward(q0)
    solution = arm.inverse(targets, swivel_samples=16)
    solved = solution.valid.any(-1)
    assert solved.float().mean() >= 0.995
    assert_solutions_are_exact(arm, targets, solution)

    # The solution nearest to the original configuration lies within one swivel step of it.
    difference = wrapped(solution.q - q0[:, None]).abs().amax(-1)
    nearest = torch.where(solution.valid, difference, math.inf).argmin(-1, keepdim=True)
    swivel_gap = wrapped(solution.swivel.gather(-1, nearest)[:, 0] - arm.swivel(q0)).abs()
    step = solution.swivel_step.gather(-1, nearest)[:, 0]
    assert (swivel_gap[solved] <= step[solved] + 1e-9).all()


def test_float32_solutions_meet_the_tolerances(right_arm):
    q0 = random_configurations(right_arm.joint_limits, 2000, seed=12)
    targets = right_arm.forward(q0).float()
    solution = right_arm.inverse(targets)
    assert solution.q.dtype == torch.float32
    assert solution.valid.any(-1).float().mean() >= 0.995
    assert_solutions_are_exact(right_arm, targets, solution)


def test_returned_swivel_angles_are_those_of_the_solutions(right_arm):
    q0 = random_configurations(right_arm.joint_limits, 200, seed=13)
    solution = right_arm.inverse(right_arm.forward(q0))
    gap = wrapped(right_arm.swivel(solution.q) - solution.swivel).abs()
    assert gap[solution.valid].max() < 1e-5  # ill-conditioned only as the elbow straightens


def test_more_swivel_samples_give_more_solutions(right_arm):
    targets = right_arm.forward(random_configurations(right_arm.joint_limits, 300, seed=14))
    few, many = right_arm.inverse(targets, swivel_samples=4), right_arm.inverse(targets, swivel_samples=32)
    assert few.q.shape[-2] * 8 == many.q.shape[-2]
    assert many.valid.sum() > 6 * few.valid.sum()
    assert few.valid.any(-1).float().mean() >= 0.995


def test_every_solution_is_distinct_and_the_batch_shape_is_kept(right_arm):
    targets = right_arm.forward(random_configurations(right_arm.joint_limits, 12, seed=15)).reshape(3, 4, 4, 4)
    solution = right_arm.inverse(targets)
    assert solution.q.shape[:2] == (3, 4) and solution.valid.shape == solution.q.shape[:-1]
    single = right_arm.inverse(targets[1, 2])
    torch.testing.assert_close(single.q, solution.q[1, 2])


def test_unreachable_targets_have_no_solution(right_arm):
    reach = right_arm.upper_arm + right_arm.forearm + right_arm.hand
    far = make_transform(torch.eye(3, dtype=torch.float64), torch.tensor([reach + 0.05, 0.0, 0.0]).double())
    # Palm at the shoulder: the elbow cannot fold past 150 degrees.
    near = make_transform(torch.eye(3, dtype=torch.float64), torch.zeros(3, dtype=torch.float64))
    # Reachable position, but with the palm facing straight away from the wrist (beyond wrist limits).
    q = torch.tensor([math.pi / 2, 0, 0, 0, 0, 0, 0], dtype=torch.float64)
    reached = right_arm.forward(q)
    twisted = reached.clone()
    twisted[:3, :3] = reached[:3, :3] @ rot_y(torch.tensor(math.pi, dtype=torch.float64))
    twisted[:3, 3] = reached[:3, 3]
    solution = right_arm.inverse(torch.stack((far, near, twisted)))
    assert not solution.valid.any()


def test_straight_arm_and_gimbal_lock_are_solved(right_arm):
    # Elbow straight (its limit), and shoulder abduction at exactly 90 degrees (Y-X-Z gimbal lock).
    q = torch.tensor(
        [[0.3, 0.4, 0.2, 0.0, 0.1, 0.2, 0.1], [0.0, math.pi / 2, 0.0, 1.0, 0.0, 0.0, 0.0]], dtype=torch.float64
    )
    targets = right_arm.forward(q)
    solution = right_arm.inverse(targets, swivel_samples=64)
    assert solution.valid.any(-1).all()
    assert_solutions_are_exact(right_arm, targets, solution)


def test_euler_extraction_is_exact_on_both_branches_and_at_the_lock():
    generator = torch.Generator().manual_seed(16)
    angles = (torch.rand(500, 3, generator=generator, dtype=torch.float64) - 0.5) * 2 * math.pi
    angles[:50, 1] = math.pi / 2
    angles[50:100, 1] = -math.pi / 2
    shoulder = rot_y(angles[:, 0]) @ rot_x(angles[:, 1]) @ rot_z(angles[:, 2])
    wrist = rot_z(angles[:, 0]) @ rot_x(angles[:, 1]) @ rot_y(angles[:, 2])

    def euler(shoulder_R, wrist_R):
        # Constant rotations (only C of A sin psi + B cos psi + C), at one swivel angle.
        coefficients = np.zeros((1, 2, 3, 3, 3))
        coefficients[0, 0, :, :, 2], coefficients[0, 1, :, :, 2] = shoulder_R, wrist_R
        y, x = np.zeros((1, srs_kernel.ARGUMENTS, 1)), np.zeros((1, srs_kernel.ARGUMENTS, 1))
        code = np.full((1, 1), srs_kernel.LIVE, dtype=np.int8)
        srs_kernel.swivel_arguments(coefficients, 0, np.array([0.3]), np.array([0.9]), 1, y, x, 0, code, 0, 0)
        a = np.arctan2(y, x)[0, :, 0]
        return srs_kernel.shoulder_angles(a[0], a[1], a[2], a[3], code[0, 0] >> 2), tuple(a[4:])

    def shoulder_euler(r):
        return euler(r, np.eye(3))[0]

    def wrist_euler(r):
        return euler(np.eye(3), r)[1]

    for flip in (False, True):
        for R, extract, compose in (
            (shoulder, shoulder_euler, lambda a, b, c: rot_y(a) @ rot_x(b) @ rot_z(c)),
            (wrist, wrist_euler, lambda a, b, c: rot_z(a) @ rot_x(b) @ rot_y(c)),
        ):
            found = torch.tensor([srs_kernel.other_branch(*extract(r), flip) for r in R.numpy()], dtype=torch.float64)
            torch.testing.assert_close(compose(*found.unbind(-1)), R, atol=1e-12, rtol=0)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: torch.full((2, 4, 4), float("nan")), "NaN"),
        (lambda: torch.eye(4)[:3], r"shape \[\.\.\., 4, 4\]"),
        (lambda: torch.diag(torch.tensor([1.1, 1.0, 1.0, 1.0])), "not orthonormal"),
        (lambda: torch.diag(torch.tensor([1.0, 1.0, 1.0, 2.0])), "bottom row"),
        (lambda: torch.diag(torch.tensor([1.0, 1.0, -1.0, 1.0])), "reflection"),
        (lambda: torch.eye(4, dtype=torch.int64), "floating-point"),
        (lambda: torch.eye(4, dtype=torch.float16), "float32 or float64"),
        (lambda: torch.diag(torch.tensor([1e20, 1.0, 1.0, 1.0])), "not orthonormal"),
        (lambda: [[1, 0, 0, 0]] * 4, "torch.Tensor"),
    ],
)
@pytest.mark.filterwarnings("error::RuntimeWarning")  # a clear PoseError, not NumPy's overflow warnings
def test_bad_targets_are_rejected_with_the_problem_named(right_arm, make, message):
    with pytest.raises(PoseError, match=message):
        right_arm.inverse(make())


def test_bad_arguments_are_rejected(right_arm):
    with pytest.raises(ValueError, match="swivel_samples"):
        right_arm.inverse(torch.eye(4), swivel_samples=0)
    with pytest.raises(ValueError, match="side"):
        HumanArm(side="middle")
    with pytest.raises(ValueError, match="stature"):
        HumanArm(stature=float("nan"))
    with pytest.raises(ValueError, match="rest"):
        HumanArm(rest=torch.zeros(6))
    with pytest.raises(PoseError, match="NaN"):
        right_arm.forward(torch.full((7,), float("nan")))
    with pytest.raises(PoseError, match=r"\[\.\.\., 7\]"):
        right_arm.forward(torch.zeros(6))


def test_the_solvable_targets_carry_every_solution_of_the_dense_result(right_arm):
    """`inverse_solvable` keeps the targets that may have a solution (in and out of reach, in and out of the
    joint limits here) with the same solutions as `inverse`; every target it leaves out has none there."""
    q0 = random_configurations(right_arm.joint_limits, 300, seed=21)
    reachable = right_arm.forward(q0)
    twisted = reachable.clone()
    twisted[:, :3, :3] = reachable[:, :3, :3] @ rot_x(torch.tensor(2.5, dtype=torch.float64))  # mostly past the wrist
    far = reachable.clone()
    far[:, :3, 3] *= 3.0
    targets = torch.cat((reachable, twisted, far))
    dense = right_arm.inverse(targets)
    index, solvable = right_arm.inverse_solvable(targets)
    left_out = torch.ones(targets.shape[0], dtype=torch.bool)
    left_out[index] = False
    assert not dense.valid[left_out].any() and left_out[300:].sum() > 100
    assert torch.equal(solvable.valid, dense.valid[index]) and dense.valid[index].any(-1).float().mean() > 0.9
    assert torch.equal(solvable.q, dense.q[index]) and torch.equal(solvable.swivel, dense.swivel[index])


def test_a_branch_without_a_feasible_arc_has_no_solution_and_zero_configurations(right_arm):
    """The closed form computes joint values only on the shoulder branches that have a feasible swivel arc (a
    positive sample spacing); no sample of any other branch is valid, and its configurations are left at zero."""
    q0 = random_configurations(right_arm.joint_limits, 300, seed=22)
    solution = right_arm.inverse(right_arm.forward(q0).float())
    S = 16
    valid = solution.valid.view(300, -1, S)
    dead = solution.swivel_step.view(300, -1, S)[..., 0] == 0  # [target, branch]
    assert dead.any() and (~dead).any()
    assert not valid[dead].any() and valid[~dead].any()
    assert (solution.q.view(300, -1, S, 7)[dead] == 0).all()


@pytest.mark.parametrize("side", ["right", "left"])
def test_the_group_tables_hold_the_limit_test_of_every_sign_pattern(side):
    """The kernel looks a group's limit test up by the signs of its six limit sinusoids: the same answer as the
    test on the values themselves, at random values (the middle angle's sine anywhere in [-1, 1])."""
    rows, branches, *limit_test = srs_ik.group_limits(HumanArm(side=side).geometry)
    tables = srs_kernel.group_tables(rows, branches, *limit_test)
    generator = np.random.default_rng(5)
    seen = np.zeros_like(tables)
    for values in generator.standard_normal((3000, 12)):
        for group in range(2):
            first = 6 * group
            sine = generator.uniform(-1.0, 1.0)
            values[first + 2], values[first + 3] = sine - rows[first + 2, 4], sine - rows[first + 3, 4]
            state = sum(1 << i for i in range(6) if values[first + i] > 0.0)
            for slot in range(2):
                flip = branches[group, slot]
                inside = flip >= 0 and srs_kernel._group_ok(values, first, group, flip, *limit_test)
                assert tables[group, slot, state] == inside
                seen[group, slot, state] |= inside
    assert seen.sum() >= 8  # feasible patterns of both groups were met


def reach_test(arm: HumanArm, rotations: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
    """The kernel's necessary test of each wrist frame."""
    parameters = kernel_parameters(arm.geometry, rotations.dtype)
    return torch.tensor(
        [
            srs_kernel.reach_geometry(
                *R[:, 2], *p, parameters.lengths, parameters.limits, parameters.bend, parameters.eps, 0.0
            )[0]
            for R, p in zip(rotations.double().numpy(), centres.double().numpy(), strict=True)
        ]
    )


@pytest.mark.parametrize("side", ["right", "left"])
def test_the_reach_test_passes_every_wrist_frame_of_a_configuration_within_the_limits(side):
    """The kernel's reach test only drops targets without a solution: the wrist frames of random
    configurations, and of configurations with every joint but the elbow at a limit, all pass; a hand bent back
    along the forearm does not. (A straight elbow is left out: the URDF's float32 lengths put its wrist ~1e-8 m
    past the reach.)"""
    arm = HumanArm(side=side)
    limits = arm.joint_limits
    corners = torch.cartesian_prod(*limits)  # every joint at one of its limits: 128 configurations
    corners[:, 3] = limits[3].mean()
    q = torch.cat((random_configurations(limits, 5_000, seed=22), corners))
    base_T_hand = arm.forward(q) @ invert(arm.hand_T_palm)
    for dtype in (torch.float64, torch.float32):
        frames = base_T_hand.to(dtype)
        assert reach_test(arm, frames[:, :3, :3], frames[:, :3, 3]).all()
    # With the elbow flexed under 45 degrees, the hand pointing back at the shoulder (its -z axis along wrist ->
    # shoulder) is far from every forearm direction.
    wrist = base_T_hand[q[:, 3] < math.pi / 4, :3, 3]
    z = wrist / wrist.norm(dim=-1, keepdim=True)
    x = torch.linalg.cross(z, torch.tensor([0.3, 0.5, 0.8], dtype=torch.float64).expand_as(z))
    x = x / x.norm(dim=-1, keepdim=True)
    turned = torch.stack((x, torch.linalg.cross(z, x), z), -1)
    assert not reach_test(arm, turned, wrist).any()


def test_the_solution_does_not_depend_on_the_threads_or_the_parts(right_arm, monkeypatch):
    """`solve` splits a batch into parts shared by threads; any split gives the same solutions in the same
    order."""
    q0 = random_configurations(right_arm.joint_limits, 3000, seed=23)
    targets = right_arm.forward(q0)
    targets[::3, :3, 3] *= 1.5  # a third out of reach: parts find different numbers of solvable targets
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        index, whole = right_arm.inverse_solvable(targets)
        monkeypatch.setattr(srs_ik, "PART", 7)
        torch.set_num_threads(2)
        split_index, split = right_arm.inverse_solvable(targets)
    finally:
        torch.set_num_threads(threads)
    assert torch.equal(index, split_index) and 1500 < index.shape[0] < 2500
    for name in ("q", "valid", "swivel", "swivel_step"):
        assert torch.equal(getattr(whole, name), getattr(split, name)), name


def _pool_answers() -> None:
    assert srs_ik._pool(2).submit(int, "7").result(timeout=10) == 7


def test_a_forked_child_gets_a_working_thread_pool():
    """A forked child inherits the kernel's thread pool without its threads: it makes its own rather than wait
    on the dead one (only Python threads run in the child, no torch work)."""
    srs_ik._pool(2).submit(int, "1").result()  # the parent's pool exists and has run
    child = multiprocessing.get_context("fork").Process(target=_pool_answers)
    child.start()
    child.join(30)
    if child.is_alive():
        child.kill()
    assert child.exitcode == 0
