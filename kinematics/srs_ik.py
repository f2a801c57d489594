"""Closed-form inverse kinematics of a spherical-revolute-spherical (SRS) arm, parametrised by the swivel angle.

The arm: three shoulder joints whose rotation is `Ry(s1 q1) Rx(s2 q2) Rz(s3 q3)` (Euler Y-X-Z), an elbow about
-y at `(0, 0, -upper)`, and three wrist joints `Rz(s5 q5) Rx(s6 q6) Ry(s7 q7)` (Euler Z-X-Y) at `(0, 0, -fore)`
below the elbow, all in frames that coincide with the base at zero (the arm hangs along -z). Following Shimizu et
al. (T-RO 2008), the elbow angle follows from the shoulder-wrist distance and, for a swivel angle psi of the
elbow about the shoulder-wrist line, the shoulder and wrist rotations are affine in (sin psi, cos psi):
`R03(psi) = A sin psi + B cos psi + C`. Each joint reaches one of its limits only where a sinusoid in psi
vanishes, so the roots of those sinusoids cut the swivel circle into arcs on which feasibility is constant; the
solver tests one point per arc and spreads the requested samples over the feasible arcs, giving every feasible
interval at least one sample while there are fewer intervals than samples. Everything is batched.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from kinematics.se3 import rot_x, rot_y, rot_z, skew
from kinematics.solution import IKSolution

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class SRSGeometry:
    """Lengths, joint-axis signs and joint limits [7, 2] (radians) of an SRS arm, as described above.

    `signs[3]` is 1: the elbow always flexes about -y.
    """

    upper: float
    fore: float
    signs: tuple[int, ...]
    limits: torch.Tensor

    def euler_limits(self, joints: slice) -> torch.Tensor:
        """Limits [3, 2] of the Euler angles `sign * q` of one joint group."""
        limits = self.limits[joints]
        signs = torch.tensor(self.signs[joints], dtype=limits.dtype).unsqueeze(-1)
        scaled = limits * signs
        return torch.stack((scaled.amin(-1), scaled.amax(-1)), -1)


SHOULDER = slice(0, 3)
WRIST = slice(4, 7)


@dataclass
class SwivelFrame:
    """Shoulder-wrist direction u, elbow-circle centre distance h and radius r, reference directions n, m."""

    u: torch.Tensor
    n: torch.Tensor
    m: torch.Tensor
    h: torch.Tensor
    r: torch.Tensor


def swivel_frame(wrist: torch.Tensor, geometry: SRSGeometry) -> SwivelFrame:
    """The swivel circle of the elbow for wrist positions [..., 3] in the shoulder frame.

    psi = 0 puts the elbow as low as it goes (n is world-down projected off the shoulder-wrist line; where that
    line is vertical, n is backwards), and psi grows about u, from n towards m = u x n.
    """
    d = wrist.norm(dim=-1, keepdim=True).clamp_min(torch.finfo(wrist.dtype).tiny)
    u = wrist / d
    down = wrist.new_tensor([0.0, 0.0, -1.0]).expand_as(u)
    back = wrist.new_tensor([-1.0, 0.0, 0.0]).expand_as(u)
    projected = down - (down * u).sum(-1, keepdim=True) * u
    fallback = back - (back * u).sum(-1, keepdim=True) * u
    use_fallback = projected.norm(dim=-1, keepdim=True) < 1e-6
    n = torch.where(use_fallback, fallback, projected)
    n = n / n.norm(dim=-1, keepdim=True)
    m = torch.linalg.cross(u, n)
    h = (geometry.upper**2 + d**2 - geometry.fore**2) / (2.0 * d)
    r = (geometry.upper**2 - h**2).clamp_min(0.0).sqrt()
    return SwivelFrame(u=u, n=n, m=m, h=h, r=r)


def elbow_angle(distance_sq: torch.Tensor, geometry: SRSGeometry) -> tuple[torch.Tensor, torch.Tensor]:
    """Elbow flexion in [0, pi] from the squared shoulder-wrist distance, in atan2 form (stable when straight),
    and whether the distance is reachable at all."""
    lu, lf = geometry.upper, geometry.fore
    outer = (lu + lf) ** 2 - distance_sq
    inner = distance_sq - (lu - lf) ** 2
    slack = 1e3 * torch.finfo(distance_sq.dtype).eps * (lu + lf) ** 2
    reachable = (outer >= -slack) & (inner >= -slack)
    sine = (outer.clamp_min(0.0) * inner.clamp_min(0.0)).sqrt()
    return torch.atan2(sine, distance_sq - lu**2 - lf**2), reachable


Entries = Callable[[int, int], torch.Tensor]


def shoulder_euler(r: Entries) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Euler Y-X-Z angles (alpha, beta, gamma) of a rotation given by its entries `r(i, j)`, with cos(beta) >= 0.

    alpha -/+ gamma come from sums and differences of entries that stay well conditioned near the gimbal lock
    at beta = +-90 degrees; exactly there, the undetermined combination is set so that gamma = 0.
    """
    r01, r20, r00, r21, r12 = r(0, 1), r(2, 0), r(0, 0), r(2, 1), r(1, 2)
    difference = torch.atan2(r01 - r20, r00 + r21)  # (1 + sin beta) * (cos, sin)(alpha - gamma)
    total = torch.atan2(-(r01 + r20), r00 - r21)  # (1 - sin beta) * (cos, sin)(alpha + gamma)
    r10, r11 = r(1, 0), r(1, 1)
    locked = (r10.square() + r11.square()) < 1e-12  # cos(beta)^2 == 0: exactly at the lock
    total = torch.where(locked & (r12 < 0), difference, total)
    difference = torch.where(locked & (r12 >= 0), total, difference)
    alpha = (total + difference) / 2.0
    gamma = (total - difference) / 2.0
    cos_beta = r10 * gamma.sin() + r11 * gamma.cos()
    flip = cos_beta < 0
    return (
        torch.where(flip, alpha + math.pi, alpha),
        torch.atan2(-r12, cos_beta.abs()),
        torch.where(flip, gamma + math.pi, gamma),
    )


def wrist_euler(r: Entries) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Euler Z-X-Y angles (a, b, c) of a rotation given by its entries `r(i, j)`, with cos(b) >= 0."""
    r01, r11, r20, r22 = r(0, 1), r(1, 1), r(2, 0), r(2, 2)
    return torch.atan2(-r01, r11), torch.atan2(r(2, 1), torch.hypot(r01, r11)), torch.atan2(-r20, r22)


def other_branch(
    angles: tuple[torch.Tensor, torch.Tensor, torch.Tensor], flip: torch.Tensor | bool = True
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The second Euler triple of the same rotation, (e0 + pi, pi - e1, e2 + pi), where `flip`; valid for both
    sequences here (Ry(pi) Rx(pi - b) Rz(pi) = Rz(pi) Rx(pi - b) Ry(pi) = Rx(b))."""
    e0, e1, e2 = angles
    if isinstance(flip, bool):
        return (e0 + math.pi, math.pi - e1, e2 + math.pi) if flip else angles
    shift = flip.to(e0.dtype) * math.pi
    return e0 + shift, torch.addcmul(shift, 1.0 - shift * (2.0 / math.pi), e1), e2 + shift


# Sinusoids whose roots are where a joint angle meets a limit: (angle's sine-like entry, cosine-like entry),
# each an entry (row, col, sign) of the group's rotation; the middle Euler angle is an arcsine of its entry.
_SHOULDER_ENTRIES = (((0, 2, 1.0), (2, 2, 1.0)), ((1, 2, -1.0), None), ((1, 0, 1.0), (1, 1, 1.0)))
_WRIST_ENTRIES = (((0, 1, -1.0), (1, 1, 1.0)), ((2, 1, 1.0), None), ((2, 0, -1.0), (2, 2, 1.0)))


def _limit_sinusoids(coefficients: torch.Tensor, entries: tuple, euler_limits: torch.Tensor) -> torch.Tensor:
    """Coefficients [B, 6, 3] of `a sin psi + b cos psi + c` vanishing where an Euler angle meets a limit.

    `coefficients` [B, 3, 3, 3] holds (A, B, C) of the group's rotation; a limit `l` on `atan2(y, x)` gives
    `x sin l - y cos l`, one on `asin(y)` gives `y - sin l`. All six rows at once as `x wx + y wy - offset`
    (x weighted 0 for an arcsine), the same products and sums as row by row.
    """
    y_index, x_index, y_weight, x_weight, offset = [], [], [], [], []
    for joint, (sine_entry, cosine_entry) in enumerate(entries):
        i, j, sign = sine_entry
        for limit in euler_limits[joint].tolist():
            y_index.append(3 * i + j)
            if cosine_entry is None:
                x_index.append(3 * i + j)
                y_weight.append(sign)
                x_weight.append(0.0)
                offset.append(math.sin(limit))
            else:
                k, col, sign_x = cosine_entry
                x_index.append(3 * k + col)
                y_weight.append(-sign * math.cos(limit))
                x_weight.append(sign_x * math.sin(limit))
                offset.append(0.0)
    flat = coefficients.flatten(1, 2)  # [B, 9, 3]
    weights = coefficients.new_tensor([y_weight, x_weight]).unsqueeze(-1)  # [2, 6, 1]
    rows = flat[:, y_index] * weights[0] + flat[:, x_index] * weights[1]
    rows[..., 2] -= coefficients.new_tensor(offset)
    return rows


def _swivel_cuts(abc: torch.Tensor) -> torch.Tensor:
    """0 and the roots in [0, 2pi) [B, 1 + 2K] of `a sin psi + b cos psi + c` (abc [B, K, 3]), in no particular
    order; missing roots are reported as 0."""
    a, b, c = abc.unbind(-1)
    K = a.shape[-1]
    amplitude = torch.hypot(a, b)
    ratio = -c / amplitude.clamp_min(torch.finfo(abc.dtype).tiny)
    missing = ~((amplitude > 1e-12) & (ratio.abs() <= 1.0))
    base = torch.asin(ratio.clamp(-1.0, 1.0))
    phase = torch.atan2(b, a)
    cuts = abc.new_zeros(a.shape[0], 1 + 2 * K)
    torch.sub(base, phase, out=cuts[:, 1 : 1 + K])
    torch.sub(math.pi - base, phase, out=cuts[:, 1 + K :])
    roots = cuts[:, 1:]
    roots.remainder_(TWO_PI)
    roots.masked_fill_(missing.repeat(1, 2), 0.0)
    return cuts


def _rotation_coefficients(R_ref: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """(A, B, C) [..., 3, 3, 3] with Rot(u, psi) @ R_ref = A sin psi + B cos psi + C (Rodrigues)."""
    K = skew(u)
    KK = K @ K
    return torch.stack((K @ R_ref, -KK @ R_ref, R_ref + KK @ R_ref), -1)


def _entries(coefficients: torch.Tensor, sin: torch.Tensor, cos: torch.Tensor) -> Entries:
    """Entries of `A sin + B cos + C` at swivel sines and cosines [B, ...] from coefficients [B, 3, 3, 3]."""
    view = (coefficients.shape[0],) + (1,) * (sin.ndim - 1)

    def entry(i: int, j: int) -> torch.Tensor:
        a, b, c = (k.view(view) for k in coefficients[:, i, j].unbind(-1))
        return torch.addcmul(torch.addcmul(c, a, sin), b, cos)

    return entry


def _possible_branches(euler_limits: torch.Tensor) -> list[bool]:
    """Which Euler branches (False: cos(middle angle) >= 0, True: the other) the middle joint's limits allow."""
    low, high = euler_limits[1].tolist()
    return [flip for flip in (False, True) if _middle_sine_intervals(low, high, flip)]


def _middle_sine_intervals(low: float, high: float, flip: bool) -> list[tuple[float, float]]:
    """Intervals of sin(e) for which the middle Euler angle e of a branch lies in [low, high] (mod 2pi).

    On the first branch e = asin(s) in [-pi/2, pi/2]; on the other e = pi - asin(s) in [pi/2, 3pi/2].
    """
    branch_low, branch_high = (math.pi / 2, 3 * math.pi / 2) if flip else (-math.pi / 2, math.pi / 2)
    intervals = []
    for turns in (-2, -1, 0, 1, 2):
        a, b = max(low + turns * TWO_PI, branch_low), min(high + turns * TWO_PI, branch_high)
        if a <= b:
            intervals.append((math.sin(b), math.sin(a)) if flip else (math.sin(a), math.sin(b)))
    return intervals


def _group_feasible(values: torch.Tensor, euler_limits: torch.Tensor, flips: list[bool]) -> list[torch.Tensor]:
    """Whether a joint group's Euler angles on each branch of `flips` are within their limits, from the values
    [B, 6, P] of its limit sinusoids (rows: angle 0 low, high, angle 1 low, high, angle 2 low, high).

    For an angle e = atan2(y, x) the sinusoid of limit l is `x sin l - y cos l`, which is sigma |v| sin(l - e)
    with sigma = -1 on the flipped branch: e is past `low` where sigma g_low <= 0 and short of `high` where
    sigma g_high >= 0, both needed for a range up to pi wide, either for a wider one. The middle angle is
    tested on its sine, `g_low + sin(low)`. The branches share the comparisons (sigma g <= 0 is g >= 0 for
    sigma = -1).
    """
    signs: dict[tuple[int, bool], torch.Tensor] = {}

    def sign_test(row: int, nonpositive: bool) -> torch.Tensor:
        if (row, nonpositive) not in signs:
            signs[row, nonpositive] = values[:, row] <= 0 if nonpositive else values[:, row] >= 0
        return signs[row, nonpositive]

    low, high = euler_limits[1].tolist()
    sine = values[:, 2] + math.sin(low)
    results = []
    for flip in flips:
        feasible = None
        for angle in (0, 2):
            angle_low, angle_high = euler_limits[angle].tolist()
            past_low = sign_test(2 * angle, not flip)
            short_of_high = sign_test(2 * angle + 1, flip)
            wide = angle_high - angle_low > math.pi
            inside = (past_low | short_of_high) if wide else (past_low & short_of_high)
            feasible = inside if feasible is None else feasible & inside
        middle = None
        for a, b in _middle_sine_intervals(low, high, flip):
            inside = (sine >= a) & (sine <= b)
            middle = inside if middle is None else middle | inside
        assert feasible is not None and middle is not None
        results.append(feasible & middle)
    return results


def _joints(
    angles: tuple[torch.Tensor, ...], group: slice, geometry: SRSGeometry, tolerance: float
) -> tuple[list[torch.Tensor], torch.Tensor]:
    """Joint values of one group from its Euler angles, shifted by multiples of 2pi into [low, low + 2pi) and
    clamped into the limits, and whether all of them lie within the limits (up to `tolerance`)."""
    values, inside = [], None
    for angle, sign, (low, high) in zip(angles, geometry.signs[group], geometry.limits[group].tolist(), strict=True):
        wrapped = (sign * angle - (low - tolerance)).remainder(TWO_PI) + (low - tolerance)
        ok = wrapped <= high + tolerance
        inside = ok if inside is None else inside & ok
        values.append(wrapped.clamp(low, high))
    assert inside is not None
    return values, inside


def solutions_per_target(geometry: SRSGeometry, swivel_samples: int) -> int:
    """N of `solve`: the swivel samples times the shoulder and wrist branch pairs that the limits allow."""
    shoulder = _possible_branches(geometry.euler_limits(SHOULDER))
    wrist = _possible_branches(geometry.euler_limits(WRIST))
    return swivel_samples * len(shoulder) * len(wrist)


def within_reach(base_R_wrist: torch.Tensor, base_p_wrist: torch.Tensor, geometry: SRSGeometry) -> torch.Tensor:
    """Wrist frames (rotation [B, 3, 3], centre [B, 3]) that pass two necessary tests, cheap beside `solve`: the
    elbow can make the shoulder-wrist distance (within its limits), and the hand can bend as far from some
    forearm direction as the wrist's flexion and deviation limits allow. The rest have no solution.

    The second test: with R47 = Rz(a) Rx(b) Ry(c), the cosine of the angle between the forearm and the hand
    (the -z axes of frames 4 and 7) is cos(b) cos(c), at least cos(max |b|) cos(max |c|) within the limits. The
    forearm runs from the elbow, on its swivel circle (centre h u, radius r), to the wrist: over every swivel
    angle its direction's largest dot product with the hand's direction g is ((d - h) g.u + r |g x u|) / fore.
    """
    elbow, reachable = elbow_angle(base_p_wrist.square().sum(-1), geometry)
    low, high = geometry.limits[3].tolist()
    tolerance = 10.0 * math.pi * torch.finfo(base_p_wrist.dtype).eps
    ok = reachable & (elbow >= low - tolerance) & (elbow <= high + tolerance)
    bend = geometry.euler_limits(WRIST)[1:].abs().amax(-1)  # max |b|, max |c|
    if (bend >= math.pi / 2).any() or _possible_branches(geometry.euler_limits(WRIST)) != [False]:
        return ok  # the bound needs both angles within a quarter turn, on the first branch only
    d = base_p_wrist.norm(dim=-1).clamp_min(torch.finfo(base_p_wrist.dtype).tiny)
    h = (geometry.upper**2 + d.square() - geometry.fore**2) / (2.0 * d)
    r = (geometry.upper**2 - h.square()).clamp_min(0.0).sqrt()
    along = -(base_R_wrist[..., :, 2] * base_p_wrist).sum(-1) / d  # g.u
    closest = ((d - h) * along + r * (1.0 - along.square()).clamp_min(0.0).sqrt()) / geometry.fore
    slack = 1e3 * torch.finfo(base_p_wrist.dtype).eps
    return ok & (closest >= math.cos(bend[0]) * math.cos(bend[1]) - slack)


def solve(
    base_R_wrist: torch.Tensor, base_p_wrist: torch.Tensor, geometry: SRSGeometry, swivel_samples: int
) -> tuple[torch.Tensor, IKSolution]:
    """Solutions for wrist frames (rotation [B, 3, 3], centre [B, 3]) in the shoulder frame, of the targets that
    have a feasible swivel arc only (every other target has no solution): their indices [M] into the batch, and
    q [M, N, 7], valid [M, N], each solution's swivel angle and the spacing of the swivel samples on its branch.

    Sampling the arcs and computing the joint values cost more than finding the arcs, and most of a plan's
    targets have none (the joint limits), so those targets are dropped before."""
    dtype = base_R_wrist.dtype
    B, S = base_R_wrist.shape[0], swivel_samples
    shoulder_limits = geometry.euler_limits(SHOULDER).to(dtype)
    wrist_limits = geometry.euler_limits(WRIST).to(dtype)
    tolerance = 10.0 * math.pi * torch.finfo(dtype).eps
    elbow_low, elbow_high = geometry.limits[3].tolist()

    # Elbow from the shoulder-wrist distance, then the reference shoulder rotation (psi = 0).
    elbow, reachable = elbow_angle(base_p_wrist.square().sum(-1), geometry)
    elbow_ok = reachable & (elbow >= elbow_low - tolerance) & (elbow <= elbow_high + tolerance)
    # The circle in float64 (a few operations on [B, 3]): in float32 its radius loses most of its digits as the
    # arm straightens, and solutions there missed their targets by up to 0.3 mm.
    frame = swivel_frame(base_p_wrist.double(), geometry)
    lu = geometry.upper
    upper_dir = ((frame.h * frame.u + frame.r * frame.n) / lu).to(dtype)
    toward_wrist = ((frame.r * frame.u - frame.h * frame.n) / lu).to(dtype)
    base_F = torch.stack((upper_dir, toward_wrist, -frame.m.to(dtype)), -1)
    # In the upper-arm frame the same triad is (-z, +x, -y): upper arm down, wrist forward (elbow flexes about -y).
    arm_F = base_R_wrist.new_tensor([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
    shoulder_coefficients = _rotation_coefficients(base_F @ arm_F.T, frame.u.to(dtype))  # R03(psi)
    R34_T = rot_y(-elbow).transpose(-1, -2)
    # R47(psi) = R34^T R03(psi)^T R07, affine in the same basis.
    wrist_coefficients = torch.einsum("bij,bkjc,bkl->bilc", R34_T, shoulder_coefficients, base_R_wrist)

    # Cut the swivel circle where any joint meets a limit; test each arc at its midpoint, per joint group.
    sinusoids = torch.cat(
        (
            _limit_sinusoids(shoulder_coefficients, _SHOULDER_ENTRIES, shoulder_limits),
            _limit_sinusoids(wrist_coefficients, _WRIST_ENTRIES, wrist_limits),
        ),
        -2,
    )
    # NumPy sorts these short rows ~8x faster than torch.sort (the same values: a sort is exact).
    starts = torch.from_numpy(np.sort(_swivel_cuts(sinusoids).numpy(), axis=-1))
    ends = torch.cat((starts[:, 1:], torch.full((B, 1), TWO_PI, dtype=dtype)), -1)
    lengths = ends - starts
    middles = (starts + ends) / 2.0
    basis = torch.stack((middles.sin(), middles.cos(), torch.ones_like(middles)), -1)  # [B, M, 3]
    values = sinusoids @ basis.transpose(-1, -2)  # [B, 12, M]
    shoulder_branches = _possible_branches(shoulder_limits)
    wrist_branches = _possible_branches(wrist_limits)
    shoulder_ok = _group_feasible(values[:, :6], shoulder_limits, shoulder_branches)
    wrist_ok = _group_feasible(values[:, 6:], wrist_limits, wrist_branches)
    combos = [(i, j) for i in range(len(shoulder_branches)) for j in range(len(wrist_branches))]
    feasible = torch.stack([shoulder_ok[i] & wrist_ok[j] for i, j in combos], 1)  # [B, C, M]
    feasible &= elbow_ok[:, None, None] & (lengths > 0).unsqueeze(1)

    # Only targets with a feasible arc go on (all of them, without a copy, when every one has one).
    index = feasible.flatten(1).any(-1).nonzero().squeeze(-1)
    if index.shape[0] < B:
        feasible, starts, lengths, elbow = feasible[index], starts[index], lengths[index], elbow[index]
        shoulder_coefficients, wrist_coefficients = shoulder_coefficients[index], wrist_coefficients[index]

    # Spread S samples over the feasible length; each interval's first arc gets an extra share `bonus` equal
    # to the sample spacing, so that with fewer intervals than samples every interval receives a sample.
    arc = lengths.unsqueeze(1) * feasible
    is_start = feasible & ~feasible.roll(1, -1)
    intervals = is_start.sum(-1, keepdim=True)
    total = arc.sum(-1, keepdim=True)
    bonus = torch.where(intervals < S, total / (S - intervals).clamp_min(1), torch.zeros_like(total))
    share = arc + bonus * is_start
    cumulative = share.cumsum(-1)
    spacing = cumulative[..., -1:] / S
    targets = (torch.arange(S, dtype=dtype) + 0.5) * spacing  # [B, C, S]
    segment = torch.searchsorted(cumulative, targets, right=True).clamp_max(cumulative.shape[-1] - 1)
    before = (cumulative - share).gather(-1, segment)
    fraction = ((targets - before) / share.gather(-1, segment).clamp_min(torch.finfo(dtype).tiny)).clamp(0, 1)
    psi = starts.gather(-1, segment.flatten(1)).view_as(segment)
    psi = psi + fraction * lengths.gather(-1, segment.flatten(1)).view_as(segment)

    # Joint values only on the branches with a feasible arc (about half of them): a branch without one has no
    # valid solution, and its configurations are left at zero.
    live = total[..., 0] > 0  # [M, C]
    target, combo = live.nonzero().unbind(-1)
    live_psi = psi[target, combo]  # [L, S]
    sin, cos = live_psi.sin(), live_psi.cos()
    shoulder_flip = torch.tensor([shoulder_branches[i] for i, _ in combos])[combo, None]  # [L, 1]
    wrist_flip = torch.tensor([wrist_branches[j] for _, j in combos])[combo, None]
    shoulder_q, shoulder_in = _joints(
        other_branch(shoulder_euler(_entries(shoulder_coefficients[target], sin, cos)), shoulder_flip),
        SHOULDER,
        geometry,
        tolerance,
    )
    wrist_q, wrist_in = _joints(
        other_branch(wrist_euler(_entries(wrist_coefficients[target], sin, cos)), wrist_flip),
        WRIST,
        geometry,
        tolerance,
    )
    elbow_q = elbow.clamp(elbow_low, elbow_high)[target, None].expand_as(live_psi)
    q = psi.new_zeros(*psi.shape, 7)
    q[target, combo] = torch.stack((*shoulder_q, elbow_q, *wrist_q), -1)
    valid = torch.zeros_like(psi, dtype=torch.bool)
    valid[target, combo] = shoulder_in & wrist_in & feasible.gather(-1, segment)[target, combo]
    M, N = psi.shape[0], psi.shape[1] * S
    return index, IKSolution(
        q=q.reshape(M, N, 7),
        valid=valid.reshape(M, N),
        swivel=psi.reshape(M, N),
        swivel_step=spacing.expand_as(psi).reshape(M, N),
    )


def swivel_angle(q: torch.Tensor, geometry: SRSGeometry) -> torch.Tensor:
    """Swivel angle [...] in [0, 2pi) of configurations [..., 7], in the convention of `solve`."""
    euler = q * q.new_tensor(geometry.signs)
    R03 = rot_y(euler[..., 0]) @ rot_x(euler[..., 1]) @ rot_z(euler[..., 2])
    elbow = R03[..., :, 2] * -geometry.upper
    forearm = rot_y(-q[..., 3])[..., :, 2] * -geometry.fore
    wrist = elbow + (R03 @ forearm.unsqueeze(-1)).squeeze(-1)
    frame = swivel_frame(wrist, geometry)
    offset = elbow - frame.h * frame.u
    return torch.atan2((offset * frame.m).sum(-1), (offset * frame.n).sum(-1)).remainder(TWO_PI)
