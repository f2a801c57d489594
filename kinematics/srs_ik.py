"""Closed-form inverse kinematics of a spherical-revolute-spherical (SRS) arm, parametrised by the swivel angle.

The arm: three shoulder joints whose rotation is `Ry(s1 q1) Rx(s2 q2) Rz(s3 q3)` (Euler Y-X-Z), an elbow about
-y at `(0, 0, -upper)`, and three wrist joints `Rz(s5 q5) Rx(s6 q6) Ry(s7 q7)` (Euler Z-X-Y) at `(0, 0, -fore)`
below the elbow, all in frames that coincide with the base at zero (the arm hangs along -z). Following Shimizu et
al. (T-RO 2008), the elbow angle follows from the shoulder-wrist distance and, for a swivel angle psi of the
elbow about the shoulder-wrist line, the shoulder and wrist rotations are affine in (sin psi, cos psi):
`R03(psi) = A sin psi + B cos psi + C`. Each joint reaches one of its limits only where a sinusoid in psi
vanishes, so the roots of those sinusoids cut the swivel circle into arcs on which feasibility is constant; the
solver evaluates the sinusoids at one point, follows their signs from arc to arc (each root changes one) and looks
each arc's feasibility up by that sign pattern, then spreads the requested samples over the feasible arcs, giving
every feasible interval at least one sample while there are fewer intervals than samples. The per-target work is
the compiled kernel of `kinematics.srs_kernel`; this module holds the geometry, the kernel's parameters and the
batching.
"""

from __future__ import annotations

import concurrent.futures
import functools
import math
import os
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import torch

from kinematics.se3 import PoseError, rot_x, rot_y, rot_z
from kinematics.solution import IKSolution
from kinematics.srs_kernel import (
    ARGUMENTS,
    NO_BEND_TEST,
    Parameters,
    cut_range,
    group_tables,
    joints_range,
    pair_table,
    sinusoids_range,
)

TWO_PI = 2.0 * math.pi
PART = 2048  # targets per kernel call: the unit of work that the threads share
T = TypeVar("T")


@dataclass(frozen=True)
class SRSGeometry:
    """Lengths, joint-axis signs and joint limits [7, 2] (radians) of an SRS arm, as described above.

    `signs[3]` is 1: the elbow always flexes about -y.
    """

    upper: float
    fore: float
    signs: tuple[int, ...]
    limits: torch.Tensor

    @functools.cached_property
    def branch_pairs(self) -> int:
        """The shoulder and wrist Euler branch pairs that the limits allow."""
        shoulder = _possible_branches(self.euler_limits(SHOULDER))
        return len(shoulder) * len(_possible_branches(self.euler_limits(WRIST)))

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


# Sinusoids whose roots are where a joint angle meets a limit: (angle's sine-like entry, cosine-like entry),
# each an entry (row, col, sign) of the group's rotation; the middle Euler angle is an arcsine of its entry.
_SHOULDER_ENTRIES = (((0, 2, 1.0), (2, 2, 1.0)), ((1, 2, -1.0), None), ((1, 0, 1.0), (1, 1, 1.0)))
_WRIST_ENTRIES = (((0, 1, -1.0), (1, 1, 1.0)), ((2, 1, 1.0), None), ((2, 0, -1.0), (2, 2, 1.0)))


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


def solutions_per_target(geometry: SRSGeometry, swivel_samples: int) -> int:
    """N of `solve`: the swivel samples times the shoulder and wrist branch pairs that the limits allow."""
    return swivel_samples * geometry.branch_pairs


def _limit_rows(euler_limits: torch.Tensor, entries: tuple) -> list[tuple[float, ...]]:
    """The six limit sinusoids of a joint group as (y entry, x entry, y weight, x weight, offset) on the flat
    3 x 3 entries of its rotation: a limit `l` on `atan2(y, x)` gives `x sin l - y cos l`, one on `asin(y)`
    gives `y - sin l`."""
    rows: list[tuple[float, ...]] = []
    for joint, (sine_entry, cosine_entry) in enumerate(entries):
        i, j, sign = sine_entry
        for limit in euler_limits[joint].tolist():
            if cosine_entry is None:
                rows.append((3 * i + j, 3 * i + j, sign, 0.0, math.sin(limit)))
            else:
                k, col, sign_x = cosine_entry
                rows.append((3 * i + j, 3 * k + col, -sign * math.cos(limit), sign_x * math.sin(limit), 0.0))
    return rows


def group_limits(geometry: SRSGeometry) -> tuple[np.ndarray, ...]:
    """The limit sinusoids' rows [12, 5] and the branch slots [2, 2] of `Parameters`, and the inputs of the
    kernel's limit test per group (`kinematics.srs_kernel.group_tables`): whether each Euler range is wider
    than pi [2, 3], the sine of each middle angle's lower limit [2], and the sine intervals of the middle angle
    [2, 2, 5, 2] with their counts [2, 2] per group and branch."""
    rows, wide, middle_sine = [], [], []
    branches = -np.ones((2, 2), dtype=np.int64)
    intervals, counts = np.zeros((2, 2, 5, 2)), np.zeros((2, 2), dtype=np.int64)
    for group, (joints, entries) in enumerate(((SHOULDER, _SHOULDER_ENTRIES), (WRIST, _WRIST_ENTRIES))):
        limits = geometry.euler_limits(joints).double()
        rows += _limit_rows(limits, entries)
        wide.append([float(limits[angle, 1] - limits[angle, 0]) > math.pi for angle in range(3)])
        low, high = limits[1].tolist()
        middle_sine.append(math.sin(low))
        for slot, flip in enumerate(_possible_branches(limits)):
            branches[group, slot] = int(flip)
        for flip in (False, True):
            found = _middle_sine_intervals(low, high, flip)
            counts[group, int(flip)] = len(found)
            intervals[group, int(flip), : len(found)] = np.array(found).reshape(-1, 2)
    return np.array(rows), branches, np.array(wide), np.array(middle_sine), intervals, counts


def kernel_parameters(geometry: SRSGeometry, dtype: torch.dtype) -> Parameters:
    """The kernel's description of an arm, for targets of `dtype` (its tolerances scale with the dtype's eps)."""
    rows, branches, *limit_test = group_limits(geometry)
    tables = group_tables(rows, branches, *limit_test)
    # The hand-bend test needs both bend angles within a quarter turn, on the first wrist branch only.
    wrist_limits = geometry.euler_limits(WRIST).double()
    bend = wrist_limits[1:].abs().amax(-1)
    usable = bool((bend < math.pi / 2).all()) and _possible_branches(wrist_limits) == [False]
    return Parameters(
        lengths=np.array([geometry.upper, geometry.fore]),
        signs=np.array(geometry.signs, dtype=np.float64),
        limits=geometry.limits.double().numpy().copy(),
        rows=rows,
        branches=branches,
        tables=tables,
        pairs_at=pair_table(branches, tables),
        bend=math.cos(bend[0]) * math.cos(bend[1]) if usable else NO_BEND_TEST,
        eps=float(torch.finfo(dtype).eps),
    )


_POOL: list[tuple[int, concurrent.futures.ThreadPoolExecutor]] = []  # (threads, pool)
_POOL_LOCK = threading.Lock()


def _forget_pool() -> None:
    """In a forked child: the parent's pool has no threads here, and its lock may have been held at the fork."""
    global _POOL_LOCK
    _POOL_LOCK = threading.Lock()
    _POOL.clear()


os.register_at_fork(after_in_child=_forget_pool)


def parameters(geometry: SRSGeometry, dtype: torch.dtype) -> Parameters:
    """`kernel_parameters`, made once per arm and dtype (the last 64, as personalised arms come and go)."""
    limits = tuple(geometry.limits.flatten().tolist())
    return _parameters_of(geometry.upper, geometry.fore, geometry.signs, limits, dtype)


@functools.lru_cache(maxsize=64)
def _parameters_of(
    upper: float, fore: float, signs: tuple[int, ...], limits: tuple[float, ...], dtype: torch.dtype
) -> Parameters:
    geometry = SRSGeometry(upper, fore, signs, torch.tensor(limits, dtype=torch.float64).view(7, 2))
    return kernel_parameters(geometry, dtype)


def _pool(threads: int) -> concurrent.futures.ThreadPoolExecutor:
    """A process-wide pool of at least `threads` threads (the kernel releases the GIL); a forked child makes its
    own (`_forget_pool`)."""
    with _POOL_LOCK:
        if not _POOL or _POOL[0][0] < threads:
            _POOL[:] = [(threads, concurrent.futures.ThreadPoolExecutor(threads, thread_name_prefix="srs-ik"))]
        return _POOL[0][1]


def check_dtype(tensor: torch.Tensor, name: str) -> None:
    """PoseError naming `name` unless `tensor` is float32 or float64, the dtypes the kernel is compiled for."""
    if tensor.dtype not in (torch.float32, torch.float64):
        raise PoseError(f"{name}: expected float32 or float64, got {tensor.dtype}")


def _kernel_inputs(
    base_R_wrist: torch.Tensor, base_p_wrist: torch.Tensor, geometry: SRSGeometry
) -> tuple[Parameters, np.ndarray, np.ndarray]:
    """The kernel's parameters for the targets' dtype and the targets as contiguous arrays; PoseError for a
    dtype the kernel has no form for."""
    check_dtype(base_R_wrist, "targets")
    if base_p_wrist.dtype != base_R_wrist.dtype:
        raise PoseError(f"targets: rotations are {base_R_wrist.dtype} but centres {base_p_wrist.dtype}")
    rotations, centres = (t.detach().contiguous().numpy() for t in (base_R_wrist, base_p_wrist))
    return parameters(geometry, base_R_wrist.dtype), rotations, centres


def run_parts(B: int, run: Callable[[int, int], T], part: int | None = None) -> list[T]:
    """`run(start, stop)` for each part of `part` (`PART` by default) targets of a batch of B, on torch's intra-op
    thread count of threads (the kernels release the GIL), in order; the results do not depend on the split."""
    part = PART if part is None else part
    starts = range(0, max(B, 1), part)
    stops = [min(start + part, B) for start in starts]
    threads = min(torch.get_num_threads(), len(starts))
    if threads > 1:
        return list(_pool(threads).map(run, starts, stops))
    return [run(start, stop) for start, stop in zip(starts, stops, strict=True)]


def listed_part(M: int) -> int:
    """`run_parts`' part for M listed targets: at most `PART`, at least four parts a thread (a few thousand
    targets would otherwise make one or two uneven parts)."""
    return max(min(PART, -(-M // (4 * torch.get_num_threads()))), 1)


def compact_rows(size: int, N: int, dtype: np.dtype) -> tuple[np.ndarray, ...]:
    """`solve_part`'s out for `size` targets written in order (found, q, valid, swivel, step): rows are written
    only for targets with a feasible arc, and np.empty's untouched pages cost no memory."""
    found, q, valid = np.empty(size, np.int64), np.empty((size, N, 7), dtype), np.empty((size, N), np.bool_)
    return found, q, valid, np.empty((size, N), dtype), np.empty((size, N), dtype)


def solve_part(
    rotations: np.ndarray,
    centres: np.ndarray,
    start: int,
    stop: int,
    samples: int,
    parameters: Parameters,
    dense: bool,
    out: tuple[np.ndarray, ...],
) -> int:
    """Solve targets `start:stop` of wrist frames (rotations [B, 3, 3], centres [B, 3]) into out = (found, q,
    valid, swivel, step) as the passes of `kinematics.srs_kernel` write them, and return how many have a feasible
    arc: `sinusoids_range`, the atan2 of the limit sinusoids' roots in one NumPy call (vectorised, several
    times faster than the kernel's own scalar atan2), `cut_range`, the atan2 of the Euler angles of every solution
    on a branch pair with a feasible arc in another, and `joints_range`."""
    found, q, valid, swivel, step = out
    size, N = stop - start, valid.shape[1]
    source, elbow = np.empty(size, np.int64), np.empty(size)
    coefficients, sinusoids = np.empty((size, 2, 3, 3, 3)), np.empty((size, 12, 3))
    has_roots, roots_y, roots_x = np.empty((size, 12), np.bool_), np.empty((size, 24)), np.empty((size, 24))
    reached = sinusoids_range(rotations, centres, start, stop, parameters.lengths, parameters.limits, parameters.rows,
                              parameters.bend, parameters.eps, source, coefficients, sinusoids, has_roots, roots_y,
                              roots_x, elbow)  # fmt: skip
    roots = np.arctan2(roots_y[:reached], roots_x[:reached], out=roots_y[:reached])
    pairs = N // samples
    y, x = np.empty((reached * pairs, ARGUMENTS, samples)), np.empty((reached * pairs, ARGUMENTS, samples))
    code, block_of = np.empty((reached, N), dtype=np.int8), np.empty((reached, pairs), dtype=np.int64)
    count, blocks = cut_range(roots, has_roots, sinusoids, coefficients, source, reached, samples,
                              parameters.branches, parameters.tables, parameters.pairs_at, dense, found, swivel, step,
                              y, x, block_of, code, elbow)  # fmt: skip
    angles = np.arctan2(y[:blocks], x[:blocks], out=y[:blocks])
    joints_range(angles, code, block_of, elbow, found, count, dense, samples, parameters.signs, parameters.limits,
                 parameters.branches, parameters.eps, q, valid)  # fmt: skip
    return count


def solve(
    base_R_wrist: torch.Tensor, base_p_wrist: torch.Tensor, geometry: SRSGeometry, swivel_samples: int
) -> tuple[torch.Tensor, IKSolution]:
    """Solutions for wrist frames (rotation [B, 3, 3], centre [B, 3]) in the shoulder frame, of the targets that
    have a feasible swivel arc only (every other target has none): their indices [M] into the batch, in order,
    and q [M, N, 7], valid [M, N], each solution's swivel angle and the spacing of the swivel samples on its
    branch pair (N = `solutions_per_target`). A branch pair without a feasible arc has no valid solution and
    zero configurations."""
    parameters, rotations, centres = _kernel_inputs(base_R_wrist, base_p_wrist, geometry)
    B, N, dtype = rotations.shape[0], solutions_per_target(geometry, swivel_samples), rotations.dtype

    def run(start: int, stop: int) -> tuple[np.ndarray, ...]:
        out = compact_rows(stop - start, N, dtype)
        count = solve_part(rotations, centres, start, stop, swivel_samples, parameters, False, out)
        return tuple(array[:count] for array in out)

    parts = run_parts(B, run)
    found, q, valid, swivel, step = (torch.from_numpy(np.concatenate(arrays)) for arrays in zip(*parts, strict=True))
    return found, IKSolution(q=q, valid=valid, swivel=swivel, swivel_step=step)


def solve_dense(
    base_R_wrist: torch.Tensor, base_p_wrist: torch.Tensor, geometry: SRSGeometry, swivel_samples: int
) -> IKSolution:
    """`solve` for every target: q [B, N, 7], valid, swivel and swivel_step [B, N], zero for the targets without
    a solution. The kernel writes each target's row in place (no compact copy to scatter)."""
    parameters, rotations, centres = _kernel_inputs(base_R_wrist, base_p_wrist, geometry)
    B, N, dtype = rotations.shape[0], solutions_per_target(geometry, swivel_samples), rotations.dtype
    # Zeroed (lazily, by the OS) for the rows the kernel leaves: the targets without a solution.
    q, valid = np.zeros((B, N, 7), dtype=dtype), np.zeros((B, N), dtype=np.bool_)
    swivel, step = np.zeros((B, N), dtype=dtype), np.zeros((B, N), dtype=dtype)

    def run(start: int, stop: int) -> None:
        found = np.empty(stop - start, dtype=np.int64)
        solve_part(rotations, centres, start, stop, swivel_samples, parameters, True, (found, q, valid, swivel, step))

    run_parts(B, run)
    return IKSolution(*(torch.from_numpy(array) for array in (q, valid, swivel, step)))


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
