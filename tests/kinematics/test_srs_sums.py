"""The closed form reduced to Boltzmann sums (`kinematics.srs_sums.target_sums`): equal to the same sums of `inverse`'s
solutions done by hand, whatever the threads and the range, or for listed targets; rounded to the IK's dtype once;
cancellable."""

import math

import numpy as np
import pytest
import torch

from kinematics import HumanArm, srs_ik
from kinematics.se3 import compose, make_transform, rot_x, rot_z
from kinematics.srs_sums import TargetSums, listed_target_sums, target_sums
from tests.conftest import random_configurations

SCALE = 6.85


def scene(arm: HumanArm, poses: int, grasps: int, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Object poses [P, 4, 4] near the arm's workspace and palm grasps [K, 4, 4] on the object, float64: palm
    poses of random configurations, split into an object pose and a grasp offset of a few centimetres, so that
    many targets are solvable and many are not."""
    generator = torch.Generator().manual_seed(seed)
    palms = arm.forward(random_configurations(arm.joint_limits, poses, seed=seed))
    angles = torch.rand(grasps, 2, generator=generator, dtype=torch.float64) * 2.0 - 1.0
    offsets = torch.rand(grasps, 3, generator=generator, dtype=torch.float64) * 0.1 - 0.05
    object_T_palm = make_transform(rot_z(angles[:, 0]) @ rot_x(angles[:, 1]), offsets)
    return palms, object_T_palm


def by_hand(arm: HumanArm, base_T_object, object_T_palm, samples, rest, weights, lam, dtype) -> TargetSums:
    """The sums target by target from `inverse`'s solutions, each shifted by the target's own least cost."""
    P, K = base_T_object.shape[0], object_T_palm.shape[0]
    palms = compose(base_T_object[:, None], object_T_palm[None]).reshape(-1, 4, 4)
    solution = arm.inverse(palms, samples, dtype)
    q, valid = solution.q.double().numpy(), solution.valid.numpy()
    sums = TargetSums(*(np.zeros(P * K) for _ in range(5)))
    sums.least[:] = math.inf
    for b in range(P * K):
        costs = [SCALE * math.sqrt(sum(w * (x - r) ** 2 for x, r, w in zip(q[b, n], rest, weights, strict=True)))
                 for n in range(q.shape[1]) if valid[b, n]]  # fmt: skip
        if costs:
            low = min(costs)
            weight = [math.exp(-lam * (c - low)) for c in costs]
            sums.solutions[b], sums.Z[b], sums.least[b] = len(costs), sum(weight), low
            sums.E[b] = sum(w * c for w, c in zip(weight, costs, strict=True))
            sums.S[b] = sum(costs)
    return sums


def summed(arm, base_T_object, object_T_palm, samples, rest, weights, lam, dtype, targets=None) -> TargetSums:
    P, K = base_T_object.shape[0], object_T_palm.shape[0]
    out = TargetSums(*(np.full(P * K, np.nan) for _ in range(5)))
    cost = (torch.tensor(rest, dtype=torch.float64), torch.tensor(weights, dtype=torch.float64), SCALE)
    targets = range(P * K) if targets is None else targets
    assert target_sums(arm, base_T_object, object_T_palm, samples, cost, lam, dtype, targets, out)
    return out


def assert_sums_equal(got: TargetSums, want: TargetSums, rtol: float = 1e-12) -> None:
    """The same solutions and least costs to the bit; the sums to `rtol`."""
    np.testing.assert_array_equal(got.solutions, want.solutions)
    np.testing.assert_array_equal(got.least, want.least)
    for name in ("Z", "E", "S"):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=rtol, atol=0.0, err_msg=name)


@pytest.mark.parametrize(
    ("side", "samples", "lam", "dtype"),
    [
        ("right", 16, 10.0, torch.float32),
        ("left", 5, 0.0, torch.float32),
        ("right", 3, 300.0, torch.float64),
    ],
)
def test_sums_equal_the_sums_of_the_solutions_done_by_hand(side, samples, lam, dtype):
    arm = HumanArm(side=side)
    base_T_object, object_T_palm = scene(arm, 12, 9, seed=3)
    rest = arm.rest.tolist()
    weights = [1.0, 0.5, 0.6, 0.2, 0.4, 0.3, 0.9]
    got = summed(arm, base_T_object, object_T_palm, samples, rest, weights, lam, dtype)
    want = by_hand(arm, base_T_object, object_T_palm, samples, rest, weights, lam, dtype)
    solved = want.solutions > 0
    assert 0.2 < solved.mean() < 0.95  # both kinds of target
    assert_sums_equal(got, want)


def test_sums_do_not_depend_on_the_threads_or_the_range(monkeypatch):
    arm = HumanArm()
    base_T_object, object_T_palm = scene(arm, 40, 30, seed=5)
    args = (arm, base_T_object, object_T_palm, 16, arm.rest.tolist(), arm.weights.tolist(), 10.0, torch.float32)
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        whole = summed(*args)
        torch.set_num_threads(2)
        monkeypatch.setattr(srs_ik, "PART", 7)  # many parts, shared by two threads
        split = summed(*args)
    finally:
        torch.set_num_threads(threads)
    for array_whole, array_split in zip(whole, split, strict=True):
        np.testing.assert_array_equal(array_split, array_whole)
    part = summed(*args, targets=range(333, 901))
    for array_whole, array_part in zip(whole, part, strict=True):
        np.testing.assert_array_equal(array_part[333:901], array_whole[333:901])
        assert np.isnan(array_part[:333]).all() and np.isnan(array_part[901:]).all()  # nothing else written


def test_listed_targets_have_the_sums_of_the_whole_range_to_the_bit(monkeypatch):
    arm = HumanArm()
    base_T_object, object_T_palm = scene(arm, 30, 20, seed=6)
    args = (arm, base_T_object, object_T_palm, 16, arm.rest.tolist(), arm.weights.tolist(), 10.0, torch.float32)
    whole = summed(*args)
    targets = np.random.default_rng(4).permutation(600)[:250]  # any order, repeats of none
    out = TargetSums(*(np.full(250, np.nan) for _ in range(5)))
    cost = (arm.rest, arm.weights, SCALE)
    monkeypatch.setattr(srs_ik, "PART", 9)  # many parts
    assert listed_target_sums(arm, base_T_object, object_T_palm, 16, cost, 10.0, torch.float32, targets, out)
    for array_whole, array_listed in zip(whole, out, strict=True):
        np.testing.assert_array_equal(array_listed, array_whole[targets])
    assert 0 < (out.solutions > 0).sum() < 250
    assert not listed_target_sums(arm, base_T_object, object_T_palm, 16, cost, 10.0, torch.float32, targets, out,
                                  lambda: True)  # fmt: skip


def test_float64_poses_are_rounded_to_the_ik_dtype_once_as_inverse_rounds_them():
    arm = HumanArm()
    base_T_object, object_T_palm = scene(arm, 10, 10, seed=8)
    args = (arm, base_T_object, object_T_palm, 16, arm.rest.tolist(), arm.weights.tolist(), 10.0)
    in_float32, in_float64 = summed(*args, torch.float32), summed(*args, torch.float64)
    assert_sums_equal(in_float32, by_hand(*args, torch.float32))
    assert_sums_equal(in_float64, by_hand(*args, torch.float64))
    solved = in_float32.solutions > 0
    assert not np.array_equal(in_float32.least[solved], in_float64.least[solved])  # the dtype is the IK's


def test_a_cancelled_call_leaves_the_rest_of_its_parts(monkeypatch):
    arm = HumanArm()
    base_T_object, object_T_palm = scene(arm, 20, 10, seed=2)
    monkeypatch.setattr(srs_ik, "PART", 50)
    out = TargetSums(*(np.full(200, np.nan) for _ in range(5)))
    cost = (arm.rest, arm.weights, SCALE)
    asked = []

    def cancelled() -> bool:
        asked.append(True)
        return len(asked) > 1  # the first part runs, the other three do not

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        finished = target_sums(arm, base_T_object, object_T_palm, 16, cost, 10.0, torch.float32, range(200), out,
                               cancelled)  # fmt: skip
    finally:
        torch.set_num_threads(threads)
    assert not finished and len(asked) == 4
    assert not np.isnan(out.solutions[:50]).any() and np.isnan(out.solutions[50:]).all()
