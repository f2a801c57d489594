"""The HTTP service, against a real uvicorn server: routes, error bodies, limits, budget, pool, metrics."""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from prometheus_client.parser import text_string_to_metric_families

from service.runtime import planning
from service.runtime import service as runtime_service
from service.runtime.catalog import builtin_object
from service.runtime.settings import Settings
from service.wire import EvaluateRequest, EvaluateResponse, PlanRequest
from service.wire.fit import FitRequest, FitResponse, personalised
from tests.live import TINY_PLAN, LiveServer

UNIT = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


@pytest.fixture(scope="module")
def server() -> Iterator[LiveServer]:
    with LiveServer() as live:
        yield live


@pytest.fixture()
def http(server: LiveServer) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=server.url, timeout=30) as client:
        yield client


def assert_serving(http: httpx.Client) -> None:
    response = http.get("/healthz")
    assert response.status_code == 200 and response.json()["status"] == "ok"


def only_error(response: httpx.Response, status: int) -> dict[str, Any]:
    """The response's one error detail, after checking the status and the body's shape."""
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == "application/json"
    body = response.json()
    assert set(body) == {"detail"} and all(set(d) == {"loc", "msg", "type"} for d in body["detail"])
    assert len(body["detail"]) == 1, body
    assert "Traceback" not in response.text
    return body["detail"][0]


def mug_with_bad_bounds() -> dict[str, Any]:
    spec = builtin_object("mug").model_dump(mode="json")
    spec["human_grasps"][0]["Bw"][2] = [0.05, 0.01]  # z: min above max
    return spec


def post_json(http: httpx.Client, path: str, text: str) -> httpx.Response:
    return http.post(path, content=text, headers={"content-type": "application/json"})


BAD_PLANS = {
    "malformed JSON": ('{"object": "mug", ', ["body"], "invalid JSON at character"),
    "NaN": (
        '{"object": "mug", "goals": [{"position": {"x": NaN, "y": 0, "z": 1}}]}',
        ["body"],
        "NaN is not a JSON number",
    ),
    "extra field": ('{"object": "mug", "regoin": {}}', ["body", "regoin"], "Extra inputs are not permitted"),
    "JSON not an object": ("[1, 2]", ["body"], "expected a JSON object as the body, got an array"),
}
BAD_PLAN_FIELDS: dict[str, tuple[dict[str, Any], list[str | int], str]] = {
    "non-unit quaternion": (
        {"goals": [{"position": {"x": 0.4, "y": 0, "z": 1}, "orientation": {"x": 0.5, "y": 0.5, "z": 0.5, "w": 1.0}}]},
        ["body", "goals", 0, "orientation"],
        "quaternion norm is 1.32",
    ),
    "unknown object": ({"object": "cup"}, ["body", "object"], "unknown object 'cup'"),
    "unknown goal": ({"goals": ["shelf_right_upright", "moon"]}, ["body", "goals", 1], "has no goal 'moon'"),
    "TSR min above max": ({"object": mug_with_bad_bounds()}, ["body", "object", "human_grasps", 0, "Bw"], "above max"),
    "missing field": ({"goals": [{"orientation": UNIT}]}, ["body", "goals", 0, "position"], "Field required"),
    "out of range": ({"region": {"counts": [1, 1, 0]}}, ["body", "region", "counts", 2], "greater than or equal to 1"),
    "goal out of reach": ({"goals": [{"position": {"x": 5.0, "y": 0, "z": 1}}]}, ["body"], "out of the person's reach"),
}


@pytest.mark.parametrize("case", BAD_PLANS)
def test_malformed_bodies_give_422_with_the_field_path_and_the_server_goes_on(http, case):
    text, loc, message = BAD_PLANS[case]
    detail = only_error(post_json(http, "/v1/plan", text), 422)
    assert detail["loc"] == loc and message in detail["msg"], detail
    assert_serving(http)


@pytest.mark.parametrize("case", BAD_PLAN_FIELDS)
def test_bad_requests_give_422_with_the_field_path_and_the_server_goes_on(http, case):
    fields, loc, message = BAD_PLAN_FIELDS[case]
    detail = only_error(http.post("/v1/plan", json={**TINY_PLAN, **fields}), 422)
    assert detail["loc"] == loc and message in detail["msg"], detail
    assert_serving(http)


def test_a_body_without_json_content_type_is_refused_saying_so(http):
    detail = only_error(http.post("/v1/plan", content=b'{"object": "mug"}'), 422)
    assert detail["loc"] == ["body"] and "content-type: application/json" in detail["msg"]


def test_plan_and_evaluate_answer_with_the_wire_models(http):
    plan = http.post("/v1/plan", json={**TINY_PLAN, "goals": ["shelf_right_upright"]})
    assert plan.status_code == 200, plan.text
    body = plan.json()
    assert body["object"] == "mug" and len(body["plans"]) == 1 and body["candidates"] == 8 * body["robot_grasps"]
    best = body["plans"][0]
    request = {
        **{k: v for k, v in TINY_PLAN.items() if k not in ("region", "top_k")},
        "goals": ["shelf_right_upright"],
        "world_T_object": best["world_T_object"],
        "object_T_tool": best["object_T_tool"],
    }
    evaluation = http.post("/v1/evaluate", json=request)
    assert evaluation.status_code == 200, evaluation.text
    detail = evaluation.json()
    assert detail["plan"]["scores"]["expected_cost"] == pytest.approx(best["scores"]["expected_cost"], rel=1e-4)
    assert detail["handover_configurations"] and detail["goal_configurations"]


def test_a_fit_answers_with_the_model_and_a_plan_for_it_says_it_planned_for_it(http):
    """Observations from the plans the service gave: the fit uses them all, and a plan request carrying the
    fitted model answers with that model."""
    plans = http.post("/v1/plan", json={**TINY_PLAN, "top_k": 3}).json()["plans"]
    observations = [
        {
            "object": "mug",
            "world_T_object": p["world_T_object"],
            "object_T_tool": p["object_T_tool"],
            "grasp": p["grasp_distribution"][0]["grasp"],
            "q": p["most_probable"]["q"],
        }
        for p in plans
    ]
    resolution = TINY_PLAN["human_resolution"]
    answer = http.post("/v1/fit", json={"observations": observations, "human_resolution": resolution})
    assert answer.status_code == 200, answer.text
    fitted = FitResponse.model_validate(answer.json())
    assert fitted.observations == len(plans) and fitted.converged and fitted.log_likelihood < 0
    assert all(e > 0 for e in [fitted.standard_errors.rationality, *fitted.standard_errors.rest])
    request = personalised(PlanRequest.model_validate(TINY_PLAN), fitted.model)
    planned = http.post("/v1/plan", content=request.model_dump_json(), headers={"content-type": "application/json"})
    assert planned.json()["person_model"] == fitted.model.model_dump()


def test_evaluate_errors_name_the_field(http):
    pose = {"position": {"x": 0.4, "y": -0.1, "z": 1.2}}
    detail = only_error(http.post("/v1/evaluate", json={"object": "mug", "world_T_object": pose}), 422)
    assert detail["loc"] == ["body", "object_T_tool"] and detail["type"] == "missing"


def test_objects_list_and_spec_with_tsrs_in_dict_form(http):
    listed = http.get("/v1/objects").json()
    assert [o["name"] for o in listed] == ["glass", "mug", "pitcher", "plate"]
    mug = next(o for o in listed if o["name"] == "mug")
    assert "shelf_right_upright" in mug["goals"] and mug["description"]
    spec = http.get("/v1/objects/mug").json()
    tsr = spec["human_grasps"][0]
    assert {"T0_w", "Tw_e", "Bw", "name"} <= set(tsr) and len(tsr["Bw"]) == 6 and len(tsr["T0_w"]) == 4
    assert spec == builtin_object("mug").model_dump(mode="json")


def test_unknown_object_and_route_give_404(http):
    detail = only_error(http.get("/v1/objects/cup"), 404)
    assert detail["loc"] == ["path", "name"] and "built-in objects" in detail["msg"]
    assert only_error(http.get("/v1/nothing"), 404)["loc"] == ["path"]
    assert only_error(http.delete("/v1/plan"), 405)["type"] == "method_not_allowed"


def test_urdfs_are_xml_and_bad_values_name_the_parameter(http):
    human = http.get("/v1/models/human.urdf", params={"stature": 1.6, "side": "left"})
    assert human.status_code == 200 and human.headers["content-type"].startswith("application/xml")
    assert 'name="human_left_arm"' in human.text
    pr2 = http.get("/v1/models/pr2.urdf", params={"torso": 0.1})
    assert pr2.status_code == 200 and "r_gripper_tool_frame" in pr2.text
    for path, params, name in [
        ("/v1/models/human.urdf", {"stature": 3}, "stature"),
        ("/v1/models/human.urdf", {"stature": "nan"}, "stature"),
        ("/v1/models/human.urdf", {"side": "up"}, "side"),
        ("/v1/models/pr2.urdf", {"torso": 0.5}, "torso"),
    ]:
        assert only_error(http.get(path, params=params), 422)["loc"] == ["query", name]
    assert_serving(http)


def test_searches_over_the_limits_give_413_naming_the_limit_at_once(http):
    start = time.perf_counter()
    poses = only_error(http.post("/v1/plan", json={**TINY_PLAN, "region": {"counts": [50, 50, 50]}}), 413)
    assert (
        "candidates" in poses["msg"] and "500,000" in poses["msg"] and "HANDOVER_LIMITS_MAX_CANDIDATES" in poses["msg"]
    )
    assert "4,000,000 handover poses" in poses["msg"]
    fine = {**TINY_PLAN, "human_resolution": {"metres": 1e-3, "radians": 1e-3}}  # the finest grid
    targets = only_error(http.post("/v1/plan", json=fine), 413)
    assert "human IK targets" in targets["msg"] and "2,000,000" in targets["msg"]
    evaluation = {"object": "mug", "human_resolution": fine["human_resolution"]}
    pose = {"position": {"x": 0.4, "y": -0.1, "z": 1.2}}
    evaluated = http.post("/v1/evaluate", json={**evaluation, "world_T_object": pose, "object_T_tool": pose})
    assert "HANDOVER_LIMITS_MAX_HUMAN_IK_TARGETS" in only_error(evaluated, 413)["msg"]
    assert time.perf_counter() - start < 2.0  # counted, not built
    assert_serving(http)


def test_a_plan_past_the_time_budget_gives_504():
    with LiveServer(Settings(compute={"plan_time_budget_s": 0.001})) as live, httpx.Client(base_url=live.url) as http:
        detail = only_error(http.post("/v1/plan", json=TINY_PLAN), 504)
        assert detail["type"] == "timeout" and "time budget" in detail["msg"] and "0.001 s" in detail["msg"]
        assert_serving(http)


def broken(request: Any, deadline: float | None = None) -> Any:
    """A planner with a bug (module level: the worker process runs it by reference)."""
    raise RuntimeError("secret internals")


def slow_evaluate(request: EvaluateRequest, deadline: float | None = None) -> EvaluateResponse:
    """An evaluation that holds its worker for 1.3 s, past a 1 s budget (the test gives the pool a cancel grace
    long enough that the job is not killed for it, however loaded the machine)."""
    time.sleep(1.3)
    return planning.run_evaluate(request)


def test_an_internal_error_is_logged_not_shown(http, monkeypatch, caplog):
    monkeypatch.setattr(runtime_service, "run_plan", broken)
    with caplog.at_level(logging.ERROR, logger="service.http"):
        response = http.post("/v1/plan", json=TINY_PLAN)
    detail = only_error(response, 500)
    assert detail == {"loc": [], "msg": "internal server error (logged by the server)", "type": "internal_error"}
    assert "secret" not in response.text
    assert any("secret internals" in (r.exc_text or "") for r in caplog.records)
    monkeypatch.undo()
    assert http.post("/v1/plan", json=TINY_PLAN).status_code == 200


def test_healthz_answers_while_plans_run():
    busy = {**TINY_PLAN, "region": {"counts": [2, 2, 2], "orientations": 16}, "top_k": 3}
    with LiveServer(Settings(compute={"workers": 1})) as live, httpx.Client(base_url=live.url, timeout=30) as http:
        statuses: list[int] = []

        def post() -> None:
            with httpx.Client(base_url=live.url, timeout=60) as own:
                statuses.append(own.post("/v1/plan", json=busy).status_code)

        threads = [threading.Thread(target=post) for _ in range(3)]
        for thread in threads:
            thread.start()
        seen = []
        while any(t.is_alive() for t in threads):
            start = time.perf_counter()
            health = http.get("/healthz").json()
            seen.append((health["running"], health["waiting"], time.perf_counter() - start))
            time.sleep(0.02)
        for thread in threads:
            thread.join()
    assert statuses == [200, 200, 200]
    busy_answers = [latency for running, waiting, latency in seen if running == 1 and waiting >= 1]
    assert busy_answers, seen  # seen with one plan on the only worker and more queued
    assert max(busy_answers) < 0.5


def family(text: str, name: str) -> dict[tuple[tuple[str, str], ...], float]:
    """Samples of one metric family, keyed by their sorted labels."""
    for metric in text_string_to_metric_families(text):
        if metric.name == name:
            return {tuple(sorted(s.labels.items())): s.value for s in metric.samples if s.name.endswith("_total")}
    raise AssertionError(f"no metric {name}")


def test_metrics_count_requests_errors_latency_and_candidates():
    with LiveServer() as live, httpx.Client(base_url=live.url, timeout=30) as http:
        candidates = sum(http.post("/v1/plan", json=TINY_PLAN).json()["candidates"] for _ in range(2))
        http.post("/v1/plan", json={**TINY_PLAN, "object": "cup"})
        http.get("/v1/objects/cup")
        response = http.get("/metrics")
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/plain")
    text = response.text
    requests = family(text, "handover_http_requests")
    assert requests[(("method", "POST"), ("route", "/v1/plan"), ("status", "200"))] == 2
    assert requests[(("method", "POST"), ("route", "/v1/plan"), ("status", "422"))] == 1
    assert requests[(("method", "GET"), ("route", "/v1/objects/{name}"), ("status", "404"))] == 1
    errors = family(text, "handover_http_errors")
    assert errors == {
        (("kind", "unknown_name"), ("route", "/v1/plan")): 1,
        (("kind", "not_found"), ("route", "/v1/objects/{name}")): 1,
    }
    assert family(text, "handover_candidates_scored") == {(): candidates}
    count = 'handover_http_request_duration_seconds_count{method="POST",route="/v1/plan"} 3.0'
    assert count in text


def test_metrics_labels_stay_bounded_whatever_methods_and_paths_clients_send():
    with LiveServer() as live, httpx.Client(base_url=live.url, timeout=30) as http:
        for n in range(300):
            http.request(f"MADEUP{n}", "/v1/plan")
            http.get(f"/no/such/path/{n}")
        http.get("/openapi.json")
        http.get("/docs")
        http.delete("/v1/plan")
        text = http.get("/metrics").text
    requests = family(text, "handover_http_requests")
    assert {dict(labels)["method"] for labels in requests} <= {"GET", "POST", "DELETE", "OTHER"}
    assert requests[(("method", "OTHER"), ("route", "/v1/plan"), ("status", "405"))] == 300
    assert requests[(("method", "GET"), ("route", "<unmatched>"), ("status", "404"))] == 300
    assert requests[(("method", "GET"), ("route", "/openapi.json"), ("status", "200"))] == 1
    assert requests[(("method", "GET"), ("route", "/docs"), ("status", "200"))] == 1
    assert requests[(("method", "DELETE"), ("route", "/v1/plan"), ("status", "405"))] == 1
    assert len(text) < 100_000


def test_openapi_docs_list_the_routes(http):
    assert http.get("/docs").status_code == 200
    paths = http.get("/openapi.json").json()["paths"]
    expected = {"/v1/plan", "/v1/evaluate", "/v1/objects", "/v1/objects/{name}", "/healthz", "/metrics"}
    assert expected | {"/v1/models/human.urdf", "/v1/models/pr2.urdf"} <= set(paths)
    assert "413" in paths["/v1/plan"]["post"]["responses"] and "504" in paths["/v1/plan"]["post"]["responses"]


def test_openapi_serves_client_generators_named_operations_tags_examples_and_the_error_body(http):
    document = http.get("/openapi.json").json()
    operations = {op["operationId"]: op for path in document["paths"].values() for op in path.values()}
    assert set(operations) == {
        "plan", "evaluate", "fit", "list_objects", "get_object", "human_urdf", "pr2_urdf", "healthz", "metrics"
    }  # fmt: skip
    assert all(op["tags"] and op["summary"] and op["description"] for op in operations.values())
    assert {tag["name"] for tag in document["tags"]} == {t for op in operations.values() for t in op["tags"]}
    error_body = {"$ref": "#/components/schemas/ErrorBody"}
    for op in operations.values():
        errors = {status: r for status, r in op["responses"].items() if status >= "400"}
        assert "500" in errors and all(
            r["content"]["application/json"]["schema"] == error_body for r in errors.values()
        )
    assert {"413", "422", "503", "504"} <= set(operations["plan"]["responses"])
    assert {"413", "422", "503", "504"} <= set(operations["fit"]["responses"])
    assert "HTTPValidationError" not in json.dumps(document)
    schemas = document["components"]["schemas"]
    for model in (PlanRequest, EvaluateRequest, FitRequest):
        examples = schemas[model.__name__]["examples"]
        assert examples and all(model.model_validate(example) for example in examples)
    undescribed = [  # every field of every request, answer and error body
        f"{name}.{field}"
        for name, schema in schemas.items()
        for field, spec in schema.get("properties", {}).items()
        if not spec.get("description")
    ]
    assert undescribed == []
    seed = schemas["PlanRequest"]["properties"]["seed"]
    assert (seed["minimum"], seed["maximum"]) == (0, 2**64 - 1)


def test_a_request_that_waits_past_the_budget_for_a_worker_gives_504(monkeypatch):
    pose = {"position": {"x": 0.4, "y": -0.1, "z": 1.2}}
    request = {"object": "mug", "human_resolution": TINY_PLAN["human_resolution"]}
    monkeypatch.setattr(runtime_service, "run_evaluate", slow_evaluate)
    compute = {"workers": 1, "plan_time_budget_s": 1.0, "cancel_grace_s": 30.0}
    with LiveServer(Settings(compute=compute)) as live:

        def post(results: list[httpx.Response]) -> None:
            with httpx.Client(base_url=live.url, timeout=30) as own:
                results.append(
                    own.post("/v1/evaluate", json={**request, "world_T_object": pose, "object_T_tool": pose})
                )

        first: list[httpx.Response] = []
        second: list[httpx.Response] = []
        threads = [threading.Thread(target=post, args=(first,)), threading.Thread(target=post, args=(second,))]
        threads[0].start()
        time.sleep(0.3)
        threads[1].start()
        for thread in threads:
            thread.join()
    assert first[0].status_code == 200
    detail = only_error(second[0], 504)
    assert "waited for a free worker" in detail["msg"] and "budget 1 s" in detail["msg"]


def test_a_body_over_the_size_limit_is_refused_at_once_while_healthz_answers():
    limits = {"max_body_bytes": 64 * 1024}
    with LiveServer(Settings(limits=limits)) as live, httpx.Client(base_url=live.url, timeout=30) as http:
        declared = b'{"object": "mug", "goals": [' + b'"a", ' * 200_000 + b'"b"]}'  # ~1 MB, Content-Length set
        start = time.perf_counter()
        detail = only_error(post_json(http, "/v1/plan", declared.decode()), 413)
        assert time.perf_counter() - start < 2.0
        assert detail["type"] == "limit_exceeded" and "HANDOVER_LIMITS_MAX_BODY_BYTES" in detail["msg"]

        def stream() -> Iterator[bytes]:  # no Content-Length: refused once the stream passes the limit
            yield b'{"object": "mug", "goals": ['
            for _ in range(10_000):
                yield b'"a", ' * 100

        latencies: list[float] = []
        answers: list[httpx.Response] = []
        upload = threading.Thread(
            target=lambda: answers.append(
                http.post("/v1/plan", content=stream(), headers={"content-type": "application/json"})
            )
        )
        upload.start()
        while upload.is_alive():
            start = time.perf_counter()
            assert_serving(http)
            latencies.append(time.perf_counter() - start)
        upload.join()
        assert only_error(answers[0], 413)["type"] == "limit_exceeded"
        assert max(latencies, default=0.0) < 1.0, latencies  # /healthz answered throughout
        assert http.post("/v1/plan", json=TINY_PLAN).status_code == 200


def counter(http: httpx.Client, name: str, **labels: str) -> float:
    """A counter's value in the server's /metrics (0 before its first count)."""
    return sum(
        sample.value
        for family in text_string_to_metric_families(http.get("/metrics").text)
        for sample in family.samples
        if sample.name == f"{name}_total" and all(sample.labels.get(k) == v for k, v in labels.items())
    )


def test_a_client_that_hangs_up_frees_its_worker_and_the_next_plan_does_not_wait():
    # About 6.5 s alone on one thread (2026-12-20, the bounded search; 1.4 billion solutions in the full search,
    # admitted by the raised limits): a plan that kept running after its client left would hold the next one up
    # for seconds, far past the 1.5 s allowed below.
    slow = {"object": "mug", "swivel_samples": 256, "region": {"counts": [4, 4, 4], "orientations": 128}, "top_k": 5}
    limits = {"max_human_ik_targets": 3_000_000, "max_ik_solutions": 2_000_000_000}
    settings = Settings(compute={"workers": 1, "torch_threads": 1}, limits=limits)
    with LiveServer(settings) as live, httpx.Client(base_url=live.url, timeout=60) as http:
        start = time.perf_counter()
        assert http.post("/v1/plan", json=TINY_PLAN).status_code == 200
        tiny_s = time.perf_counter() - start
        with pytest.raises(httpx.ReadTimeout), httpx.Client(base_url=live.url, timeout=0.5) as impatient:
            impatient.post("/v1/plan", json=slow)  # hangs up after 0.5 s, its plan running
        start = time.perf_counter()
        assert http.post("/v1/plan", json=TINY_PLAN).status_code == 200
        waited_s = time.perf_counter() - start
        assert waited_s < tiny_s + 1.5, (waited_s, tiny_s)  # the slow plan was stopped
        assert counter(http, "handover_requests_cancelled", reason="disconnected") == 1
