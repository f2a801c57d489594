"""Bearer-token authentication over a real uvicorn server: a request without an accepted token gets 401 before
its body is read and is never computed; /healthz and the API documentation stay open; the clients send a token."""

from __future__ import annotations

import asyncio
import socket
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from prometheus_client.parser import text_string_to_metric_families

from clients.http import AsyncHandoverClient, HandoverClient, ServiceError
from service.http import app as http_app
from service.runtime.service import PlanningService
from service.runtime.settings import Settings
from tests.live import TINY_PLAN, LiveServer

TOKEN, OTHER = "robot-token-0123456789", "second-token-abcdefghij"
# Each case: its headers, and whether it presents a bearer token (a wrong one) or none.
REFUSED: dict[str, tuple[dict[str, str], bool]] = {
    "no header": ({}, False),
    "a wrong token": ({"authorization": f"Bearer {TOKEN}x"}, True),
    "a prefix of the token": ({"authorization": f"Bearer {TOKEN[:-1]}"}, True),
    "another scheme": ({"authorization": f"Basic {TOKEN}"}, False),
    "an empty bearer token": ({"authorization": "Bearer"}, False),
}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    tokens = tmp_path_factory.mktemp("auth") / "tokens"
    tokens.write_text(f"# robots of the lab\n{OTHER}\n")
    settings = Settings(http={"auth_tokens": TOKEN, "auth_tokens_file": tokens}, compute={"workers": 1})
    with LiveServer(settings) as live:
        yield live


@pytest.fixture()
def calls(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Records every body read and every computation the app starts (then does them as before)."""
    seen: list[str] = []
    read, plan, evaluate = http_app.json_body, PlanningService.plan_json, PlanningService.evaluate_json

    async def reading(*args: Any, **kwargs: Any) -> Any:
        seen.append("read")
        return await read(*args, **kwargs)

    async def planning(*args: Any, **kwargs: Any) -> Any:
        seen.append("plan")
        return await plan(*args, **kwargs)

    async def evaluating(*args: Any, **kwargs: Any) -> Any:
        seen.append("evaluate")
        return await evaluate(*args, **kwargs)

    monkeypatch.setattr(http_app, "json_body", reading)
    monkeypatch.setattr(PlanningService, "plan_json", planning)
    monkeypatch.setattr(PlanningService, "evaluate_json", evaluating)
    return seen


def totals(text: str, name: str) -> dict[tuple[tuple[str, str], ...], float]:
    for family in text_string_to_metric_families(text):
        if family.name == name:
            return {tuple(sorted(s.labels.items())): s.value for s in family.samples if s.name.endswith("_total")}
    raise AssertionError(f"no metric {name}")


def test_requests_without_an_accepted_token_get_401_and_are_never_read_nor_computed(server, calls):
    evaluate = {"object": "mug", "world_T_object": {"position": {"x": 0.4, "y": 0, "z": 1}}}
    with httpx.Client(base_url=server.url, timeout=30) as http:
        for case, (headers, wrong) in REFUSED.items():
            for response in (
                http.post("/v1/plan", json=TINY_PLAN, headers=headers),
                http.post("/v1/evaluate", json=evaluate, headers=headers),
                http.get("/v1/objects/mug", headers=headers),
                http.get("/metrics", headers=headers),
                http.get("/no/such/route", headers=headers),
            ):
                assert response.status_code == 401, (case, response.text)
                assert response.headers["www-authenticate"] == ('Bearer error="invalid_token"' if wrong else "Bearer")
                (detail,) = response.json()["detail"]
                assert detail["loc"] == ["header", "authorization"] and detail["type"] == "unauthorized", case
                assert ("not one this service accepts" if wrong else "Authorization: Bearer <token>") in detail["msg"]
                assert TOKEN not in response.text
        assert calls == []
        metrics = http.get("/metrics", headers={"authorization": f"Bearer {TOKEN}"}).text
    assert calls == []
    assert sum(totals(metrics, "handover_candidates_scored").values()) == 0
    requests = totals(metrics, "handover_http_requests")
    refused = len(REFUSED)
    assert requests[(("method", "POST"), ("route", "/v1/plan"), ("status", "401"))] == refused
    assert requests[(("method", "GET"), ("route", "/metrics"), ("status", "401"))] == refused
    errors = totals(metrics, "handover_http_errors")
    assert errors[(("kind", "unauthorized"), ("route", "/v1/evaluate"))] == refused


def test_a_refusal_comes_before_the_body_is_sent(server):
    """Headers announcing a 10 MB body, none of it sent: the 401 comes at once (the server waits for no body)."""
    port = int(server.url.rsplit(":", 1)[1])
    with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
        sock.sendall(
            b"POST /v1/plan HTTP/1.1\r\nhost: 127.0.0.1\r\ncontent-type: application/json\r\n"
            b"content-length: 10000000\r\n\r\n"
        )
        answer = sock.recv(65536)
    assert answer.startswith(b"HTTP/1.1 401 "), answer[:200]


def test_an_accepted_token_is_served_and_healthz_and_the_docs_are_open(server, calls):
    with httpx.Client(base_url=server.url, timeout=60) as http:
        for token in (TOKEN, OTHER):  # from the variable and from the file
            response = http.post("/v1/plan", json=TINY_PLAN, headers={"authorization": f"bearer {token}"})
            assert response.status_code == 200 and response.json()["plans"], response.text
        assert calls == ["read", "plan", "read", "plan"]
        assert http.get("/healthz").json()["status"] == "ok"
        assert http.get("/docs").status_code == 200 and http.get("/redoc").status_code == 200
        document = http.get("/openapi.json").json()
    assert document["components"]["securitySchemes"]["bearerAuth"] == {
        "type": "http",
        "scheme": "bearer",
        "description": "A token the service accepts.",
    }
    paths = document["paths"]
    assert paths["/v1/plan"]["post"]["security"] == [{"bearerAuth": []}]
    assert paths["/v1/plan"]["post"]["responses"]["401"]["content"]["application/json"]["schema"] == {
        "$ref": "#/components/schemas/ErrorBody"
    }
    assert paths["/v1/models/pr2.urdf"]["get"]["security"] == [{"bearerAuth": []}]
    assert "security" not in paths["/healthz"]["get"] and "401" not in paths["/healthz"]["get"]["responses"]


def test_without_tokens_nothing_asks_for_one():
    document = http_app.create_app(Settings()).openapi()
    assert "securitySchemes" not in document["components"]
    assert all("security" not in op for ops in document["paths"].values() for op in ops.values())


def test_the_clients_send_their_token(server):
    with HandoverClient(server.url, token=TOKEN) as client:
        assert "mug" in [o.name for o in client.objects()]
    with HandoverClient(server.url) as client, pytest.raises(ServiceError) as refused:
        client.objects()
    assert refused.value.status_code == 401 and "HTTP 401: header.authorization: this service needs" in str(
        refused.value
    )
    with HandoverClient(server.url, token=f"{TOKEN}x") as client:
        assert client.health().status == "ok"
        with pytest.raises(ServiceError, match=r"HTTP 401: header\.authorization: the bearer token is not one"):
            client.objects()

    async def both() -> tuple[int, int]:
        async with AsyncHandoverClient(server.url, token=OTHER) as client:
            found = len(await client.objects())
        async with AsyncHandoverClient(server.url) as client:
            try:
                await client.metrics()
            except ServiceError as error:
                return found, error.status_code
        raise AssertionError("no 401")

    found, status = asyncio.run(both())
    assert found > 0 and status == 401
