"""Task Space Regions with the semantics of the PR2/HERB TSR library (Berenson, Srinivasa and Kuffner 2011).

A pose in the region is `T0_w @ Tw(x, y, z, roll, pitch, yaw) @ Tw_e` with the rotation of Tw equal to
`Rz(yaw) @ Ry(pitch) @ Rx(roll)` and each coordinate within its row of `Bw` (6 x 2: min, max). Dicts written
for that library (`T0_w`, `Tw_e`, `Bw`, optionally `manipindex`, `bodyandlink`) load unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import torch

from kinematics.se3 import check_transforms, invert, make_transform, rot_x, rot_y, rot_z, rotation_angle

TWO_PI = 2.0 * math.pi
COORDINATES = ("x", "y", "z", "roll", "pitch", "yaw")
LIBRARY_FIELDS = {"T0_w", "Tw_e", "Bw", "manipindex", "bodyandlink", "name"}


def rpy_to_rotation(rpy: torch.Tensor) -> torch.Tensor:
    """[..., 3] (roll, pitch, yaw) -> Rz(yaw) @ Ry(pitch) @ Rx(roll) [..., 3, 3]."""
    return rot_z(rpy[..., 2]) @ rot_y(rpy[..., 1]) @ rot_x(rpy[..., 0])


def xyzrpy_to_transform(xyzrpy: torch.Tensor) -> torch.Tensor:
    """[..., 6] -> [..., 4, 4]."""
    return make_transform(rpy_to_rotation(xyzrpy[..., 3:]), xyzrpy[..., :3])


def _rpy_candidates(R: torch.Tensor, bounds: torch.Tensor) -> torch.Tensor:
    """Every (roll, pitch, yaw) [..., 4, 3] worth testing against rotation bounds [3, 2] for rotations [..., 3, 3].

    Away from pitch = +-90 degrees there are two triples (the first two, repeated); at it only roll -/+ yaw is
    determined, and the four candidates put yaw at a bound or roll at a bound, as the TSR library does.
    """
    r20 = R[..., 2, 0].clamp(-1.0, 1.0)
    pitch = -torch.asin(r20)
    cos_pitch = torch.sqrt((1.0 - r20.square()).clamp_min(0.0))
    regular = []
    for cos_sign in (1.0, -1.0):
        p = pitch if cos_sign > 0 else math.pi - pitch
        roll = torch.atan2(cos_sign * R[..., 2, 1], cos_sign * R[..., 2, 2])
        yaw = torch.atan2(cos_sign * R[..., 1, 0], cos_sign * R[..., 0, 0])
        regular.append(torch.stack((roll, p, yaw), -1))
    regular = regular + regular
    # Gimbal lock: pitch +90 gives R01 = sin(roll - yaw), R02 = cos(roll - yaw); -90 gives roll + yaw.
    up = r20 < 0
    combined = torch.where(up, torch.atan2(R[..., 0, 1], R[..., 0, 2]), torch.atan2(-R[..., 0, 1], -R[..., 0, 2]))
    lock_pitch = torch.where(up, math.pi / 2, -math.pi / 2).to(R.dtype)
    sign = torch.where(up, 1.0, -1.0).to(R.dtype)  # roll = combined + sign * yaw
    (roll_low, roll_high), (yaw_low, yaw_high) = bounds[0].tolist(), bounds[2].tolist()
    locked = []
    for yaw in (
        torch.full_like(combined, yaw_low),
        torch.full_like(combined, yaw_high),
        sign * (roll_low - combined),
        sign * (roll_high - combined),
    ):
        locked.append(torch.stack((combined + sign * yaw, lock_pitch, yaw), -1))
    is_locked = (cos_pitch < 1e-9).unsqueeze(-1)
    return torch.stack([torch.where(is_locked, lock, reg) for lock, reg in zip(locked, regular, strict=True)], -2)


def _wrap_above(angle: torch.Tensor, low: torch.Tensor, tolerance: float) -> torch.Tensor:
    """Shift angles by multiples of 2pi into [low - tolerance, low - tolerance + 2pi)."""
    start = low - tolerance
    return (angle - start).remainder(TWO_PI) + start


def grid_counts(bounds: Sequence[Sequence[float]], spacing: Sequence[float]) -> list[int]:
    """Points per coordinate of `TSR.grid` over bounds [6][2] at the largest `spacing` [6] (plain arithmetic,
    so that a grid's size can be known before building it): 1 for a fixed coordinate, else enough points for
    the spacing, a full turn of rotation counting its endpoint once."""
    counts = []
    for i, ((low, high), step) in enumerate(zip(bounds, spacing, strict=True)):
        span = high - low
        full_turn = i >= 3 and span >= TWO_PI - 1e-9
        counts.append(1 if span == 0 else math.ceil(span / step - 1e-9) + (0 if full_turn else 1))
    return counts


class TSR:
    """A Task Space Region: `T0_w` (w in the reference frame), `Tw_e` (end effector in w), `Bw` [6, 2]."""

    def __init__(self, T0_w: Any, Tw_e: Any, Bw: Any, name: str = ""):
        self.T0_w = _as_transform(T0_w, "T0_w")
        self.Tw_e = _as_transform(Tw_e, "Tw_e")
        self.Bw = _as_bounds(Bw)
        self.name = name

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TSR:
        """A TSR from the dict form of the TSR library (unknown fields are refused, not ignored)."""
        if not isinstance(data, dict):
            raise ValueError(f"TSR: expected a dict with T0_w, Tw_e and Bw, got {type(data).__name__}")
        unknown = sorted(set(data) - LIBRARY_FIELDS)
        if unknown:
            raise ValueError(f"TSR: unknown field(s) {unknown}; expected {sorted(LIBRARY_FIELDS)}")
        missing = [key for key in ("T0_w", "Tw_e", "Bw") if key not in data]
        if missing:
            raise ValueError(f"TSR: missing field(s) {missing}")
        return cls(data["T0_w"], data["Tw_e"], data["Bw"], name=str(data.get("name", "")))

    def to_dict(self) -> dict[str, Any]:
        """The dict form of the TSR library, plus this TSR's name."""
        out: dict[str, Any] = {"T0_w": self.T0_w.tolist(), "Tw_e": self.Tw_e.tolist(), "Bw": self.Bw.tolist()}
        if self.name:
            out["name"] = self.name
        return out

    def to_transform(self, xyzrpy: torch.Tensor) -> torch.Tensor:
        """Poses [..., 4, 4] in the reference frame of Bw coordinates [..., 6] (not checked against Bw)."""
        dtype = xyzrpy.dtype
        return self.T0_w.to(dtype) @ xyzrpy_to_transform(xyzrpy) @ self.Tw_e.to(dtype)

    def grid(self, steps: int | Sequence[int] | None = None, resolution: Sequence[float] | None = None) -> torch.Tensor:
        """A deterministic grid of Bw coordinates [K, 6] (float64), the product of one axis per coordinate.

        Give `steps` (points per coordinate, one number or six) or `resolution` (the largest spacing, metres for
        x y z, radians for roll pitch yaw: two numbers or six). A fixed coordinate has one point; a rotation
        range of a full turn leaves out its endpoint, which is its start.
        """
        if (steps is None) == (resolution is None):
            raise ValueError("grid: give exactly one of steps or resolution")
        low, high = self.Bw[:, 0], self.Bw[:, 1]
        span = high - low
        full_turn = torch.zeros(6, dtype=torch.bool)
        full_turn[3:] = span[3:] >= TWO_PI - 1e-9
        if steps is not None:
            counts = _six(steps, "steps", integer=True)
        else:
            counts = grid_counts(self.Bw.tolist(), _six(resolution, "resolution", integer=False))
        axes = []
        for i, count in enumerate(counts):
            if span[i] == 0:
                axes.append(low[i : i + 1])
            elif full_turn[i]:
                axes.append(low[i] + span[i] * torch.arange(count, dtype=torch.float64) / count)
            elif count == 1:
                axes.append(((low[i] + high[i]) / 2).reshape(1))
            else:
                axes.append(torch.linspace(low[i].item(), high[i].item(), count, dtype=torch.float64))
        return torch.cartesian_prod(*axes).reshape(-1, 6)

    def sample(self, count: int, seed: int) -> torch.Tensor:
        """`count` Bw coordinates [count, 6] drawn uniformly per coordinate, reproducibly from `seed`."""
        generator = torch.Generator().manual_seed(seed)
        unit = torch.rand(count, 6, generator=generator, dtype=torch.float64)
        return self.Bw[:, 0] + unit * (self.Bw[:, 1] - self.Bw[:, 0])

    def to_xyzrpy(self, pose: torch.Tensor) -> torch.Tensor:
        """Bw coordinates [..., 6] of poses [..., 4, 4], taking the rpy that lies within (or nearest) the bounds."""
        return self._nearest(pose)[0]

    def contains(self, pose: torch.Tensor, tolerance: float = 1e-6) -> torch.Tensor:
        """Whether poses [..., 4, 4] in the reference frame lie in the region (up to `tolerance`)."""
        return self._nearest(pose, tolerance)[1] <= tolerance

    def distance(self, pose: torch.Tensor, metres_per_radian: float = 1.0) -> torch.Tensor:
        """Distance [...] from poses [..., 4, 4] to the region: `sqrt(dp^2 + (metres_per_radian * angle)^2)`
        to the region's pose at the poses' Bw coordinates clamped into the bounds (0 inside; exact when only
        the position is outside, an upper bound otherwise)."""
        xyzrpy, _ = self._nearest(pose)
        low, high = self.Bw[:, 0].to(pose.dtype), self.Bw[:, 1].to(pose.dtype)
        nearest = self.to_transform(torch.maximum(torch.minimum(xyzrpy, high), low))
        translation = (nearest[..., :3, 3] - pose[..., :3, 3]).norm(dim=-1)
        angle = rotation_angle(nearest[..., :3, :3].transpose(-1, -2) @ pose[..., :3, :3])
        return torch.sqrt(translation.square() + (metres_per_radian * angle).square())

    def _nearest(self, pose: torch.Tensor, tolerance: float = 1e-6) -> tuple[torch.Tensor, torch.Tensor]:
        """The Bw coordinates of poses, and how far (largest coordinate excess) they are outside the bounds."""
        check_transforms(pose, "pose")
        dtype = pose.dtype
        Tw = invert(self.T0_w.to(dtype)) @ pose @ invert(self.Tw_e.to(dtype))
        low, high = self.Bw[:, 0].to(dtype), self.Bw[:, 1].to(dtype)
        candidates = _rpy_candidates(Tw[..., :3, :3], self.Bw[3:])  # [..., 4, 3]
        wrapped = _wrap_above(candidates, low[3:], tolerance)
        xyz = Tw[..., :3, 3].unsqueeze(-2).expand(*candidates.shape[:-1], 3)
        coordinates = torch.cat((xyz, wrapped), -1)  # [..., 4, 6]
        below = (low - coordinates).clamp_min(0.0)
        above = (coordinates - high).clamp_min(0.0)
        # A wrapped angle above its range may be nearer the range's low end one turn down.
        above_rot = torch.minimum(above[..., 3:], (low[3:] + TWO_PI - coordinates[..., 3:]).clamp_min(0.0))
        excess = torch.cat((torch.maximum(below[..., :3], above[..., :3]), above_rot), -1).amax(-1)
        best = excess.argmin(-1, keepdim=True)
        chosen = coordinates.gather(-2, best.unsqueeze(-1).expand(*best.shape, 6)).squeeze(-2)
        return chosen, excess.gather(-1, best).squeeze(-1)


def _six(values: int | float | Sequence[int] | Sequence[float] | None, name: str, integer: bool) -> list:
    if isinstance(values, int | float):
        values = [values] * 6
    assert values is not None
    if integer:
        if len(values) != 6 or any(not isinstance(v, int) or v < 1 for v in values):
            raise ValueError(f"grid {name}: expected one positive integer or six, got {values!r}")
        return list(values)
    if len(values) == 2:
        values = [values[0]] * 3 + [values[1]] * 3
    if len(values) != 6 or any(not (isinstance(v, int | float) and math.isfinite(v) and v > 0) for v in values):
        raise ValueError(f"grid {name}: expected two positive numbers (metres, radians) or six, got {values!r}")
    return [float(v) for v in values]


def _as_transform(value: Any, name: str) -> torch.Tensor:
    try:
        T = torch.as_tensor(value, dtype=torch.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name}: expected a 4x4 matrix of numbers ({error})") from error
    check_transforms(T, name, tolerance=1e-6)
    if T.shape != (4, 4):
        raise ValueError(f"{name}: expected one 4x4 matrix, got shape {list(T.shape)}")
    return T


def _as_bounds(value: Any) -> torch.Tensor:
    try:
        Bw = torch.as_tensor(value, dtype=torch.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"Bw: expected a 6x2 matrix of numbers ({error})") from error
    if Bw.shape != (6, 2):
        raise ValueError(f"Bw: expected shape [6, 2] (rows x, y, z, roll, pitch, yaw; min, max), got {list(Bw.shape)}")
    for i, name in enumerate(COORDINATES):
        low, high = Bw[i].tolist()
        if not (math.isfinite(low) and math.isfinite(high)):
            raise ValueError(f"Bw: row {i} ({name}) is not finite: {[low, high]}")
        if low > high:
            raise ValueError(f"Bw: row {i} ({name}) has min {low} above max {high}")
        if i >= 3 and high - low > TWO_PI + 1e-9:
            raise ValueError(f"Bw: row {i} ({name}) spans more than a full turn: {[low, high]}")
    return Bw
