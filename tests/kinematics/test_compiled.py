"""The compiled kernels' decorator: cached on disk where Numba can write a cache, compiled in memory where it
cannot, rather than failing at import."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PROBE = """
from kinematics import srs_kernel
print(type(srs_kernel.sinusoids_range._cache).__name__, srs_kernel.remainder(7.0))
"""


class NoWritableCache:
    """A Numba cache locator that finds no writable location, as every one of Numba's does in a read-only
    container without a home (named by NUMBA_CACHE_LOCATOR_CLASSES in the child below)."""

    @classmethod
    def from_function(cls, py_func, py_file):
        return None


def probe(**environment: str) -> list[str]:
    env = {key: value for key, value in os.environ.items() if not key.startswith("NUMBA_")}
    completed = subprocess.run(
        [sys.executable, "-c", PROBE],
        cwd=ROOT,
        env=env | {"PYTHONPATH": str(ROOT)} | environment,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert completed.returncode == 0, completed.stderr
    return completed.stdout.split()


def test_the_kernels_are_cached_where_numba_can_write_and_compiled_in_memory_where_it_cannot():
    assert probe()[0] == "FunctionCache"
    cache, value = probe(NUMBA_CACHE_LOCATOR_CLASSES="tests.kinematics.test_compiled.NoWritableCache")
    assert cache == "NullCache" and abs(float(value) - (7.0 - 2 * 3.141592653589793)) < 1e-12


COMPILE = """
import kinematics
from kinematics import capsule_bounds, chain, pr2_kernel, srs_kernel, srs_sums
kinematics.compile_kernels()
dtypes = sorted({str(signature[0].dtype) for signature in srs_kernel.sinusoids_range.signatures})
sums_dtypes = sorted({str(signature[0].dtype) for signature in srs_sums.solution_sums.signatures})
pr2 = (len(pr2_kernel.branches.signatures), len(pr2_kernel.refine.signatures))
print(*dtypes, *sums_dtypes, *pr2, len(chain.chain_frames.signatures), len(capsule_bounds.least_gaps.signatures))
"""


def test_compile_kernels_compiles_both_closed_forms_for_both_dtypes_the_forward_kinematics_and_the_gaps():
    """`kinematics.compile_kernels` (the Docker image's build step), in a fresh process, leaves the human kernel
    and its sums compiled for float32 and float64 targets, the PR2's for its branches and its refinement, the
    arms' forward kinematics and the capsules' least gaps."""
    env = {key: value for key, value in os.environ.items() if not key.startswith("NUMBA_")}
    completed = subprocess.run(
        [sys.executable, "-c", COMPILE],
        cwd=ROOT,
        env=env | {"PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.split() == ["float32", "float64", "float32", "float64", "1", "1", "1", "1"]


PLANNER = """
from kinematics import capsule_bounds, chain, srs_bounds, srs_sums
from service.core import bounds, metrics
from service.runtime.planning import compile_planner
compile_planner()
kernels = (bounds._by_bound, bounds._pick, bounds._mark, metrics._free_sums, srs_bounds.bound_range,
           srs_sums.hand_frames, srs_sums.solution_sums, capsule_bounds.least_gaps, chain.chain_frames)
print(*(min(len(kernel.signatures), 1) for kernel in kernels))
"""


def test_compile_planner_leaves_the_planners_own_kernels_compiled():
    """`service.runtime.planning.compile_planner` (the Docker image's build step after `compile_kernels`), in a
    fresh process, runs every kernel of a default plan: the bounded search's, the metrics', the body checks'."""
    completed = subprocess.run(
        [sys.executable, "-c", PLANNER],
        cwd=ROOT,
        env=dict(os.environ) | {"PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.split() == ["1"] * 9
