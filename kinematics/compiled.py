"""The decorator of the compiled kernels (`kinematics.srs_kernel`, `kinematics.pr2_kernel`): Numba, free of the
GIL, cached on disk where Numba finds a writable cache location (beside the sources, `NUMBA_CACHE_DIR`, the
user's cache directory). Where none is writable (a read-only container, a user without a home) each process
compiles them in memory instead of failing at import."""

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
