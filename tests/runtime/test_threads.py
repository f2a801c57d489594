"""The thread policy: the cores a process may use (affinity, cgroup v1 and v2 CPU quotas), their share per
worker, and `configure` in a fresh process (OpenMP's wait policy is read when torch loads)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from service.runtime import threads
from service.runtime.settings import ComputeSettings


def write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


def test_cgroup_v2_quota_is_the_smallest_along_the_process_path(tmp_path):
    write(tmp_path / "cpu.max", "max 100000\n")
    assert threads.cgroup_cores(tmp_path, "0::/\n") is None
    write(tmp_path / "kubepods" / "cpu.max", "300000 100000\n")
    write(tmp_path / "kubepods" / "pod" / "cpu.max", "150000 100000\n")
    assert threads.cgroup_cores(tmp_path, "0::/kubepods/pod\n") == 1.5
    assert threads.cgroup_cores(tmp_path, "0::/kubepods\n") == 3.0
    write(tmp_path / "cpu.max", "50000 100000\n")  # a container's own cgroup, seen at the root
    assert threads.cgroup_cores(tmp_path, "0::/\n") == 0.5


def test_cgroup_v1_quota_from_the_cpu_controller(tmp_path):
    write(tmp_path / "cpu" / "cpu.cfs_quota_us", "-1\n")
    write(tmp_path / "cpu" / "cpu.cfs_period_us", "100000\n")
    v1 = "4:memory:/x\n1:cpu,cpuacct:/docker/abc\n"
    assert threads.cgroup_cores(tmp_path, v1) is None
    write(tmp_path / "cpu" / "docker" / "abc" / "cpu.cfs_quota_us", "200000\n")
    write(tmp_path / "cpu" / "docker" / "abc" / "cpu.cfs_period_us", "100000\n")
    assert threads.cgroup_cores(tmp_path, v1) == 2.0
    assert threads.cgroup_cores(tmp_path / "nowhere", v1) is None


def test_available_cores_are_the_affinity_capped_by_the_quota_rounded_down(monkeypatch):
    monkeypatch.setattr("os.sched_getaffinity", lambda pid: set(range(8)))
    monkeypatch.setattr(threads, "cgroup_cores", lambda: None)
    assert threads.available_cores() == 8
    monkeypatch.setattr(threads, "cgroup_cores", lambda: 2.5)
    assert threads.available_cores() == 2
    monkeypatch.setattr(threads, "cgroup_cores", lambda: 0.5)
    assert threads.available_cores() == 1
    monkeypatch.setattr(threads, "cgroup_cores", lambda: 16.0)
    assert threads.available_cores() == 8
    assert ComputeSettings().workers == 8  # the default: one worker per core
    assert ComputeSettings(workers=3).intra_op_threads() == 2
    assert ComputeSettings(workers=3, torch_threads=4).intra_op_threads() == 4
    assert (threads.share(16), threads.share(2, override=3)) == (1, 3)
    assert ComputeSettings(workers=3).queue_limit() == 6 and ComputeSettings(max_queue=0).queue_limit() == 0


def configured(code: str, env: dict[str, str]) -> dict[str, object]:
    environment = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "OMP_NUM_THREADS")} | env
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=environment, check=True)
    return json.loads(out.stdout)


REPORT = """
import json, os
from service.runtime.threads import available_cores, configure
count = configure({threads})
import torch
print(json.dumps({{"count": count, "torch": torch.get_num_threads(), "interop": torch.get_num_interop_threads(),
    "policy": os.environ.get("OMP_WAIT_POLICY"), "cores": available_cores()}}))
"""


@pytest.mark.parametrize("count", [None, 1])
def test_configure_sets_the_wait_policy_before_torch_loads_and_the_threads(count):
    report = configured(REPORT.format(threads=count), {})
    expected = report["cores"] if count is None else count
    assert report == {"count": expected, "torch": expected, "interop": 1, "policy": "PASSIVE", "cores": report["cores"]}


def test_configure_keeps_a_wait_policy_the_environment_sets():
    assert configured(REPORT.format(threads=1), {"OMP_WAIT_POLICY": "ACTIVE"})["policy"] == "ACTIVE"
