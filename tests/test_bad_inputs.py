"""A catalogue of bad inputs, each sent to one planner (`handover serve --zenoh`) over HTTP, as a zenoh query and
as a published zenoh request: each gets a 4xx naming the offending field (or `["body"]` for a body that is no
JSON object), the same answer on every transport, and the planner answers the next request."""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from service.runtime.catalog import builtin_object
from service.wire.fit import FitRequest
from tests.zenoh_live import TINY_PLAN, Planner, robot

MUG = builtin_object("mug").model_dump(mode="json")
POSE = {"position": {"x": 0.4, "y": -0.1, "z": 1.2}}
EVALUATE = {"object": "mug", "world_T_object": POSE, "object_T_tool": POSE}
OFFER = FitRequest.model_json_schema()["examples"][0]["observations"][0]  # the mug's side_thumb_up is free there


def fit_of(*observations: dict[str, Any], **fields: Any) -> bytes:
    return text({"observations": list(observations), "human_resolution": {"metres": 0.05, "radians": 1.0}, **fields})


def with_bounds(row: int, bound: list[float]) -> dict[str, Any]:
    grasp = {
        **MUG["human_grasps"][0],
        "Bw": [bound if i == row else b for i, b in enumerate(MUG["human_grasps"][0]["Bw"])],
    }
    return {**TINY_PLAN, "object": {**MUG, "human_grasps": [grasp, *MUG["human_grasps"][1:]]}}


def text(document: Any) -> bytes:
    return json.dumps(document).encode()


# name: (operation, body, status, the first detail's loc, a phrase of its msg)
CATALOGUE: dict[str, tuple[str, bytes, int, list[Any], str]] = {
    "a pose at x 1e308": (
        "plan",
        text({**TINY_PLAN, "goals": [{"position": {"x": 1e308, "y": 0, "z": 1}}]}),
        422,
        ["body", "goals", 0, "position", "x"],
        "less than or equal to 10",
    ),
    "a position of 1e400 (infinite once parsed)": (
        "plan",
        b'{"object": "mug", "goals": [{"position": {"x": 1e400, "y": 0, "z": 1}}]}',
        422,
        ["body", "goals", 0, "position", "x"],
        "finite number",
    ),
    "seed 2^64": ("plan", text({**TINY_PLAN, "seed": 2**64}), 422, ["body", "seed"], "less than or equal to"),
    "seed -2^63-1": ("plan", text({**TINY_PLAN, "seed": -(2**63) - 1}), 422, ["body", "seed"], "greater than"),
    "a seed of 5,000 digits": (
        "plan",
        b'{"object": "mug", "seed": ' + b"9" * 5000 + b"}",
        422,
        ["body"],
        "digits",
    ),
    "TSR bounds of +-1e308": (
        "plan",
        text(with_bounds(0, [-1e308, 1e308])),
        422,
        ["body", "object", "human_grasps", 0, "Bw", 0, 0],
        "greater than or equal to -10",
    ),
    "a TSR roll beyond 2 pi": (
        "plan",
        text(with_bounds(3, [7.0, 8.0])),
        422,
        ["body", "object", "human_grasps", 0, "Bw"],
        "[-2 pi, 2 pi]",
    ),
    "a resolution of 5e-324": (
        "plan",
        text({**TINY_PLAN, "human_resolution": {"metres": 5e-324, "radians": 1.0}}),
        422,
        ["body", "human_resolution", "metres"],
        "greater than or equal to 0.001",
    ),
    "an evaluation with a cost rest of 1e200 and rationality 0": (
        "evaluate",
        text({**EVALUATE, "rationality": 0, "cost": {"type": "weighted_distance", "rest": [1e200] * 7}}),
        422,
        ["body", "cost", "rest", 0],
        "less than or equal to 6.28",
    ),
    "a huge person.x with a huge clearance": (
        "plan",
        text({**TINY_PLAN, "person": {"x": 1e300}, "clearance": 1e300}),
        422,
        ["body", "person", "x"],
        "less than or equal to 10",
    ),
    "a huge regrasp penalty": (
        "plan",
        text({**TINY_PLAN, "regrasp_penalty": 1e300}),
        422,
        ["body", "regrasp_penalty"],
        "less than or equal to 1000",
    ),
    "a fit whose offered candidate leaves the observed grasp infeasible": (
        "fit",
        fit_of(OFFER, {**OFFER, "grasp": "handle"}),
        422,
        ["body", "observations", 1, "grasp"],
        "leaves the person no configuration with grasp 'handle'",
    ),
    "a fit naming a grasp the object lacks": (
        "fit",
        fit_of({**OFFER, "grasp": "lid"}),
        422,
        ["body", "observations", 0, "grasp"],
        "has no human grasp 'lid'",
    ),
    "a fit of an unknown object": (
        "fit",
        fit_of(OFFER, {**OFFER, "object": "spoon"}),
        422,
        ["body", "observations", 1, "object"],
        "unknown object 'spoon'",
    ),
    "a fit with joint angles beyond the arm's limits": (
        "fit",
        fit_of({**OFFER, "q": [3.0] * 7}),
        422,
        ["body", "observations", 0, "q"],
        "outside the arm model's joint limits",
    ),
    "a fit of 201 observations": (
        "fit",
        fit_of(*[OFFER] * 201),
        422,
        ["body", "observations"],
        "at most 200",
    ),
    "a fit with a prior spread of 0": (
        "fit",
        fit_of(OFFER, prior={"rest_sd": 0}),
        422,
        ["body", "prior", "rest_sd"],
        "greater than 0",
    ),
    "JSON nested 100,000 deep": (
        "plan",
        b'{"object": ' + b"[" * 100_000 + b"]" * 100_000 + b"}",
        422,
        ["body"],
        "deeper",
    ),
    "JSON nested 40 deep": (
        "plan",
        b'{"object": "mug", "goals": ' + b"[" * 40 + b"]" * 40 + b"}",
        422,
        ["body"],
        "deeper",
    ),
    "a body that is not UTF-8": ("plan", b'{"object": "mug\xff\xfe"}', 422, ["body"], "not UTF-8"),
    "an empty body": ("plan", b"", 422, ["body"], "empty"),
    "an array": ("plan", b"[]", 422, ["body"], "got an array"),
    "null": ("plan", b"null", 422, ["body"], "got null"),
    "duplicate keys": ("plan", b'{"object": "spoon", "object": "mug"}', 422, ["body"], "duplicate key 'object'"),
    "Infinity": ("plan", b'{"object": "mug", "rationality": Infinity}', 422, ["body"], "Infinity is not"),
    "malformed JSON": ("plan", b'{"object": "mug", ', 422, ["body"], "invalid JSON at character"),
}


@pytest.fixture(scope="module")
def planner() -> Iterator[Planner]:
    planner = Planner().start()
    try:
        yield planner.wait_ready()
    finally:
        assert planner.stop()


def over_http(planner: Planner, operation: str, body: bytes) -> dict[str, Any]:
    headers = {"content-type": "application/json"}
    response = httpx.post(f"{planner.url}/v1/{operation}", content=body, headers=headers, timeout=60)
    return {"ok": response.json()} if response.is_success else {"status": response.status_code, "body": response.json()}


def test_each_bad_input_gets_a_4xx_naming_the_field_the_same_over_http_and_zenoh(planner):
    queries = [[operation, body.hex()] for operation, body, *_ in CATALOGUE.values()]
    tiny = text(TINY_PLAN).hex()
    answers = robot("raw_queries", [planner.endpoint], [*queries, ["plan", tiny]])
    plans = [body for operation, body, *_ in CATALOGUE.values() if operation == "plan"]
    published = robot("raw_published", [planner.endpoint], [*(body.hex() for body in plans), tiny])
    published_by_body = dict(zip(plans, published, strict=False))
    for (name, (operation, body, status, loc, phrase)), answer in zip(CATALOGUE.items(), answers, strict=False):
        http = over_http(planner, operation, body)
        assert http.get("status") == status, (name, http)
        detail = http["body"]["detail"][0]
        assert detail["loc"][: len(loc)] == loc and phrase in detail["msg"], (name, detail)
        assert answer == http, name
        if operation == "plan":
            assert published_by_body[body] == http, name
    assert len(answers[-1]["ok"]["plans"]) == 1 and len(published[-1]["ok"]["plans"]) == 1
    assert len(over_http(planner, "plan", text(TINY_PLAN))["ok"]["plans"]) == 1
    assert over_http(planner, "fit", fit_of(OFFER))["ok"]["observations"] == 1
