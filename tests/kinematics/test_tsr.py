"""TSRs: the TSR library's semantics on hand-worked cases, grids, sampling, containment, dict form, bad input."""

import json
import math

import pytest
import torch
import yaml
from scipy.spatial.transform import Rotation

from kinematics.se3 import make_transform, rot_z
from kinematics.tsr import TSR


def transform(x: float, y: float, z: float, yaw: float = 0.0) -> torch.Tensor:
    return make_transform(rot_z(torch.tensor(yaw, dtype=torch.float64)), torch.tensor([x, y, z], dtype=torch.float64))


T0_W = transform(0.1, -0.2, 0.3, yaw=0.4)
TW_E = transform(0.0, 0.05, 0.02, yaw=-1.0)
BW = [[-0.02, 0.02], [0, 0], [0, 0.04], [0, 0], [-0.3, 0.3], [-math.pi, math.pi]]


def test_zero_bounds_give_exactly_T0_w_times_Tw_e():
    tsr = TSR(T0_W, TW_E, torch.zeros(6, 2))
    grid = tsr.grid(steps=5)
    assert grid.shape == (1, 6)
    assert torch.equal(tsr.to_transform(grid)[0], T0_W @ TW_E)


def test_rotation_is_rz_yaw_ry_pitch_rx_roll():
    roll, pitch, yaw = 0.3, -0.7, 1.9
    tsr = TSR(torch.eye(4), torch.eye(4), [[0, 0]] * 3 + [[roll, roll], [pitch, pitch], [yaw, yaw]])
    pose = tsr.to_transform(tsr.grid(steps=1))[0]
    expected = Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix()  # extrinsic x, y, z = Rz Ry Rx
    torch.testing.assert_close(pose[:3, :3], torch.tensor(expected), atol=1e-12, rtol=0)


def test_grid_samples_are_contained_and_spaced_as_asked():
    tsr = TSR(T0_W, TW_E, BW)
    grid = tsr.grid(resolution=(0.01, math.pi / 8))
    assert tsr.contains(tsr.to_transform(grid)).all()
    x_axis, yaw_axis = grid[:, 0].unique(), grid[:, 5].unique()
    assert x_axis.diff().max() <= 0.01 + 1e-12 and len(x_axis) == 5
    # A full turn of yaw leaves out its endpoint (the same rotation as its start).
    assert len(yaw_axis) == 16 and yaw_axis.diff().max() <= math.pi / 8 + 1e-12
    assert len(tsr.grid(steps=[3, 1, 2, 1, 4, 6])) == 3 * 2 * 4 * 6


def test_gimbal_lock_poses_are_contained():
    tsr = TSR(torch.eye(4), torch.eye(4), [[0, 0]] * 3 + [[-0.5, 0.5], [-math.pi / 2, math.pi / 2], [0.2, 1.0]])
    grid = tsr.grid(steps=[1, 1, 1, 3, 3, 3])  # includes pitch = +-90 degrees
    assert tsr.contains(tsr.to_transform(grid)).all()


def test_seeded_samples_are_reproducible_and_contained():
    tsr = TSR(T0_W, TW_E, BW)
    samples = tsr.sample(500, seed=3)
    assert torch.equal(samples, tsr.sample(500, seed=3)) and not torch.equal(samples, tsr.sample(500, seed=4))
    low, high = torch.tensor(BW, dtype=torch.float64).T
    assert ((samples >= low) & (samples <= high)).all()
    assert tsr.contains(tsr.to_transform(samples)).all()


def test_coordinates_round_trip_through_poses():
    tsr = TSR(T0_W, TW_E, BW)
    samples = tsr.sample(200, seed=5)
    recovered = tsr.to_xyzrpy(tsr.to_transform(samples))
    torch.testing.assert_close(tsr.to_transform(recovered), tsr.to_transform(samples), atol=1e-10, rtol=0)


def test_poses_outside_are_not_contained_and_their_distance_is_the_excess():
    tsr = TSR(T0_W, TW_E, BW)
    inside = tsr.to_transform(tsr.sample(50, seed=6))
    assert (tsr.distance(inside) < 1e-9).all()
    # Shift along w's y axis, whose bounds are [0, 0]: the distance is exactly the shift.
    shift = make_transform(torch.eye(3, dtype=torch.float64), torch.tensor([0.0, 0.07, 0.0], dtype=torch.float64))
    outside = T0_W @ shift @ torch.linalg.inv(T0_W) @ inside
    assert not tsr.contains(outside).any()
    torch.testing.assert_close(tsr.distance(outside), torch.full((50,), 0.07, dtype=torch.float64))
    # A rotation outside the pitch bounds is outside too.
    tilted = tsr.to_transform(torch.tensor([[0.0, 0, 0.02, 0, 0.6, 0]], dtype=torch.float64))
    assert not tsr.contains(tilted).any() and tsr.distance(tilted)[0] > 0.2


def test_dicts_of_the_tsr_library_round_trip_through_json_and_yaml():
    library_dict = {"T0_w": T0_W.tolist(), "Tw_e": TW_E.tolist(), "Bw": BW, "manipindex": 0, "bodyandlink": "NULL"}
    for text in (json.dumps(library_dict), yaml.safe_dump(library_dict)):
        tsr = TSR.from_dict(yaml.safe_load(text))
        assert torch.equal(tsr.T0_w, T0_W) and torch.equal(tsr.Tw_e, TW_E)
        assert torch.equal(tsr.Bw, torch.tensor(BW, dtype=torch.float64))
        again = TSR.from_dict(tsr.to_dict())
        assert torch.equal(again.Bw, tsr.Bw) and torch.equal(again.T0_w, tsr.T0_w)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"Bw": [[0.1, 0.0], *BW[1:]]}, r"row 0 \(x\) has min 0.1 above max 0.0"),
        ({"Bw": BW[:5]}, r"Bw: expected shape \[6, 2\]"),
        ({"Bw": [[0, float("nan")], *BW[1:]]}, "not finite"),
        ({"T0_w": (T0_W * 2).tolist()}, "T0_w"),
        ({"Tw_e": [[float("nan")] * 4] * 4}, "Tw_e: NaN"),
        ({"colour": "red"}, r"unknown field\(s\) \['colour'\]"),
    ],
)
def test_bad_tsrs_are_refused_with_the_field_named(change, message):
    data = {"T0_w": T0_W.tolist(), "Tw_e": TW_E.tolist(), "Bw": BW} | change
    with pytest.raises(ValueError, match=message):
        TSR.from_dict(data)


def test_grid_arguments_are_checked():
    tsr = TSR(T0_W, TW_E, BW)
    with pytest.raises(ValueError, match="exactly one"):
        tsr.grid()
    with pytest.raises(ValueError, match="steps"):
        tsr.grid(steps=[1, 2])
    with pytest.raises(ValueError, match="resolution"):
        tsr.grid(resolution=(0.0, 0.1))
