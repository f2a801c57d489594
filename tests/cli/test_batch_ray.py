"""The same tasks on a real local Ray instance (2 CPUs, loopback, no dashboard), on two local worker processes
and in this process give the same results (batches and the studies' conditions), each task with the torch
threads it is given."""

import json
import operator
import os

import pytest

# Loopback only, and nothing sent out: Ray's single-machine mode binds 127.0.0.1 (otherwise every interface, and
# the driver talks to the machine's own address); no usage statistics. Read when Ray is imported.
os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
import ray
import torch

from service.batch.engine import Engine
from service.batch.runner import run_batch
from service.studies.simulation import simulate
from service.studies.users import goal_rows
from service.wire import PlanRequest
from tests.cli.test_batch import TINY_EVALUATE, without_timings, write_lines
from tests.live import TINY_PLAN

TINY = PlanRequest.model_validate({**TINY_PLAN, "robot_resolution": TINY_PLAN["human_resolution"]})
HERE, TWO_PROCESSES, RAY = Engine(processes=1), Engine(processes=2), Engine(ray="auto")


@pytest.fixture(scope="module")
def cluster():
    ray.init(
        address="local",  # a new instance, even where this machine has a cluster
        num_cpus=2,
        include_dashboard=False,
        object_store_memory=80 * 2**20,
        log_to_driver=False,
    )
    assert {node["NodeManagerAddress"] for node in ray.nodes()} == {"127.0.0.1"}
    yield
    ray.shutdown()


def answers(path) -> dict[int, dict]:
    """The records by line, without the timings that differ from run to run."""
    found = {}
    for text in path.read_text().splitlines():
        record = json.loads(text)
        if "plan" in record:
            record["plan"] = without_timings(record["plan"])
        found[record["line"]] = record
    return found


def test_a_batch_on_ray_and_on_local_processes_records_what_this_process_does(tmp_path, cluster):
    requests = tmp_path / "requests.jsonl"
    write_lines(
        requests,
        [
            {"id": "expected", "plan": TINY_PLAN},
            {"id": "evaluate", "evaluate": TINY_EVALUATE},
            {"id": "spoon", "plan": {**TINY_PLAN, "object": "spoon"}},
            {"id": "feasibility", "plan": {**TINY_PLAN, "metric": "feasibility", "goals": ["shelf_right_upright"]}},
        ],
    )
    results = {}
    for name, engine in (("here", HERE), ("ray", RAY), ("processes", TWO_PROCESSES)):
        run_batch(requests, tmp_path / f"{name}.jsonl", engine, progress=False)
        results[name] = answers(tmp_path / f"{name}.jsonl")
    assert [results["here"][n]["status"] for n in range(1, 5)] == [200, 200, 422, 200]
    assert results["ray"] == results["here"] and results["processes"] == results["here"]


def test_the_studies_conditions_on_ray_equal_this_process(cluster):
    here = simulate(TINY, ["mug"], 2, HERE, progress=False)
    assert len(here) == 2 * 4 and len({r["goal"] for r in here}) == 2
    assert json.dumps(simulate(TINY, ["mug"], 2, RAY, progress=False)) == json.dumps(here)  # NaN where no plan
    # The simulated people's draws: a stream per goal, whatever runs where and in which order.
    tasks = [(TINY, "shelf_right_upright", 0, 2), (TINY, "table_front_upright", 1, 2)]
    people = HERE.map(goal_rows, tasks, "users", progress=False)
    assert people[0] and RAY.map(goal_rows, tasks, "users", progress=False) == people
    assert RAY.map(goal_rows, tasks[1:], "users", progress=False) == people[1:]


def test_every_task_runs_with_the_torch_threads_it_is_given(cluster):
    """One by default wherever it runs (the thread count changes float64 sums in the last bits), or as asked."""
    for engine in (HERE, TWO_PROCESSES, RAY):
        assert engine.map(operator.call, [torch.get_num_threads] * 2, "threads", progress=False) == [1, 1]
    for engine in (Engine(processes=1, torch_threads=2), Engine(ray="auto", torch_threads=2)):
        assert engine.map(operator.call, [torch.get_num_threads], "threads", progress=False) == [2]
