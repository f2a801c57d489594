"""SE(3) helpers on batched 4x4 homogeneous tensors, and the checks that guard every pose entering the core."""

from __future__ import annotations

import torch

from kinematics.transform_checks import transform_errors


class PoseError(ValueError):
    """A pose or configuration tensor that the kinematics cannot accept (shape, NaN, not a rigid transform)."""


def rot_x(angle: torch.Tensor) -> torch.Tensor:
    """Rotation about x by `angle` [...] -> [..., 3, 3]."""
    c, s, one, zero = angle.cos(), angle.sin(), torch.ones_like(angle), torch.zeros_like(angle)
    return torch.stack((one, zero, zero, zero, c, -s, zero, s, c), -1).unflatten(-1, (3, 3))


def rot_y(angle: torch.Tensor) -> torch.Tensor:
    """Rotation about y by `angle` [...] -> [..., 3, 3]."""
    c, s, one, zero = angle.cos(), angle.sin(), torch.ones_like(angle), torch.zeros_like(angle)
    return torch.stack((c, zero, s, zero, one, zero, -s, zero, c), -1).unflatten(-1, (3, 3))


def rot_z(angle: torch.Tensor) -> torch.Tensor:
    """Rotation about z by `angle` [...] -> [..., 3, 3]."""
    c, s, one, zero = angle.cos(), angle.sin(), torch.ones_like(angle), torch.zeros_like(angle)
    return torch.stack((c, -s, zero, s, c, zero, zero, zero, one), -1).unflatten(-1, (3, 3))


def make_transform(rotation: torch.Tensor, translation: torch.Tensor) -> torch.Tensor:
    """[..., 3, 3] and [..., 3] -> [..., 4, 4]."""
    batch = torch.broadcast_shapes(rotation.shape[:-2], translation.shape[:-1])
    out = torch.zeros((*batch, 4, 4), dtype=rotation.dtype, device=rotation.device)
    out[..., :3, :3] = rotation
    out[..., :3, 3] = translation
    out[..., 3, 3] = 1.0
    return out


def compose(a_T_b: torch.Tensor, b_T_c: torch.Tensor) -> torch.Tensor:
    """`a_T_b @ b_T_c` [..., 4, 4] (broadcast), each entry summed over the inner index in order with one rounding
    per operation, as the compiled kernels compose transforms (`kinematics.srs_sums`): `@` may sum in another
    order or fuse, by batch size, so that the same product made here and there would differ by an ulp."""
    out = a_T_b[..., :, 0:1] * b_T_c[..., 0:1, :]
    for inner in range(1, 4):
        out = out + a_T_b[..., :, inner : inner + 1] * b_T_c[..., inner : inner + 1, :]
    return out


def invert(a_T_b: torch.Tensor) -> torch.Tensor:
    """Inverse of rigid transforms [..., 4, 4]: returns b_T_a."""
    rotation = a_T_b[..., :3, :3].transpose(-1, -2)
    return make_transform(rotation, -(rotation @ a_T_b[..., :3, 3:]).squeeze(-1))


def rotation_angle(a_R_b: torch.Tensor) -> torch.Tensor:
    """Angle of rotations [..., 3, 3] in [0, pi], robust near 0 and pi (atan2 of sine and cosine parts)."""
    cos = (a_R_b.diagonal(dim1=-2, dim2=-1).sum(-1) - 1.0) / 2.0
    axis = torch.stack(
        (
            a_R_b[..., 2, 1] - a_R_b[..., 1, 2],
            a_R_b[..., 0, 2] - a_R_b[..., 2, 0],
            a_R_b[..., 1, 0] - a_R_b[..., 0, 1],
        ),
        -1,
    )
    return torch.atan2(axis.norm(dim=-1) / 2.0, cos)


def pose_error(a_T_b: torch.Tensor, a_T_c: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Distance (metres) and rotation angle (radians) between two batches of poses."""
    distance = (a_T_b[..., :3, 3] - a_T_c[..., :3, 3]).norm(dim=-1)
    angle = rotation_angle(a_T_b[..., :3, :3].transpose(-1, -2) @ a_T_c[..., :3, :3])
    return distance, angle


def check_transforms(T: torch.Tensor, name: str, tolerance: float = 1e-4) -> torch.Tensor:
    """Raise PoseError naming `name` unless T is a finite batch [..., 4, 4] of rigid transforms; return T.

    `tolerance` bounds |R^T R - I| and |bottom row - (0, 0, 0, 1)| elementwise: a rotation that is off by more
    is reported, never re-orthonormalised.
    """
    if not isinstance(T, torch.Tensor):
        raise PoseError(f"{name}: expected a torch.Tensor of shape [..., 4, 4], got {type(T).__name__}")
    if T.ndim < 2 or T.shape[-2:] != (4, 4):
        raise PoseError(f"{name}: expected shape [..., 4, 4], got {list(T.shape)}")
    if not T.is_floating_point():
        raise PoseError(f"{name}: expected a floating-point tensor, got {T.dtype}")
    flat = T.detach().cpu().reshape(-1, 4, 4)
    a = (flat if flat.dtype in (torch.float32, torch.float64) else flat.double()).contiguous().numpy()
    nonfinite, bottom, skewed, excess, reflection = transform_errors(a, tolerance)
    if nonfinite >= 0:
        raise PoseError(f"{name}: NaN or infinite entries in pose {nonfinite} (flattened batch index)")
    if bottom >= 0:
        raise PoseError(f"{name}: bottom row is not (0, 0, 0, 1) in pose {bottom}")
    if skewed >= 0:
        raise PoseError(f"{name}: rotation is not orthonormal in pose {skewed} (|R^T R - I| = {excess:.3g})")
    if reflection >= 0:
        raise PoseError(f"{name}: rotation is a reflection (det < 0) in pose {reflection}")
    return T


def check_configurations(q: torch.Tensor, dof: int, name: str = "q") -> torch.Tensor:
    """Raise PoseError naming `name` unless q is a finite floating tensor [..., dof]; return q."""
    if not isinstance(q, torch.Tensor):
        raise PoseError(f"{name}: expected a torch.Tensor of shape [..., {dof}], got {type(q).__name__}")
    if q.ndim < 1 or q.shape[-1] != dof:
        raise PoseError(f"{name}: expected shape [..., {dof}], got {list(q.shape)}")
    if not q.is_floating_point():
        raise PoseError(f"{name}: expected a floating-point tensor, got {q.dtype}")
    bad = ~torch.isfinite(q.reshape(-1, dof)).all(-1)
    if bad.any():
        raise PoseError(f"{name}: NaN or infinite joint values in configuration {_first(bad)}")
    return q


def _first(mask: torch.Tensor) -> int:
    return int(mask.nonzero()[0, 0])
