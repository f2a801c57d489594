"""Torch's CPU threads: the cores a process may use (affinity and cgroup CPU quota), and the one thread policy of
every process that plans (the compute workers, and the CLI and the studies in-process).

The policy: OpenMP threads sleep while they wait (`OMP_WAIT_POLICY=PASSIVE`, set before torch loads, unless the
environment sets it), and a process uses as many intra-op threads as the cores it may use (a worker: its share
of them). torch's default lets OpenMP threads spin while they wait for work: next to one other busy process on
2 cores that made a default plan 17x slower, as each spinning thread takes a core the other thread needs
(docs/performance.md has the numbers). Import this module without torch; `configure` loads torch.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from pathlib import Path

CGROUP_ROOT = Path("/sys/fs/cgroup")
WAIT_POLICY = "PASSIVE"


def affinity_cores() -> int:
    """CPUs this process may run on (its affinity mask)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _quota(text: str) -> float | None:
    """Cores of a cgroup v2 `cpu.max` ("max 100000", "150000 100000"); None if unlimited or unreadable."""
    parts = text.split()
    if len(parts) != 2 or parts[0] == "max":
        return None
    try:
        quota, period = int(parts[0]), int(parts[1])
    except ValueError:
        return None
    return quota / period if quota > 0 and period > 0 else None


def _read(path: Path) -> str | None:
    try:
        return path.read_text()
    except OSError:
        return None


def _ancestors(root: Path, cgroup: str) -> list[Path]:
    """`root` joined with the cgroup's path and each of its ancestors, deepest first, `root` last."""
    parts = [p for p in cgroup.strip().split("/") if p and p != ".."]
    return [root.joinpath(*parts[:n]) for n in range(len(parts), -1, -1)]


def cgroup_cores(root: Path = CGROUP_ROOT, proc_cgroup: str | None = None) -> float | None:
    """The CPU quota of this process's cgroup in cores (the smallest along its path; v2 `cpu.max`, or v1
    `cpu.cfs_quota_us` / `cpu.cfs_period_us`); None where there is none. In a container with its own cgroup
    namespace the files at `root` are the container's own; otherwise the process's path (from /proc/self/cgroup)
    is followed."""
    text = proc_cgroup if proc_cgroup is not None else (_read(Path("/proc/self/cgroup")) or "")
    v2_path, v1_path = "", ""
    for line in text.splitlines():
        fields = line.split(":", 2)
        if len(fields) != 3:
            continue
        if fields[0] == "0" and fields[1] == "":
            v2_path = fields[2]
        elif "cpu" in fields[1].split(","):
            v1_path = fields[2]
    quotas: list[float] = []
    for directory in _ancestors(root, v2_path):
        found = _read(directory / "cpu.max")
        if found is not None and (quota := _quota(found)) is not None:
            quotas.append(quota)
    for mount in (root / "cpu", root / "cpu,cpuacct", root / "cpuacct,cpu"):
        for directory in _ancestors(mount, v1_path):
            quota_us, period_us = _read(directory / "cpu.cfs_quota_us"), _read(directory / "cpu.cfs_period_us")
            if quota_us is not None and period_us is not None and (quota := _quota(f"{quota_us} {period_us}")):
                quotas.append(quota)
    return min(quotas) if quotas else None


def available_cores() -> int:
    """The cores this process may use: its affinity, capped by its cgroup's CPU quota (rounded down, at least 1:
    a quota of 1.5 cores gives 1, so that busy threads never wait for quota)."""
    cores = affinity_cores()
    quota = cgroup_cores()
    if quota is not None:
        cores = min(cores, max(1, math.floor(quota)))
    return max(1, cores)


def share(workers: int = 1, override: int | None = None) -> int:
    """Intra-op threads for each of `workers` processes that compute at once: `override`, or the available cores
    shared out (at least 1), so that busy workers never oversubscribe the cores."""
    return override if override is not None else max(1, available_cores() // max(1, workers))


def configure(threads: int | None = None) -> int:
    """Apply the thread policy to this process and return its intra-op threads: `threads`, or all available
    cores. Sets `OMP_WAIT_POLICY=PASSIVE` (unless set) before torch loads, which is what keeps waiting OpenMP
    threads off the cores; called after torch was imported, only the thread count takes effect (OpenMP reads its
    environment when torch's library loads). Inter-op threads are 1 (the planner forks no torch work)."""
    count = threads if threads is not None else available_cores()
    first_load = "torch" not in sys.modules
    if first_load:
        os.environ.setdefault("OMP_WAIT_POLICY", WAIT_POLICY)
    import torch

    torch.set_num_threads(count)
    if first_load:
        with contextlib.suppress(RuntimeError):  # inter-op work already started
            torch.set_num_interop_threads(1)
    return count
