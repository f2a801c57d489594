"""The closed form of `kinematics.srs_ik`, compiled (Numba) and run one target at a time.

Per target it finds the swivel arcs on which every joint is within its limits, spreads the samples over them and
computes the joint values, all in float64 scalars (the inputs may be float32). As eager torch, the same steps
were some 250 operations over [targets, arcs] tensors, each a pass through memory; here they stay in registers.
Three passes, two of them around NumPy's vectorised atan2: `sinusoids_range` writes each target's limit
sinusoids and their roots' atan2 arguments, `cut_range` cuts the swivel circle at the roots, spreads the samples
and writes each solution's atan2 arguments, and `joints_range` makes the joints from their values
(`kinematics.srs_ik.solve_part`). All are free of the GIL, so threads split a batch (`kinematics.srs_ik.solve`).

Each pass does its per-target work in its own loop body and reaches the targets' arrays by index. An inlined
helper that takes arrays and loops over something costs two atomic reference-count operations per array per
call, which Numba's pruning does not remove: per target, such calls had taken a fifth of the IK's time
(`kinematics.compiled`). The helpers left take scalars, or have no loops.

The parameters of an arm (`Parameters`) are flat arrays made once per geometry by `kinematics.srs_ik`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from kinematics.compiled import kernel

TWO_PI = 2.0 * math.pi
ARCS = 25  # 0 and the two roots of each of the 12 limit sinusoids
TINY = np.finfo(np.float64).tiny
NO_BEND_TEST = -3.0  # `Parameters.bend` where the hand-bend test does not apply
ARGUMENTS = 7  # atan2 evaluations per solution: four for the shoulder's Euler angles, three for the wrist's
LOCK_TOTAL, LOCK_DIFFERENCE = 1, 2  # `swivel_arguments`: which Euler sum to keep at the gimbal lock
LIVE, FEASIBLE = 1, 2  # `cut_range`'s flags of a solution (its branch pair has a feasible arc; its own arc is
# feasible), beside 4 x its shoulder's lock in one code


class Parameters(NamedTuple):
    """An SRS arm for the kernel. `lengths` (upper, fore); `signs` [7]; `limits` [7, 2] of the joints;
    `rows` [12, 5]: each limit sinusoid as (y entry, x entry, y weight, x weight, offset) on the flat 3 x 3
    entries of its group's rotation (shoulder rows 0-5, wrist rows 6-11); `branches` [2, 2]: the Euler branches
    each group allows, in slots (0: cos(middle) >= 0, 1: the other; -1: an empty slot); `tables` [2, 2, 64]:
    whether a group's joints are within their limits on a slot's branch, for each sign pattern of its six limit
    sinusoids (`group_tables`); `pairs_at` [4096]: the feasible branch pairs of each sign pattern of all twelve
    (`pair_table`); `bend`: the hand-bend test's cosine bound (`NO_BEND_TEST` where it does not apply); `eps` of
    the targets' dtype (the tolerances scale with it)."""

    lengths: np.ndarray
    signs: np.ndarray
    limits: np.ndarray
    rows: np.ndarray
    branches: np.ndarray
    tables: np.ndarray
    pairs_at: np.ndarray
    bend: float
    eps: float


@kernel()
def remainder(x: float) -> float:
    """x mod 2pi in [0, 2pi)."""
    m = x - TWO_PI * math.floor(x / TWO_PI)
    return m if m < TWO_PI else 0.0


@kernel(inline=True)
def _root_remainder(angle: float) -> float:
    """`remainder` of an atan2 value (in [-pi, pi]): the same bits, by one addition."""
    m = angle + TWO_PI if angle < 0.0 else angle + 0.0
    return m if m < TWO_PI else 0.0


@kernel(inline=True)
def _terms(coefficients, t, group, i, j):
    """Entry (i, j) of target t's group rotation A sin psi + B cos psi + C as its three terms (A, B, C)."""
    return coefficients[t, group, i, j, 0], coefficients[t, group, i, j, 1], coefficients[t, group, i, j, 2]


@kernel(inline=True)
def swivel_arguments(coefficients, t, sines, cosines, N, y, x, block, code, row, first):
    """The atan2 arguments y and x [block] (7, N) of the Euler angles of target t's N solutions at their swivel
    angles' (sin, cos) (sines, cosines [N]): [0:4] the shoulder's Y-X-Z angles (`shoulder_angles`), [4:7] the
    wrist's Z-X-Y angles with cos(b) >= 0; and, in code [row, first:first + N], 4 x which of the shoulder's Euler
    sums to keep at its gimbal lock (`LOCK_TOTAL`, `LOCK_DIFFERENCE`; 0 elsewhere) added to its codes that are
    not 0. Each group's rotation is A sin psi + B cos psi + C (coefficients [t] (2, 3, 3, 3)). The loops run over
    the solutions with the coefficients in scalars, so that the compiler vectorises them."""
    a00, b00, c00 = _terms(coefficients, t, 0, 0, 0)
    a01, b01, c01 = _terms(coefficients, t, 0, 0, 1)
    a10, b10, c10 = _terms(coefficients, t, 0, 1, 0)
    a11, b11, c11 = _terms(coefficients, t, 0, 1, 1)
    a12, b12, c12 = _terms(coefficients, t, 0, 1, 2)
    a20, b20, c20 = _terms(coefficients, t, 0, 2, 0)
    a21, b21, c21 = _terms(coefficients, t, 0, 2, 1)
    for n in range(N):
        sin_psi, cos_psi = sines[n], cosines[n]
        r00 = a00 * sin_psi + b00 * cos_psi + c00
        r01 = a01 * sin_psi + b01 * cos_psi + c01
        r10 = a10 * sin_psi + b10 * cos_psi + c10
        r11 = a11 * sin_psi + b11 * cos_psi + c11
        r12 = a12 * sin_psi + b12 * cos_psi + c12
        r20 = a20 * sin_psi + b20 * cos_psi + c20
        r21 = a21 * sin_psi + b21 * cos_psi + c21
        y[block, 0, n], x[block, 0, n] = r01 - r20, r00 + r21  # (1 + sin beta) (cos, sin)(alpha - gamma)
        y[block, 1, n], x[block, 1, n] = -(r01 + r20), r00 - r21  # (1 - sin beta) (cos, sin)(alpha + gamma)
        y[block, 2, n], x[block, 2, n] = r10, r11  # cos(beta) (sin, cos)(gamma)
        y[block, 3, n], x[block, 3, n] = -r12, math.sqrt(r10 * r10 + r11 * r11)  # (sin, |cos|)(beta)
    a01, b01, c01 = _terms(coefficients, t, 1, 0, 1)
    a11, b11, c11 = _terms(coefficients, t, 1, 1, 1)
    a20, b20, c20 = _terms(coefficients, t, 1, 2, 0)
    a21, b21, c21 = _terms(coefficients, t, 1, 2, 1)
    a22, b22, c22 = _terms(coefficients, t, 1, 2, 2)
    for n in range(N):
        sin_psi, cos_psi = sines[n], cosines[n]
        r01 = a01 * sin_psi + b01 * cos_psi + c01
        r11 = a11 * sin_psi + b11 * cos_psi + c11
        y[block, 4, n], x[block, 4, n] = -r01, r11
        y[block, 5, n], x[block, 5, n] = a21 * sin_psi + b21 * cos_psi + c21, math.sqrt(r01 * r01 + r11 * r11)
        y[block, 6, n], x[block, 6, n] = -(a20 * sin_psi + b20 * cos_psi + c20), a22 * sin_psi + b22 * cos_psi + c22
    for n in range(N):  # exactly at the lock: cos(beta)^2 == 0
        if code[row, first + n] and y[block, 2, n] * y[block, 2, n] + x[block, 2, n] * x[block, 2, n] < 1e-12:
            code[row, first + n] += 4 * (LOCK_TOTAL if y[block, 3, n] > 0.0 else LOCK_DIFFERENCE)


@kernel(inline=True)
def shoulder_angles(a0, a1, a2, a3, lock):
    """Euler Y-X-Z angles with cos(beta) >= 0 from the atan2 values a0..a3 of `swivel_arguments` [0:4]: alpha -/+
    gamma from sums and differences of entries that stay well conditioned near the gimbal lock, where gamma is
    set to 0; alpha and gamma turned by pi where gamma is a half turn from the direction of (r10, r11)."""
    difference, total = a0, a1
    if lock == LOCK_TOTAL:
        total = difference
    elif lock == LOCK_DIFFERENCE:
        difference = total
    alpha = (total + difference) / 2.0
    gamma = (total - difference) / 2.0
    if remainder(gamma - a2 + math.pi / 2.0) > math.pi:  # cos(beta) < 0 on this triple
        return alpha + math.pi, a3, gamma + math.pi
    return alpha, a3, gamma


@kernel()
def other_branch(e0: float, e1: float, e2: float, flip: bool) -> tuple[float, float, float]:
    """The second Euler triple of the same rotation, (e0 + pi, pi - e1, e2 + pi), where `flip` (both sequences:
    Ry(pi) Rx(pi - b) Rz(pi) = Rz(pi) Rx(pi - b) Ry(pi) = Rx(b))."""
    if flip:
        return e0 + math.pi, math.pi - e1, e2 + math.pi
    return e0, e1, e2


@kernel()
def elbow_angle(distance_sq: float, upper: float, fore: float, eps: float) -> tuple[float, bool]:
    """Elbow flexion in [0, pi] from the squared shoulder-wrist distance (atan2 form, stable when straight), and
    whether the distance is reachable at all."""
    outer = (upper + fore) ** 2 - distance_sq
    inner = distance_sq - (upper - fore) ** 2
    slack = 1e3 * eps * (upper + fore) ** 2
    sine = math.sqrt(max(outer, 0.0) * max(inner, 0.0))
    return math.atan2(sine, distance_sq - upper**2 - fore**2), outer >= -slack and inner >= -slack


@kernel(inline=True)
def _elbow_circle(d: float, upper: float, fore: float) -> tuple[float, float]:
    """The elbow's circle for a shoulder-wrist distance d: its centre's distance h along the shoulder-wrist line
    and its radius r."""
    h = (upper**2 + d * d - fore**2) / (2.0 * d)
    return h, math.sqrt(max(upper**2 - h * h, 0.0))


@kernel(inline=True)
def reach_geometry(z0, z1, z2, p0, p1, p2, lengths, limits, bend, eps, slack):  # fmt: skip
    """Two necessary tests of a wrist frame (the hand's z axis z, its centre p), each tolerance widened by
    `slack` (squared metres, radians, cosine): the elbow can make the shoulder-wrist distance within its limits,
    and (where `bend` applies) the hand can bend as far from some forearm direction as the wrist's flexion and
    deviation allow: with R47 = Rz(a) Rx(b) Ry(c), the cosine between the forearm and the hand (their -z axes) is
    cos(b) cos(c) >= `bend`, and over every swivel angle the largest dot product of the forearm with the hand's
    direction g is ((d - h) g.u + r |g x u|) / fore. Targets that fail either without slack have no solution.
    Returns what they measure: (whether it passes, the elbow angle (not clamped), the shoulder-wrist distance d,
    the elbow circle's h and r, the closest approach of the forearm to the hand's direction over the swivel
    circle); the last four are 0 where the distance or elbow test fails."""
    upper, fore = lengths[0], lengths[1]
    distance_sq = p0 * p0 + p1 * p1 + p2 * p2
    reach_slack = 1e3 * eps * (upper + fore) ** 2 + slack
    if (upper + fore) ** 2 - distance_sq < -reach_slack or distance_sq - (upper - fore) ** 2 < -reach_slack:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0
    elbow = elbow_angle(distance_sq, upper, fore, eps)[0]
    tolerance = 10.0 * math.pi * eps + slack
    if not limits[3, 0] - tolerance <= elbow <= limits[3, 1] + tolerance:
        return False, elbow, 0.0, 0.0, 0.0, 0.0
    d = max(math.sqrt(distance_sq), TINY)
    h, r = _elbow_circle(d, upper, fore)
    along = -(z0 * p0 + z1 * p1 + z2 * p2) / d  # g.u, g = -z the hand's direction
    closest = ((d - h) * along + r * math.sqrt(max(1.0 - along * along, 0.0))) / fore
    passes = bend == NO_BEND_TEST or closest >= bend - 1e3 * eps - slack
    return passes, elbow, d, h, r, closest


@kernel(inline=True)
def _group_ok(values: np.ndarray, first: int, group: int, flip: int, wide, middle_sine, intervals, count):
    """Whether a group's Euler angles on one branch are within their limits at one arc, from the values of its
    six limit sinusoids (`values[first:first + 6]`: angle 0 low, high, angle 1 low, high, angle 2 low, high).

    For e = atan2(y, x) the sinusoid of limit l is `x sin l - y cos l` = sigma |v| sin(l - e) with sigma = -1 on
    the flipped branch: e is past `low` where sigma g_low <= 0 and short of `high` where sigma g_high >= 0, both
    needed for a range up to pi wide, either for a wider one. The middle angle is tested on its sine."""
    for angle in (0, 2):
        low_value, high_value = values[first + 2 * angle], values[first + 2 * angle + 1]
        past_low = low_value >= 0.0 if flip else low_value <= 0.0
        short_of_high = high_value <= 0.0 if flip else high_value >= 0.0
        inside = (past_low or short_of_high) if wide[group, angle] else (past_low and short_of_high)
        if not inside:
            return False
    sine = values[first + 2] + middle_sine[group]
    for k in range(count[group, flip]):  # noqa: SIM110 (a loop, not a generator, in compiled code)
        if intervals[group, flip, k, 0] <= sine <= intervals[group, flip, k, 1]:
            return True
    return False


@kernel()
def group_tables(rows, branches, wide, middle_sine, intervals, count):  # fmt: skip
    """`Parameters.tables` [2, 2, 64]: `_group_ok` of each group and branch slot for each sign pattern of the
    group's six limit sinusoids (bit i: sinusoid i positive), which is all it depends on: the middle angle's
    sine y is within its intervals according to the signs of y - sin(low) and y - sin(high), their only ends
    within [-1, 1]. False for an empty slot and for a pattern no y has. `wide`, `middle_sine`, `intervals` and
    `count` are `_group_ok`'s (`kinematics.srs_ik.kernel_parameters`)."""
    tables = np.zeros((2, 2, 64), dtype=np.bool_)
    values = np.empty(12)
    for group in range(2):
        first = 6 * group
        low, high = rows[first + 2, 4], rows[first + 3, 4]  # sin(low), sin(high) of the middle angle
        below, above = min(low, high), max(low, high)
        for state in range(64):
            for i in (0, 1, 4, 5):
                values[first + i] = 1.0 if state >> i & 1 else -1.0
            for y in ((-1.0 + below) / 2.0, (below + above) / 2.0, (above + 1.0) / 2.0):
                if (y - low > 0.0) == bool(state >> 2 & 1) and (y - high > 0.0) == bool(state >> 3 & 1):
                    values[first + 2], values[first + 3] = y - low, y - high
                    for slot in range(2):
                        flip = branches[group, slot]
                        if flip >= 0:
                            tables[group, slot, state] = _group_ok(
                                values, first, group, flip, wide, middle_sine, intervals, count
                            )
                    break
    return tables


@kernel()
def pair_table(branches, tables):
    """`Parameters.pairs_at` [4096]: the branch pairs that the limits allow (in the order of the slots (0, 0),
    (0, 1), (1, 0), (1, 1) of `branches`) on which both groups are within their limits (`tables`), for each sign
    pattern of the twelve limit sinusoids (bits 0-5 the shoulder's, 6-11 the wrist's), as bits (bit c: pair c)."""
    pairs_at = np.zeros(1 << 12, dtype=np.uint8)
    for state in range(1 << 12):
        pair = 0
        for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)):
            if branches[0, i] >= 0 and branches[1, j] >= 0:
                if tables[0, i, state & 63] and tables[1, j, state >> 6]:
                    pairs_at[state] |= 1 << pair
                pair += 1
    return pairs_at


@kernel(inline=True)
def _limit_sinusoid(coefficients, rows, entries, t, k, sinusoids):  # fmt: skip
    """Target t's limit sinusoid k (rows 0-5 on the shoulder's rotation, 6-11 on the wrist's; its y and x entries
    (row, column) of the group's rotation in entries[k]) into sinusoids[t, k] as (a, b, c) of
    a sin psi + b cos psi + c (`_roots` finds where it vanishes)."""
    group = 0 if k < 6 else 1
    i, j, m, n, y_weight, x_weight = entries[k, 0], entries[k, 1], entries[k, 2], entries[k, 3], rows[k, 2], rows[k, 3]
    sinusoids[t, k, 0] = coefficients[t, group, i, j, 0] * y_weight + coefficients[t, group, m, n, 0] * x_weight
    sinusoids[t, k, 1] = coefficients[t, group, i, j, 1] * y_weight + coefficients[t, group, m, n, 1] * x_weight
    sinusoids[t, k, 2] = (
        coefficients[t, group, i, j, 2] * y_weight + coefficients[t, group, m, n, 2] * x_weight - rows[k, 4]
    )


@kernel(inline=True)
def _roots(sinusoids, t, k, has_roots, roots_y, roots_x):  # fmt: skip
    """Whether target t's limit sinusoid k has roots into has_roots[t, k], and the atan2 arguments of its roots
    into roots_y and roots_x [t, 2k], [t, 2k + 1] ((0, 1) both where it has none). For a sin psi + b cos psi + c
    with amplitude A the roots are psi = base - phase and pi - base - phase, with sin(base) = -c / A and
    (cos, sin)(phase) = (a, b) / A: their sines and cosines follow without a transcendental, and their angles
    from one atan2 each (`cut_range` takes them). Without a branch, so that a loop of these vectorises."""
    a, b, c = sinusoids[t, k, 0], sinusoids[t, k, 1], sinusoids[t, k, 2]
    amplitude = math.sqrt(a * a + b * b)
    scale = max(amplitude, TINY)
    ratio = -c / scale
    real = (amplitude > 1e-12) & (abs(ratio) <= 1.0)
    a, b = a / scale, b / scale
    root = math.sqrt(max(1.0 - ratio * ratio, 0.0))  # cos(base)
    has_roots[t, k] = real
    roots_y[t, 2 * k] = ratio * a - root * b if real else 0.0
    roots_x[t, 2 * k] = root * a + ratio * b if real else 1.0
    roots_y[t, 2 * k + 1] = ratio * a + root * b if real else 0.0
    roots_x[t, 2 * k + 1] = ratio * b - root * a if real else 1.0


@kernel(inline=True)
def _cut(roots, has_roots, t, k, cuts, first, second):  # fmt: skip
    """Target t's sinusoid k's roots (their atan2 values roots[t, 2k], [t, 2k + 1]) into cuts[first] and
    cuts[second] as (angle in [0, 2pi), k), or (0, -1) both where it has none."""
    if has_roots[t, k]:
        cuts[first, 0], cuts[second, 0] = _root_remainder(roots[t, 2 * k]), _root_remainder(roots[t, 2 * k + 1])
        cuts[first, 1], cuts[second, 1] = k, k
    else:
        cuts[first, 0], cuts[second, 0] = 0.0, 0.0
        cuts[first, 1], cuts[second, 1] = -1.0, -1.0


@kernel(inline=True)
def _sort(cuts, n):  # fmt: skip
    """Stable insertion sort of the rows of cuts[:n] by their angle, in place (n <= 25)."""
    for i in range(1, n):
        angle, owner, j = cuts[i, 0], cuts[i, 1], i - 1
        while j >= 0 and cuts[j, 0] > angle:
            cuts[j + 1, 0], cuts[j + 1, 1] = cuts[j, 0], cuts[j, 1]
            j -= 1
        cuts[j + 1, 0], cuts[j + 1, 1] = angle, owner


@kernel(inline=True)
def _merge(cuts, n, extra, m):  # fmt: skip
    """Merge the sorted rows extra[:m] into the sorted cuts[:n], in place into cuts[:n + m], rows of cuts first
    on a tie: the order that `_sort` gives cuts[:n] followed by extra[:m], at a few steps a row."""
    i, j = n - 1, m - 1
    for w in range(n + m - 1, -1, -1):
        if j < 0:  # the rest of cuts is in place
            break
        if i >= 0 and cuts[i, 0] > extra[j, 0]:
            cuts[w, 0], cuts[w, 1] = cuts[i, 0], cuts[i, 1]
            i -= 1
        else:
            cuts[w, 0], cuts[w, 1] = extra[j, 0], extra[j, 1]
            j -= 1


@kernel(inline=True)
def _length(cuts, m, n):  # fmt: skip
    """The length of arc m between the sorted cuts[:n] (cuts[0] at 0; the last arc ends at 2pi)."""
    return (cuts[m + 1, 0] if m + 1 < n else TWO_PI) - cuts[m, 0]


@kernel(inline=True)
def _signs_on_longest(cuts, n, sinusoids, t, first, last):  # fmt: skip
    """Where a walk over the arcs of the sorted cuts[:n] starts: the longest arc (its midpoint is at least
    pi / n from every root), and the signs of sinusoids[t, first:last] there, as bits (bit k: sinusoid k > 0)."""
    start, longest = 0, -1.0
    for m in range(n):
        length = _length(cuts, m, n)
        if length > longest:
            start, longest = m, length
    middle = cuts[start, 0] + longest / 2.0
    sin_middle, cos_middle = math.sin(middle), math.cos(middle)
    state = 0
    for k in range(first, last):
        if sinusoids[t, k, 0] * sin_middle + sinusoids[t, k, 1] * cos_middle + sinusoids[t, k, 2] > 0.0:
            state |= 1 << k
    return start, state


@kernel(inline=True)
def _crossed(cuts, m, state):  # fmt: skip
    """The sign bits on arc m from those on the arc before it: cut m's sinusoid changes sign there (cuts[0],
    at 0 = 2pi, and the roots a sinusoid lacks belong to none)."""
    owner = int(cuts[m, 1])
    return state ^ (1 << owner) if owner >= 0 else state


@kernel(inline=True)
def _wrist_feasible_somewhere(cuts, n, sinusoids, t, tables):  # fmt: skip
    """Whether target t's wrist joints are within their limits on some branch at some swivel angle, from its own
    sorted cuts[:n]: its sinusoids' signs on the longest arc, then on each next arc around the circle."""
    start, state = _signs_on_longest(cuts, n, sinusoids, t, 6, 12)
    for step in range(n):
        m = (start + step) % n
        if step:
            state = _crossed(cuts, m, state)
        if _length(cuts, m, n) > 0.0 and (tables[1, 0, state >> 6] or tables[1, 1, state >> 6]):
            return True
    return False


@kernel()
def sinusoids_range(R_all, p_all, start, stop, lengths, limits, rows, bend, eps, source, coefficients, sinusoids,
                    has_roots, roots_y, roots_x, elbow):  # fmt: skip
    """The first pass over targets `start:stop` of wrist frames (rotations R_all [B, 3, 3], centres p_all [B, 3])
    in the shoulder frame: writes, in order, the indices of the targets that pass `reach_geometry` (every other
    has no solution) into `source` and returns how many; their swivel parametrisation in the same order: each
    group's rotation as (sin psi, cos psi, 1) coefficients into coefficients [., 2, 3, 3, 3], its limit
    sinusoids (`_limit_sinusoid`) into sinusoids [., 12, 3] and their roots' atan2 arguments (`_roots`) into
    has_roots [., 12], roots_y and roots_x [., 24], and the elbow angle into elbow [.]. `cut_range` goes on once
    the roots' atan2 are taken (`kinematics.srs_ik.solve_part`)."""
    ref, rotation = np.empty((3, 3)), np.empty((3, 3))
    R = np.empty((3, 3))
    p = np.empty(3)
    entries = np.empty((12, 4), dtype=np.int64)  # each sinusoid's y and x entries as (row, column)
    for k in range(12):
        y, x = int(rows[k, 0]), int(rows[k, 1])
        entries[k, 0], entries[k, 1], entries[k, 2], entries[k, 3] = y // 3, y % 3, x // 3, x % 3
    count = 0
    for b in range(start, stop):
        for i in range(3):
            p[i] = p_all[b, i]
            for j in range(3):
                R[i, j] = R_all[b, i, j]
        # The reach tests, keeping what they measured: the elbow angle, the shoulder-wrist distance d and the
        # elbow circle's centre distance h and radius r.
        passes, elbow_t, d, h, r, _ = reach_geometry(R[0, 2], R[1, 2], R[2, 2], p[0], p[1], p[2], lengths, limits,
                                                      bend, eps, 0.0)  # fmt: skip
        if not passes:
            continue
        source[count] = b
        t = count  # the target's row in the outputs
        upper = lengths[0]

        # The swivel circle: u along shoulder -> wrist, n world-down projected off it (backwards where the line
        # is vertical), m = u x n; the elbow circle's centre h u and radius r.
        u0, u1, u2 = p[0] / d, p[1] / d, p[2] / d
        n0, n1, n2 = u2 * u0, u2 * u1, -1.0 + u2 * u2  # (0, 0, -1) - ((0, 0, -1).u) u
        if math.sqrt(n0 * n0 + n1 * n1 + n2 * n2) < 1e-6:
            n0, n1, n2 = -1.0 + u0 * u0, u0 * u1, u0 * u2  # (-1, 0, 0) - ((-1, 0, 0).u) u
        norm = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        n0, n1, n2 = n0 / norm, n1 / norm, n2 / norm
        m0, m1, m2 = u1 * n2 - u2 * n1, u2 * n0 - u0 * n2, u0 * n1 - u1 * n0
        # The shoulder rotation at psi = 0 has columns (toward the wrist, m, -upper arm direction): in the
        # upper-arm frame the arm hangs along -z, the wrist is forwards and the elbow flexes about -y.
        ref[0, 0], ref[1, 0], ref[2, 0] = (
            (r * u0 - h * n0) / upper,
            (r * u1 - h * n1) / upper,
            (r * u2 - h * n2) / upper,
        )
        ref[0, 1], ref[1, 1], ref[2, 1] = m0, m1, m2
        ref[0, 2], ref[1, 2], ref[2, 2] = (
            -(h * u0 + r * n0) / upper,
            -(h * u1 + r * n1) / upper,
            -(h * u2 + r * n2) / upper,
        )
        # Rot(u, psi) ref = K ref sin psi - K K ref cos psi + (ref + K K ref) (Rodrigues, K = [u]x).
        for j in range(3):
            k0 = -u2 * ref[1, j] + u1 * ref[2, j]
            k1 = u2 * ref[0, j] - u0 * ref[2, j]
            k2 = -u1 * ref[0, j] + u0 * ref[1, j]
            kk0, kk1, kk2 = -u2 * k1 + u1 * k2, u2 * k0 - u0 * k2, -u1 * k0 + u0 * k1
            for i, (k, kk) in enumerate(((k0, kk0), (k1, kk1), (k2, kk2))):
                coefficients[t, 0, i, j, 0] = k
                coefficients[t, 0, i, j, 1] = -kk
                coefficients[t, 0, i, j, 2] = ref[i, j] + kk
        # R47(psi) = R34^T R03(psi)^T R07 with R34^T = Ry(elbow): affine in the same basis.
        c_e, s_e = math.cos(elbow_t), math.sin(elbow_t)
        for c in range(3):
            for i in range(3):
                for j in range(3):
                    rotation[i, j] = (
                        coefficients[t, 0, 0, i, c] * R[0, j]
                        + coefficients[t, 0, 1, i, c] * R[1, j]
                        + coefficients[t, 0, 2, i, c] * R[2, j]
                    )  # (R03^T R07)[i, j]
            for j in range(3):
                coefficients[t, 1, 0, j, c] = c_e * rotation[0, j] + s_e * rotation[2, j]
                coefficients[t, 1, 1, j, c] = rotation[1, j]
                coefficients[t, 1, 2, j, c] = -s_e * rotation[0, j] + c_e * rotation[2, j]
        for k in range(12):
            _limit_sinusoid(coefficients, rows, entries, t, k, sinusoids)
        for k in range(12):
            _roots(sinusoids, t, k, has_roots, roots_y, roots_x)
        elbow[count] = elbow_t
        count += 1
    return count


@kernel()
def workspace(samples):
    """Scratch arrays for `cut_range` with `samples` solutions a branch pair, one set per range of targets
    (allocating them per target would cost more than most targets' whole test)."""
    return (
        np.empty((ARCS, 2)),  # the cuts: angle, owner
        np.empty((ARCS - 13, 2)),  # the shoulder's cuts, before they are merged into the wrist's
        np.empty(ARCS),  # the arcs' lengths
        np.empty(ARCS, dtype=np.int64),  # the branch pairs feasible on each arc, as bits
        np.empty(ARCS, dtype=np.bool_),  # a branch pair's feasibility per arc
        np.empty(ARCS),  # each arc's share of the samples
        np.empty(ARCS),  # their running sum
        np.empty(samples),  # a branch pair's solutions' sin(swivel)
        np.empty(samples),  # and cos(swivel)
    )


@kernel()
def cut_range(roots, has_roots, sinusoids, coefficients, source, count, samples, branches, tables, pairs_at, dense,
              found, swivel, step, y, x, block_of, code, elbow):  # fmt: skip
    """The second pass, over the first `count` targets of `sinusoids_range` (its source, sinusoids,
    coefficients, has_roots and elbow [.], in place) with the atan2 values of their roots [., 24]: writes, in
    order, the indices of the targets with a feasible swivel arc into `found` and returns how many; every other
    target has no solution. Their solutions' swivel angles and spacing go into swivel and step [., N] (N =
    branch pairs x `samples`): row b of [B, N] arrays where `dense` (the other rows are left as they are), else in
    order from row 0; their codes into code [., N] (`LIVE`, `FEASIBLE`, 4 x the shoulder's lock) and elbow angles
    into elbow [.], in order; the atan2 arguments of their Euler angles (`swivel_arguments`) into y and x [.,
    7, samples], one block for each of their branch pairs with a feasible arc, and each pair's block into
    block_of [., pairs] (-1 for the others: they have no solution). Returns (targets, blocks) written
    (`joints_range` finishes them once the atan2 are taken, on the blocks only)."""
    cuts, shoulder_cuts, lengths_of_arcs, pairs_on, feasible, share, cumulative, sines, cosines = workspace(samples)
    pairs = 0  # the branch pairs the limits allow
    for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)):
        if branches[0, i] >= 0 and branches[1, j] >= 0:
            pairs += 1
    solved, blocks = 0, 0
    for t in range(count):
        b = source[t]
        row = b if dense else solved
        # Cut the swivel circle where a joint meets a limit (missing roots are 0, giving empty arcs) and sort the
        # cuts: between consecutive cuts each sinusoid keeps its sign, and with it whether a group is within its
        # limits on a branch (`Parameters.tables`). The wrist's own cuts first: most targets that reach this far
        # have no swivel angle at which the wrist is within its limits.
        cuts[0, 0], cuts[0, 1] = 0.0, -1.0
        for k in range(6, 12):
            _cut(roots, has_roots, t, k, cuts, k - 5, k + 1)
        _sort(cuts, 13)
        if not _wrist_feasible_somewhere(cuts, 13, sinusoids, t, tables):
            continue
        for k in range(6):
            _cut(roots, has_roots, t, k, shoulder_cuts, k, 6 + k)
        _sort(shoulder_cuts, ARCS - 13)
        _merge(cuts, 13, shoulder_cuts, ARCS - 13)
        longest, state = _signs_on_longest(cuts, ARCS, sinusoids, t, 0, 12)
        any_on = 0
        for offset in range(ARCS):
            m = (longest + offset) % ARCS
            if offset:
                state = _crossed(cuts, m, state)
            lengths_of_arcs[m] = _length(cuts, m, ARCS)
            # The branch pairs feasible on the arc; none where it lies between repeated cuts (missing roots are
            # all 0).
            pairs_on[m] = pairs_at[state] if lengths_of_arcs[m] > 0.0 else 0
            any_on |= pairs_on[m]
        if not any_on:
            continue

        # Spread the samples over each branch pair's feasible length; each interval's first arc gets an extra
        # share equal to the sample spacing, so that with fewer intervals than samples each gets a sample.
        for combo in range(pairs):
            if not any_on >> combo & 1:  # no feasible arc on this branch pair: no solution, zero configurations
                for n in range(combo * samples, (combo + 1) * samples):  # the spread below, every share 0
                    swivel[row, n], step[row, n], code[solved, n] = cuts[ARCS - 1, 0] + 0.0, 0.0, 0
                block_of[solved, combo] = -1
                continue
            intervals_here, total = 0, 0.0
            for m in range(ARCS):
                feasible[m] = pairs_on[m] >> combo & 1 != 0
            for m in range(ARCS):
                if feasible[m]:
                    total += lengths_of_arcs[m]
                    if not feasible[m - 1]:  # m - 1 = -1 wraps to the last arc
                        intervals_here += 1
            bonus = total / max(samples - intervals_here, 1) if intervals_here < samples else 0.0
            running = 0.0
            for m in range(ARCS):
                share[m] = (lengths_of_arcs[m] if feasible[m] else 0.0) + (
                    bonus if feasible[m] and not feasible[m - 1] else 0.0
                )
                running += share[m]
                cumulative[m] = running
            spacing = cumulative[ARCS - 1] / samples
            segment = 0  # searchsorted(cumulative, target, right=True), at most the last arc: the targets grow
            # Within an arc consecutive samples are a constant turn apart: its (sin, cos) turn the last sample's
            # into the next one's, so that only an arc's first sample takes a sine and a cosine.
            turning = -1  # the arc whose turn is in (sin_turn, cos_turn)
            sin_psi, cos_psi, turn, sin_turn, cos_turn = 0.0, 1.0, 0.0, 0.0, 1.0
            for s in range(samples):
                n = combo * samples + s
                target = (s + 0.5) * spacing
                while segment < ARCS - 1 and cumulative[segment] <= target:
                    segment += 1
                fraction = (target - (cumulative[segment] - share[segment])) / max(share[segment], TINY)
                psi = cuts[segment, 0] + min(max(fraction, 0.0), 1.0) * lengths_of_arcs[segment]
                swivel[row, n] = psi
                step[row, n] = spacing
                if segment == turning and 0.0 <= fraction <= 1.0:
                    sin_psi, cos_psi = sin_psi * cos_turn + cos_psi * sin_turn, cos_psi * cos_turn - sin_psi * sin_turn
                else:
                    sin_psi, cos_psi = math.sin(psi), math.cos(psi)
                    arc_turn = spacing * lengths_of_arcs[segment] / max(share[segment], TINY)
                    if arc_turn != turn:  # most arcs after an interval's first turn by the spacing, as the last did
                        turn = arc_turn
                        sin_turn, cos_turn = math.sin(turn), math.cos(turn)
                    turning = segment if 0.0 <= fraction <= 1.0 else -1
                sines[s], cosines[s] = sin_psi, cos_psi
                code[solved, n] = LIVE + (FEASIBLE if feasible[segment] else 0)
            block_of[solved, combo] = blocks
            swivel_arguments(coefficients, t, sines, cosines, samples, y, x, blocks, code, solved, combo * samples)
            blocks += 1
        found[solved] = b
        elbow[solved] = elbow[t]
        solved += 1
    return solved, blocks


@kernel()
def joints_range(angles, code, block_of, elbow, found, count, dense, samples, signs, limits, branches, eps, q,
                 valid):  # fmt: skip
    """The last pass (after `cut_range`): the joint values of its first `count` targets' solutions from the
    atan2 values of their arguments (angles [., 7, samples], a block per live branch pair: block_of [., pairs],
    -1 for a pair without a feasible arc), their codes and elbow angles, into q [., N, 7] and valid [., N]: row
    found[row] where `dense`, else row. A solution is valid where its arc is feasible and its joints lie within
    their limits (up to 10 pi eps); where its branch pair has no feasible arc, it is zero. Each step runs over
    one branch pair's samples at a time, so that the compiler vectorises it."""
    tolerance = 10.0 * math.pi * eps
    euler = np.empty((7, samples))
    inside = np.empty(samples, dtype=np.bool_)
    for row in range(count):
        out = found[row] if dense else row
        pair = -1
        for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)):
            if branches[0, i] < 0 or branches[1, j] < 0:
                continue
            pair += 1
            first, block = pair * samples, block_of[row, pair]
            if block < 0:
                for n in range(first, first + samples):
                    for joint in range(7):
                        q[out, n, joint] = 0.0
                    valid[out, n] = False
                continue
            shoulder_flip, wrist_flip = branches[0, i] == 1, branches[1, j] == 1
            for s in range(samples):
                e0, e1, e2 = shoulder_angles(
                    angles[block, 0, s], angles[block, 1, s], angles[block, 2, s], angles[block, 3, s],
                    code[row, first + s] >> 2,
                )  # fmt: skip
                euler[0, s], euler[1, s], euler[2, s] = other_branch(e0, e1, e2, shoulder_flip)
                euler[4, s], euler[5, s], euler[6, s] = other_branch(
                    angles[block, 4, s], angles[block, 5, s], angles[block, 6, s], wrist_flip
                )
                inside[s] = True
            for joint in (0, 1, 2, 4, 5, 6):
                low, high, sign = limits[joint, 0], limits[joint, 1], signs[joint]
                for s in range(samples):
                    wrapped = remainder(sign * euler[joint, s] - (low - tolerance)) + (low - tolerance)
                    inside[s] = inside[s] and wrapped <= high + tolerance
                    euler[joint, s] = min(max(wrapped, low), high)
            bent = min(max(elbow[row], limits[3, 0]), limits[3, 1])
            for s in range(samples):
                n = first + s
                for joint in range(7):
                    q[out, n, joint] = bent if joint == 3 else euler[joint, s]
                valid[out, n] = inside[s] and code[row, n] & FEASIBLE != 0
