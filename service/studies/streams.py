"""Random streams of the studies: one per task (a goal, a simulated person), so that no task's draws depend on the
others', on the grids (how many draws an earlier task took), or on where and in which order the tasks run."""

from __future__ import annotations

import numpy


def stream_seed(seed: int, index: int) -> int:
    """The seed of task `index`'s stream: NumPy's SeedSequence of the study's seed and the index."""
    return int(numpy.random.SeedSequence((seed, index)).generate_state(1, numpy.uint64)[0])
