"""Clients of the HTTP planning service, sync and async, on httpx; results are the wire schema's models.

Connection failures (refused, reset, closed before answering, connect timeout) are retried with exponential
backoff; an HTTP error status never is: it raises `ServiceError` with the status and the server's `ErrorBody`.
This module imports pydantic, httpx and `service.wire` only, never torch.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Dict, Generic, List, Literal, Optional, Type, TypeVar, Union
from urllib.parse import quote

import anyio
import httpx
from pydantic import BaseModel, TypeAdapter

from clients.errors import ServiceError
from clients.retry import RETRIED_STATUSES, Retry, retry_after
from service.wire import (
    EvaluateRequest,
    EvaluateResponse,
    HealthStatus,
    ObjectSpec,
    ObjectSummary,
    PlanRequest,
    PlanResponse,
)
from service.wire.fit import FitRequest, FitResponse

DEFAULT_URL = "http://127.0.0.1:8000"
RETRIED = (httpx.NetworkError, httpx.ConnectTimeout, httpx.RemoteProtocolError)
T = TypeVar("T")
M = TypeVar("M", bound=BaseModel)


@dataclass(frozen=True)
class Call(Generic[T]):
    """One request of the API and how to read its successful answer."""

    method: Literal["GET", "POST"]
    path: str
    parse: Callable[[httpx.Response], T]
    content: Optional[bytes] = None
    params: Optional[Dict[str, Union[str, float]]] = None

    def send(self, http: httpx.Client) -> httpx.Response:
        return http.request(self.method, self.path, content=self.content, params=self.params, headers=self.headers)

    async def asend(self, http: httpx.AsyncClient) -> httpx.Response:
        return await http.request(
            self.method, self.path, content=self.content, params=self.params, headers=self.headers
        )

    @property
    def headers(self) -> Dict[str, str]:
        return {"content-type": "application/json"} if self.content is not None else {}

    def result(self, response: httpx.Response) -> T:
        if not response.is_success:
            raise ServiceError.from_payload(response.status_code, response.content, "HTTP")
        return self.parse(response)


def model(cls: Type[M]) -> Callable[[httpx.Response], M]:
    return lambda response: cls.model_validate_json(response.content)


SUMMARIES = TypeAdapter(List[ObjectSummary])  # typing.List: run-time generics of builtins need Python 3.9


def text(response: httpx.Response) -> str:
    return response.text


def plan_call(request: PlanRequest) -> Call[PlanResponse]:
    return Call("POST", "/v1/plan", model(PlanResponse), content=request.model_dump_json().encode())


def evaluate_call(request: EvaluateRequest) -> Call[EvaluateResponse]:
    return Call("POST", "/v1/evaluate", model(EvaluateResponse), content=request.model_dump_json().encode())


def fit_call(request: FitRequest) -> Call[FitResponse]:
    return Call("POST", "/v1/fit", model(FitResponse), content=request.model_dump_json().encode())


def objects_call() -> Call[List[ObjectSummary]]:
    return Call("GET", "/v1/objects", lambda response: SUMMARIES.validate_json(response.content))


def object_call(name: str) -> Call[ObjectSpec]:
    return Call("GET", f"/v1/objects/{quote(name, safe='')}", model(ObjectSpec))


def given(**params: Union[str, float, None]) -> Dict[str, Union[str, float]]:
    """Query parameters that are set: the service's defaults (the wire's) stand for the rest."""
    return {name: value for name, value in params.items() if value is not None}


def human_urdf_call(stature: Optional[float], side: Optional[str]) -> Call[str]:
    return Call("GET", "/v1/models/human.urdf", text, params=given(stature=stature, side=side))


def pr2_urdf_call(torso: Optional[float]) -> Call[str]:
    return Call("GET", "/v1/models/pr2.urdf", text, params=given(torso=torso))


def health_call() -> Call[HealthStatus]:
    return Call("GET", "/healthz", model(HealthStatus))


def metrics_call() -> Call[str]:
    return Call("GET", "/metrics", text)


def _timeout(seconds: float) -> httpx.Timeout:
    """`seconds` to read an answer (a plan may take the server's whole time budget), 5 s at most to connect."""
    return httpx.Timeout(seconds, connect=min(5.0, seconds))


def bearer(token: Optional[str]) -> Dict[str, str]:
    """The header that authenticates every request with `token` (a service with authentication on answers 401,
    a ServiceError, to a request without an accepted one)."""
    return {} if token is None else {"authorization": f"Bearer {token}"}


class HandoverClient:
    """A blocking client: `with HandoverClient(url) as client: client.plan(PlanRequest(object="mug"))`; `token`:
    the bearer token of a service with authentication on."""

    def __init__(
        self,
        base_url: str = DEFAULT_URL,
        *,
        timeout_s: float = 60.0,
        retry: Retry = Retry(),
        transport: Optional[httpx.BaseTransport] = None,
        token: Optional[str] = None,
    ):
        self.retry = retry
        self.http = httpx.Client(
            base_url=base_url, timeout=_timeout(timeout_s), transport=transport, headers=bearer(token)
        )

    def send(self, call: Call[T]) -> T:
        """Send a call, retrying connection failures and load shedding (503, 429: after the planner's
        Retry-After); ServiceError for an error status."""
        for attempt in range(self.retry.retries + 1):
            try:
                response = call.send(self.http)
            except RETRIED:
                if attempt == self.retry.retries:
                    raise
                time.sleep(self.retry.delay(attempt))
                continue
            if response.status_code not in RETRIED_STATUSES or attempt == self.retry.retries:
                break
            time.sleep(self.retry.delay(attempt, retry_after(response.headers.get("retry-after"))))
        return call.result(response)

    def plan(self, request: PlanRequest) -> PlanResponse:
        """POST /v1/plan: the ranked plans."""
        return self.send(plan_call(request))

    def evaluate(self, request: EvaluateRequest) -> EvaluateResponse:
        """POST /v1/evaluate: one candidate in full detail."""
        return self.send(evaluate_call(request))

    def fit(self, request: FitRequest) -> FitResponse:
        """POST /v1/fit: a person's choice model fitted to observed handovers."""
        return self.send(fit_call(request))

    def objects(self) -> List[ObjectSummary]:
        """GET /v1/objects: the built-in objects."""
        return self.send(objects_call())

    def object_spec(self, name: str) -> ObjectSpec:
        """GET /v1/objects/{name}: a built-in object's spec (ServiceError 404 if unknown)."""
        return self.send(object_call(name))

    def human_urdf(self, stature: Optional[float] = None, side: Optional[str] = None) -> str:
        """GET /v1/models/human.urdf (the service's default person where not given)."""
        return self.send(human_urdf_call(stature, side))

    def pr2_urdf(self, torso: Optional[float] = None) -> str:
        """GET /v1/models/pr2.urdf (the service's default torso lift where not given)."""
        return self.send(pr2_urdf_call(torso))

    def health(self) -> HealthStatus:
        """GET /healthz."""
        return self.send(health_call())

    def metrics(self) -> str:
        """GET /metrics: the Prometheus text."""
        return self.send(metrics_call())

    def close(self) -> None:
        self.http.close()

    def __enter__(self) -> HandoverClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class AsyncHandoverClient:
    """The same methods as `HandoverClient`, awaitable: `async with AsyncHandoverClient(url) as client: ...`."""

    def __init__(
        self,
        base_url: str = DEFAULT_URL,
        *,
        timeout_s: float = 60.0,
        retry: Retry = Retry(),
        transport: Optional[httpx.AsyncBaseTransport] = None,
        token: Optional[str] = None,
    ):
        self.retry = retry
        self.http = httpx.AsyncClient(
            base_url=base_url, timeout=_timeout(timeout_s), transport=transport, headers=bearer(token)
        )

    async def send(self, call: Call[T]) -> T:
        for attempt in range(self.retry.retries + 1):
            try:
                response = await call.asend(self.http)
            except RETRIED:
                if attempt == self.retry.retries:
                    raise
                await anyio.sleep(self.retry.delay(attempt))
                continue
            if response.status_code not in RETRIED_STATUSES or attempt == self.retry.retries:
                break
            await anyio.sleep(self.retry.delay(attempt, retry_after(response.headers.get("retry-after"))))
        return call.result(response)

    async def plan(self, request: PlanRequest) -> PlanResponse:
        return await self.send(plan_call(request))

    async def evaluate(self, request: EvaluateRequest) -> EvaluateResponse:
        return await self.send(evaluate_call(request))

    async def fit(self, request: FitRequest) -> FitResponse:
        return await self.send(fit_call(request))

    async def objects(self) -> List[ObjectSummary]:
        return await self.send(objects_call())

    async def object_spec(self, name: str) -> ObjectSpec:
        return await self.send(object_call(name))

    async def human_urdf(self, stature: Optional[float] = None, side: Optional[str] = None) -> str:
        return await self.send(human_urdf_call(stature, side))

    async def pr2_urdf(self, torso: Optional[float] = None) -> str:
        return await self.send(pr2_urdf_call(torso))

    async def health(self) -> HealthStatus:
        return await self.send(health_call())

    async def metrics(self) -> str:
        return await self.send(metrics_call())

    async def aclose(self) -> None:
        await self.http.aclose()

    async def __aenter__(self) -> AsyncHandoverClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()
