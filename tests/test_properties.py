"""Property tests against one planner (`handover serve --zenoh`, with limits that keep every admitted search
small), over HTTP and over zenoh with the same generated requests: every answer is a 2xx, or a 4xx whose
details name the body or a field of it, never a 5xx; both transports give the same answer.

Requests come from the published OpenAPI document (schemathesis's generators, mostly invalid documents) and from
strategies of valid but extreme requests (every field anywhere within its bounds), which reach the planner.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from service.runtime.catalog import builtin_names, builtin_object
from service.wire.geometry import WORKSPACE_M
from service.wire.requests import MAX_SEED
from tests.clients.test_zenoh import read_line
from tests.zenoh_live import Planner, robot_process

SMALL_SEARCHES = {  # anything bigger is refused (413) before any work; what is admitted takes a second at most
    "HANDOVER_LIMITS_MAX_CANDIDATES": "1000",
    "HANDOVER_LIMITS_MAX_HUMAN_IK_TARGETS": "20000",
    "HANDOVER_LIMITS_MAX_IK_SOLUTIONS": "3000000",
    "HANDOVER_LIMITS_MAX_LISTED_CONFIGURATIONS": "20000",
    "HANDOVER_COMPUTE_WORKERS": "2",
}
PROPERTY = settings(
    deadline=None,
    derandomize=True,  # the same examples on every run: CI stays reproducible
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much],
)


class Transports:
    """One request sent over HTTP and as a zenoh query (through a relay process, which holds the zenoh session)."""

    def __init__(self, planner: Planner):
        self.http = httpx.Client(base_url=planner.url, timeout=120)
        self.relay = robot_process("relay", [planner.endpoint])

    def send(self, operation: str, body: bytes) -> dict[str, Any]:
        """The answer, checked to be the same on both transports: {"ok": response} or {"status", "body"}."""
        response = self.http.post(f"/v1/{operation}", content=body, headers={"content-type": "application/json"})
        http = (
            {"ok": response.json()}
            if response.is_success
            else {"status": response.status_code, "body": response.json()}
        )
        assert self.relay.stdin is not None
        self.relay.stdin.write(json.dumps([operation, body.hex()]) + "\n")
        zenoh = json.loads(read_line(self.relay, 120))
        assert without_timings(zenoh) == without_timings(http)
        return http

    def close(self) -> None:
        self.http.close()
        assert self.relay.stdin is not None
        self.relay.stdin.close()
        assert self.relay.wait(30) == 0


def without_timings(answer: dict[str, Any]) -> dict[str, Any]:
    if "ok" in answer and isinstance(answer["ok"], dict):
        return {"ok": {k: v for k, v in answer["ok"].items() if k != "timings_s"}}
    return answer


def check(answer: dict[str, Any]) -> int:
    """A 2xx, or a 4xx whose every detail names the body or a field of it; its status."""
    status = answer.get("status", 200)
    assert status < 500, answer
    if status >= 400:
        details = answer["body"]["detail"]
        assert details and all(d["loc"][:1] == ["body"] and d["msg"] for d in details), answer
    return int(status)


@pytest.fixture(scope="module")
def planner() -> Iterator[Planner]:
    planner = Planner(env=SMALL_SEARCHES).start()
    try:
        yield planner.wait_ready()
    finally:
        assert planner.stop()


@pytest.fixture(scope="module")
def transports(planner: Planner) -> Iterator[Transports]:
    both = Transports(planner)
    try:
        yield both
    finally:
        both.close()


# Valid but extreme requests: every field anywhere within its bounds (hypothesis favours the ends).


def floats(low: float, high: float) -> st.SearchStrategy[float]:
    return st.floats(low, high, allow_nan=False, allow_infinity=False)


def coordinate() -> st.SearchStrategy[float]:
    return floats(-WORKSPACE_M, WORKSPACE_M)


def angle() -> st.SearchStrategy[float]:
    return floats(-2 * math.pi, 2 * math.pi)


@st.composite
def poses(draw: st.DrawFn) -> dict[str, Any]:
    q = draw(st.tuples(*[floats(-1, 1)] * 4).filter(lambda q: math.fsum(c * c for c in q) > 0.01))
    norm = math.sqrt(math.fsum(c * c for c in q))
    position = dict(zip("xyz", draw(st.tuples(coordinate(), coordinate(), coordinate())), strict=True))
    return {"position": position, "orientation": dict(zip("xyzw", (c / norm for c in q), strict=True))}


def sizes(draw: st.DrawFn, small: list[Any], anything: st.SearchStrategy[Any], admissible: bool) -> Any:
    """A size of the search: one small enough to be admitted, or anything within its bounds."""
    return draw(st.sampled_from(small) if admissible else anything)


@st.composite
def problems(draw: st.DrawFn, admissible: bool) -> dict[str, Any]:
    name = draw(st.sampled_from(builtin_names()))
    goal_names = [goal.name for goal in builtin_object(name).goals]
    thresholds = sorted(draw(st.tuples(floats(0, 1000), floats(0, 1000))))
    cost = draw(
        st.one_of(
            st.just({"type": "rula"}),
            st.fixed_dictionaries(
                {"type": st.just("weighted_distance")},
                optional={
                    "rest": st.lists(angle(), min_size=7, max_size=7),
                    "weights": st.lists(floats(0, 1000), min_size=7, max_size=7),
                },
            ),
        )
    )
    return {
        "object": name,
        "goals": draw(st.lists(st.one_of(st.sampled_from(goal_names), poses()), max_size=2)),
        "rationality": draw(floats(0, 1000)),
        "regrasp_penalty": draw(floats(0, 1000)),
        "cost": cost,
        "person": {
            "stature": draw(floats(0.5, 2.5)),
            "side": draw(st.sampled_from(["right", "left"])),
            "x": draw(coordinate()),
            "y": draw(coordinate()),
            "heading": draw(angle()),
        },
        "robot": {
            "x": draw(coordinate()),
            "y": draw(coordinate()),
            "heading": draw(angle()),
            "torso": draw(floats(0, 0.33)),
        },
        "human_resolution": {
            "metres": sizes(draw, [0.05, 0.1], floats(1e-3, 10), admissible),
            "radians": sizes(draw, [1.0, 2.0], floats(1e-3, 2 * math.pi), admissible),
        },
        "robot_resolution": {
            "metres": sizes(draw, [0.05, 0.1], floats(1e-3, 10), admissible),
            "radians": sizes(draw, [1.0, 2.0], floats(1e-3, 2 * math.pi), admissible),
        },
        "swivel_samples": sizes(draw, [1, 4], st.integers(1, 256), admissible),
        "clearance": draw(floats(0, 0.5)),
        "thresholds": {"great": thresholds[0], "bad": thresholds[1]},
        "seed": draw(st.integers(0, MAX_SEED)),
    }


@st.composite
def plans(draw: st.DrawFn) -> dict[str, Any]:
    admissible = draw(st.booleans()) or draw(st.booleans())  # 3 in 4 small enough to reach the planner
    counts = sizes(draw, [[1, 1, 1], [1, 1, 2]], st.lists(st.integers(1, 50), min_size=3, max_size=3), admissible)
    return {
        **draw(problems(admissible)),
        "metric": draw(st.sampled_from(["expected", "average", "feasibility"])),
        "region": {"counts": counts, "orientations": sizes(draw, [1, 4], st.integers(1, 4096), admissible)},
        "top_k": sizes(draw, [1, 3], st.integers(1, 100), admissible),  # plans in detail count in the IK solutions
    }


@st.composite
def evaluations(draw: st.DrawFn) -> dict[str, Any]:
    admissible = draw(st.booleans()) or draw(st.booleans())
    return {**draw(problems(admissible)), "world_T_object": draw(poses()), "object_T_tool": draw(poses())}


SMALL_PLAN = {
    "object": "mug",
    "region": {"counts": [1, 1, 1], "orientations": 1},
    "human_resolution": {"metres": 0.1, "radians": 2.0},
    "robot_resolution": {"metres": 0.1, "radians": 2.0},
    "top_k": 1,
}
# Small searches at the ends of every other range: always admitted, so they reach the planner.
AT_THE_ENDS = [
    {
        **SMALL_PLAN,
        "person": {"x": -10.0, "y": 10.0, "heading": 2 * math.pi, "stature": 0.5, "side": "left"},
        "robot": {"x": 10.0, "y": -10.0, "heading": -2 * math.pi, "torso": 0.33},
    },
    {
        **SMALL_PLAN,
        "rationality": 1000.0,
        "regrasp_penalty": 1000.0,
        "thresholds": {"great": 0.0, "bad": 1000.0},
        "clearance": 0.5,
        "seed": MAX_SEED,
    },
    {
        **SMALL_PLAN,
        "rationality": 0.0,
        "cost": {"type": "weighted_distance", "rest": [2 * math.pi] * 7, "weights": [1000.0] * 7},
    },
    {
        **SMALL_PLAN,
        "cost": {"type": "rula"},
        "person": {"stature": 2.5},
        "swivel_samples": 1,
        "metric": "average_pooled",
    },
    {**SMALL_PLAN, "goals": ["shelf_right_upright"], "top_k": 100, "metric": "feasibility"},
    {
        **SMALL_PLAN,
        "human_resolution": {"metres": 10.0, "radians": 2 * math.pi},
        "robot_resolution": {"metres": 10.0, "radians": 2 * math.pi},
    },
]


def test_valid_but_extreme_plans_get_a_plan_or_a_4xx_naming_the_field(transports):
    statuses: list[int] = []

    @settings(PROPERTY, max_examples=30)
    @given(plans())
    def extreme(body: dict[str, Any]) -> None:
        statuses.append(check(transports.send("plan", json.dumps(body).encode())))

    for body in AT_THE_ENDS:
        extreme = example(body)(extreme)
    extreme()
    assert len(statuses) > len(AT_THE_ENDS) and statuses[: len(AT_THE_ENDS)] == [200] * len(AT_THE_ENDS), statuses


def test_valid_but_extreme_evaluations_get_an_answer_or_a_4xx_naming_the_field(transports):
    statuses: list[int] = []

    @settings(PROPERTY, max_examples=20)
    @given(evaluations())
    def extreme(body: dict[str, Any]) -> None:
        statuses.append(check(transports.send("evaluate", json.dumps(body).encode())))

    extreme()
    assert statuses.count(200) >= 5, statuses


@pytest.mark.parametrize("operation", ["plan", "evaluate"])
def test_requests_generated_from_the_openapi_document_never_get_a_5xx(planner, transports, operation):
    document = httpx.get(f"{planner.url}/openapi.json", timeout=30).json()
    schema = schemathesis.openapi.from_dict(document)
    statuses: list[int] = []

    @settings(PROPERTY, max_examples=40)
    @given(schema[f"/v1/{operation}"]["POST"].as_strategy())
    def generated(case: Any) -> None:
        statuses.append(check(transports.send(operation, json.dumps(case.body).encode())))

    generated()
    assert len(statuses) >= 20


def test_a_schemathesis_run_over_the_published_schema_finds_no_server_error(planner, tmp_path):
    command = [
        str(Path(sys.executable).with_name("schemathesis")),
        "run",
        f"{planner.url}/openapi.json",
        "--checks",
        "not_a_server_error",
    ]
    command += ["--max-examples", "15", "--seed", "1", "--request-timeout", "60", "--phases", "examples,fuzzing"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert result.returncode == 0, result.stdout[-4000:]
