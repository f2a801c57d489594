"""The HTTP adapter: a FastAPI app over the runtime's planning service (versioned under /v1), and its uvicorn
runner. Routes decode, call `service.runtime.service.PlanningService` and encode; admission, the time budget
and the compute pool are the runtime's, shared with the zenoh adapter.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import signal
import threading
import time
from collections.abc import AsyncIterator, Callable, Iterator, Sequence
from contextlib import AbstractAsyncContextManager, AsyncExitStack, asynccontextmanager
from importlib.metadata import version
from typing import Annotated, Any

import uvicorn
from fastapi import FastAPI, Path, Query, Request, Response
from pydantic import BaseModel
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.http.auth import require_tokens
from service.http.bodies import json_body
from service.http.errors import ApiError, error_response, install_error_handlers
from service.http.metrics import HttpMetrics
from service.runtime import models
from service.runtime.catalog import builtin_names, builtin_object, object_summaries
from service.runtime.replies import INTERNAL
from service.runtime.service import PlanningService
from service.runtime.settings import Settings
from service.wire import (
    ErrorBody,
    EvaluateRequest,
    EvaluateResponse,
    HealthStatus,
    ObjectSpec,
    ObjectSummary,
    PersonSpec,
    PlanRequest,
    PlanResponse,
    RobotSpec,
    Side,
)
from service.wire.fit import FitRequest, FitResponse

VERSION = version("handover-planner")
XML: dict[int | str, dict[str, Any]] = {200: {"content": {"application/xml": {}}, "description": "The URDF."}}
PROMETHEUS: dict[int | str, dict[str, Any]] = {
    200: {"content": {"text/plain": {}}, "description": "Prometheus text format (OpenMetrics on request)."}
}
TAGS = [
    {"name": "planning", "description": "Plan a handover, or evaluate one candidate in full."},
    {"name": "people", "description": "Fit a person's choice model to the handovers they took."},
    {"name": "objects", "description": "The built-in objects, their grasp regions and goals."},
    {"name": "models", "description": "The URDFs of the person's arm and of the PR2's arm the planner uses."},
    {"name": "operations", "description": "Liveness, load and metrics."},
]
logger = logging.getLogger("service.http")
PERSON, ROBOT = PersonSpec(), RobotSpec()  # the defaults of the URDF routes' parameters


def errors(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI entries of the error responses a route can give."""
    return {status: {"model": ErrorBody} for status in statuses}


def query(model: type[Any], field: str) -> Any:
    """A query parameter with the bounds and description of a wire model's field."""
    info = model.model_fields[field]
    bounds = {f.name: getattr(m, f.name) for m in info.metadata for f in dataclasses.fields(m)}
    return Query(description=info.description, **bounds)


def json_request(model: type[BaseModel]) -> dict[str, Any]:
    """The OpenAPI request body of a route that reads `model` itself (bounded, off the event loop)."""
    schema = {"$ref": f"#/components/schemas/{model.__name__}"}
    return {"requestBody": {"required": True, "content": {"application/json": {"schema": schema}}}}


def with_request_schemas(app: FastAPI, models: Sequence[type[BaseModel]]) -> None:
    """Add the request models' schemas to the app's OpenAPI components (the routes refer to them)."""
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            document = generate()
            components = document.setdefault("components", {}).setdefault("schemas", {})
            for model in models:
                schema = model.model_json_schema(ref_template="#/components/schemas/{model}")
                components.update(schema.pop("$defs", {}))
                components[model.__name__] = schema
            app.openapi_schema = document
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]


Companion = Callable[[PlanningService], AbstractAsyncContextManager[object]]


class Observed:
    """Pure ASGI middleware: counts every request's route, status and latency, and answers an exception that no
    handler took with the 500 body (logged). Not Starlette's BaseHTTPMiddleware, behind which a route's
    `request.is_disconnected()` never turns true, so a plan whose client hung up could not be cancelled."""

    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start, status, started = time.perf_counter(), 500, False

        async def sending(message: Message) -> None:
            nonlocal status, started
            if message["type"] == "http.response.start":
                status, started = message["status"], True
            await send(message)

        request = Request(scope)
        try:
            await self.app(scope, receive, sending)
        except Exception:
            logger.exception("internal error on %s %s", request.method, request.url.path)
            if not started:
                await error_response(request, INTERNAL.status, INTERNAL.kind, INTERNAL.details)(scope, receive, send)
        finally:
            request.app.state.metrics.observe(request, status, time.perf_counter() - start)


def create_app(settings: Settings | None = None, companions: Sequence[Companion] = ()) -> FastAPI:
    """The service's app; `settings` default to the `HANDOVER_*` environment variables. Its lifespan starts the
    planning service, then runs each companion on it (another transport, e.g. the zenoh bridge) while it serves:
    opened after any fork of a process manager, closed before the process exits."""
    settings = Settings.from_env() if settings is None else settings
    planning = PlanningService(settings)
    http_metrics = HttpMetrics(planning.telemetry.registry)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        planning.start()
        try:
            await planning.ready()  # listen once the workers are warm: warm-up counts against no request's budget
            async with AsyncExitStack() as stack:
                for companion in companions:
                    await stack.enter_async_context(companion(planning))
                yield
        finally:
            await planning.stop(settings.shutdown_grace_s)

    app = FastAPI(
        title="Handover planner",
        version=VERSION,
        description="Robot-to-human handover planning that minimises the person's expected ergonomic cost.",
        lifespan=lifespan,
        openapi_tags=TAGS,
        responses=errors(500),  # every route: an internal error answers with the error body too
        generate_unique_id_function=lambda route: route.name,  # operation ids are the routes' names
    )
    app.state.settings = settings
    app.state.metrics = http_metrics
    install_error_handlers(app)
    with_request_schemas(app, [PlanRequest, EvaluateRequest, FitRequest])

    require_tokens(app, settings.http.tokens())  # inside Observed, which counts its 401s
    app.add_middleware(Observed)

    @app.post(
        "/v1/plan",
        response_model=PlanResponse,
        responses=errors(413, 422, 503, 504),
        openapi_extra=json_request(PlanRequest),
        tags=["planning"],
    )
    async def plan(request: Request) -> Response:
        """Rank every candidate (robot grasp x handover pose) and return the best the PR2 reaches."""
        arrival = time.perf_counter()
        body = await json_body(request, PlanRequest, settings.limits)
        text = await planning.plan_json(body, arrival, disconnected=request.is_disconnected)
        return Response(text, media_type="application/json")

    @app.post(
        "/v1/evaluate",
        response_model=EvaluateResponse,
        responses=errors(413, 422, 503, 504),
        openapi_extra=json_request(EvaluateRequest),
        tags=["planning"],
    )
    async def evaluate(request: Request) -> Response:
        """Evaluate one candidate (object pose and robot grasp) in full detail."""
        arrival = time.perf_counter()
        body = await json_body(request, EvaluateRequest, settings.limits)
        text = await planning.evaluate_json(body, arrival, disconnected=request.is_disconnected)
        return Response(text, media_type="application/json")

    @app.post(
        "/v1/fit",
        response_model=FitResponse,
        responses=errors(413, 422, 503, 504),
        openapi_extra=json_request(FitRequest),
        tags=["people"],
    )
    async def fit(request: Request) -> Response:
        """Fit a person's rationality, cost weights and rest configuration to the handovers they took (send the
        model back in plan requests: `rationality`, `cost.weights`, `cost.rest`)."""
        arrival = time.perf_counter()
        body = await json_body(request, FitRequest, settings.limits)
        text = await planning.fit_json(body, arrival, disconnected=request.is_disconnected)
        return Response(text, media_type="application/json")

    @app.get("/v1/objects", tags=["objects"])
    def list_objects() -> list[ObjectSummary]:
        """The built-in objects: names, descriptions and goal names."""
        return object_summaries()

    @app.get("/v1/objects/{name}", responses=errors(404, 422), tags=["objects"])
    def get_object(name: Annotated[str, Path(description="A built-in object's name.")]) -> ObjectSpec:
        """A built-in object's full spec (geometry, TSRs in the dict form of the TSR library, goals)."""
        if name not in builtin_names():
            raise ApiError(
                404,
                "not_found",
                f"unknown object {name!r}; built-in objects: {list(builtin_names())}",
                ("path", "name"),
            )
        return builtin_object(name)

    @app.get("/v1/models/human.urdf", response_class=Response, responses={**XML, **errors(422)}, tags=["models"])
    def human_urdf(
        stature: Annotated[float, query(PersonSpec, "stature")] = PERSON.stature,
        side: Annotated[Side, query(PersonSpec, "side")] = PERSON.side,
    ) -> Response:
        """The URDF of the person's arm model."""
        return Response(models.human_urdf(PersonSpec(stature=stature, side=side)), media_type="application/xml")

    @app.get("/v1/models/pr2.urdf", response_class=Response, responses={**XML, **errors(422)}, tags=["models"])
    def pr2_urdf(
        torso: Annotated[float, query(RobotSpec, "torso")] = ROBOT.torso,
    ) -> Response:
        """The URDF of the PR2's right arm at a torso lift."""
        return Response(models.pr2_urdf(RobotSpec(torso=torso)), media_type="application/xml")

    @app.get("/healthz", tags=["operations"])
    async def healthz() -> HealthStatus:
        """Liveness and load: computations running and waiting for a worker."""
        running, waiting = planning.pool.stats()
        return HealthStatus(version=VERSION, workers=settings.compute.workers, running=running, waiting=waiting)

    @app.get("/metrics", response_class=Response, responses=PROMETHEUS, tags=["operations"])
    async def metrics(request: Request) -> Response:
        """Prometheus metrics (text format; OpenMetrics if the Accept header asks for it)."""
        body, content_type = planning.telemetry.render(request.headers.get("accept"))
        return Response(body, media_type=content_type)

    return app


class DrainingServer(uvicorn.Server):
    """uvicorn's server, except that SIGTERM or SIGINT ends the process with status 0 once it has drained
    (uvicorn re-raises the signal after its graceful shutdown, so the process would die of it)."""

    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        original = {sig: signal.signal(sig, self.handle_exit) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for sig, handler in original.items():
                signal.signal(sig, handler)


def serve(settings: Settings, companions: Sequence[Companion] = ()) -> None:
    """Run the service with uvicorn, and its companions, until SIGTERM or SIGINT: then stop accepting, let the
    requests in flight answer within `shutdown_grace_s`, close the companions, and return."""
    logging.basicConfig(level=settings.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    config = uvicorn.Config(
        create_app(settings, companions),
        host=settings.http.host,
        port=settings.http.port,
        log_level=settings.log_level,
        timeout_graceful_shutdown=max(1, round(settings.shutdown_grace_s)),
    )
    DrainingServer(config).run()
