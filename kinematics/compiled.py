"""The decorator of the compiled kernels (`kinematics.srs_kernel`, `kinematics.pr2_kernel`): Numba, free of the
GIL, cached on disk where Numba finds a writable cache location (beside the sources, `NUMBA_CACHE_DIR`, the
user's cache directory). Where none is writable (a read-only container, a user without a home) each process
compiles them in memory instead of failing at import.

Inlined kernels (`inline=True`) become part of their callers: Numba's own calls pass each array with its
reference count (an atomic add and subtract per array per call, shared between the threads), which a call with
some 30 arrays per target made a fifth of the human IK's time. Inlining removes those counts only where the
inlined body has no loop: Numba's pruning of reference counts works within straight-line code, so a helper that
takes arrays and loops still pays them per call. The hot loops (`srs_kernel`'s passes, `srs_sums.hand_frames`)
therefore hold their per-target work in their own bodies and reach the targets' arrays by index.

Numba keys a cached kernel on its own file only, so after editing a kernel that another file's kernels call
(`srs_kernel` from `srs_sums`), remove the stale cache (`kinematics/__pycache__/*.nbi`, `*.nbc`) before
measuring."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

from numba import njit

F = Callable[..., Any]


def kernel(*, inline: bool = False) -> Callable[[F], F]:
    """`njit(cache=True, nogil=True)`, inlined into its callers where `inline`, uncached where no cache location
    is writable."""
    mode: Literal["always", "never"] = "always" if inline else "never"

    def compile_(function: F) -> F:
        try:
            return njit(function, cache=True, nogil=True, inline=mode)
        except RuntimeError as error:  # Numba: "cannot cache function ...: no locator available for file ..."
            if "no locator available" not in str(error):
                raise
            return njit(function, nogil=True, inline=mode)

    return compile_
