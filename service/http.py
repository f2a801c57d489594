"""The HTTP adapter: a FastAPI app over `service.api` (versioned under /v1), and its uvicorn runner.

Plans and evaluations run on at most `settings.workers` threads off the event loop, so that /healthz and
/metrics answer while they run. A request is admitted only if its search is within the limits (413), and a
plan must answer within the time budget counted from its arrival, queueing included (504).
"""

from __future__ import annotations

import logging
import time
from collections.abc import AsyncIterator, Awaitable, Callable
from contextlib import asynccontextmanager
from importlib.metadata import version
from typing import Annotated, Any, Literal, TypeVar

import anyio
import torch
import uvicorn
from fastapi import FastAPI, Query, Request, Response

from kinematics import HumanArm, PR2Arm
from kinematics.pr2 import TORSO_TRAVEL
from service import api
from service.catalog import object_summaries
from service.errors import INTERNAL
from service.http_errors import ApiError, error_response, install_error_handlers
from service.limits import check_limits, search_size
from service.objects import builtin_names, builtin_object
from service.schema import (
    ErrorBody,
    EvaluateRequest,
    EvaluateResponse,
    HealthStatus,
    ObjectSpec,
    ObjectSummary,
    PlanRequest,
    PlanResponse,
    ProblemSpec,
    RegionSpec,
)
from service.settings import Settings
from service.telemetry import Telemetry
from service.zenoh_settings import ZenohSettings

T = TypeVar("T")
VERSION = version("handover-planner")
ONE_POSE = RegionSpec(counts=(1, 1, 1), orientations=1)
XML: dict[int | str, dict[str, Any]] = {200: {"content": {"application/xml": {}}, "description": "The URDF."}}
logger = logging.getLogger("service.http")


def errors(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI entries of the error responses a route can give."""
    return {status: {"model": ErrorBody} for status in statuses}


class ComputePool:
    """Runs planner calls on at most `size` worker threads, off the event loop, each with `torch_threads`
    intra-op threads (OpenMP's thread count is per calling thread, so each job sets it)."""

    def __init__(self, size: int, torch_threads: int, telemetry: Telemetry):
        self.size = size
        self.torch_threads = torch_threads
        self.telemetry = telemetry
        self.limiter: anyio.CapacityLimiter | None = None

    def start(self) -> None:
        self.limiter = anyio.CapacityLimiter(self.size)

    def stats(self) -> tuple[int, int]:
        """(running, waiting for a worker)."""
        if self.limiter is None:
            return 0, 0
        statistics = self.limiter.statistics()
        return statistics.borrowed_tokens, statistics.tasks_waiting

    async def run(self, job: Callable[[], T], deadline: float) -> T:
        """`job()` on a worker; PlanningTimeoutError if the deadline passes before a worker is free."""

        def timed() -> T:
            if time.perf_counter() > deadline:
                raise api.PlanningTimeoutError("the request waited for a free worker past its time budget")
            torch.set_num_threads(self.torch_threads)
            return job()

        with self.telemetry.computations.track_inprogress():
            return await anyio.to_thread.run_sync(timed, limiter=self.limiter)


def admit(spec: ProblemSpec, region: RegionSpec, settings: Settings) -> None:
    """RequestError for an unknown object, LimitError for a search over the limits (arithmetic only)."""
    obj = spec.object if isinstance(spec.object, ObjectSpec) else api.resolve_object(spec).spec
    check_limits(search_size(spec, obj, region), settings)


def create_app(settings: Settings | None = None, zenoh_settings: ZenohSettings | None = None) -> FastAPI:
    """The service's app; `settings` default to the `HANDOVER_*` environment variables. With `zenoh_settings`
    enabled, its lifespan also runs the zenoh bridge (`service.zenoh_bridge`) on the same compute pool."""
    settings = Settings.from_env() if settings is None else settings
    telemetry = Telemetry()
    pool = ComputePool(settings.workers, settings.intra_op_threads(), telemetry)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        pool.start()
        if zenoh_settings is None or not zenoh_settings.enabled:
            yield
            return
        from service.zenoh_bridge import ZenohBridge  # it imports this module; zenoh is opened only here

        async with ZenohBridge(settings, zenoh_settings, pool, telemetry):
            yield

    app = FastAPI(
        title="Handover planner",
        version=VERSION,
        description="Robot-to-human handover planning that minimises the person's expected ergonomic cost.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.telemetry = telemetry
    install_error_handlers(app)

    @app.middleware("http")
    async def observe(request: Request, call_next: Callable[[Request], Awaitable[Response]]) -> Response:
        start = time.perf_counter()
        try:
            response = await call_next(request)
        except Exception:
            logger.exception("internal error on %s %s", request.method, request.url.path)
            response = error_response(request, INTERNAL.status, INTERNAL.kind, INTERNAL.details)
        telemetry.observe(request, response.status_code, time.perf_counter() - start)
        return response

    @app.post("/v1/plan", responses=errors(413, 422, 504))
    async def plan(body: PlanRequest) -> PlanResponse:
        """Rank every candidate (robot grasp x handover pose) and return the best the PR2 reaches."""
        deadline = time.perf_counter() + settings.plan_time_budget_s
        admit(body, body.region, settings)
        response = await pool.run(lambda: api.run_plan(body, deadline), deadline)
        telemetry.candidates.inc(response.candidates)
        return response

    @app.post("/v1/evaluate", responses=errors(413, 422, 504))
    async def evaluate(body: EvaluateRequest) -> EvaluateResponse:
        """Evaluate one candidate (object pose and robot grasp) in full detail."""
        deadline = time.perf_counter() + settings.plan_time_budget_s
        admit(body, ONE_POSE, settings)
        return await pool.run(lambda: api.run_evaluate(body), deadline)

    @app.get("/v1/objects")
    def objects() -> list[ObjectSummary]:
        """The built-in objects: names, descriptions and goal names."""
        return object_summaries()

    @app.get("/v1/objects/{name}", responses=errors(404))
    def object_spec(name: str) -> ObjectSpec:
        """A built-in object's full spec (geometry, TSRs in the dict form of the TSR library, goals)."""
        if name not in builtin_names():
            raise ApiError(
                404, "not_found", f"unknown object {name!r}; built-in objects: {builtin_names()}", ("path", "name")
            )
        return builtin_object(name).spec

    @app.get("/v1/models/human.urdf", response_class=Response, responses={**XML, **errors(422)})
    def human_urdf(
        stature: Annotated[float, Query(ge=0.5, le=2.5, allow_inf_nan=False, description="metres")] = 1.75,
        side: Annotated[Literal["right", "left"], Query(description="which arm")] = "right",
    ) -> Response:
        """The URDF of the person's arm model."""
        return Response(HumanArm(stature=stature, side=side).urdf, media_type="application/xml")

    @app.get("/v1/models/pr2.urdf", response_class=Response, responses={**XML, **errors(422)})
    def pr2_urdf(
        torso: Annotated[
            float, Query(ge=TORSO_TRAVEL[0], le=TORSO_TRAVEL[1], allow_inf_nan=False, description="torso lift, metres")
        ] = 0.2,
    ) -> Response:
        """The URDF of the PR2's right arm at a torso lift."""
        return Response(PR2Arm(torso=torso).urdf, media_type="application/xml")

    @app.get("/healthz")
    async def healthz() -> HealthStatus:
        """Liveness and load: computations running and waiting for a worker."""
        running, waiting = pool.stats()
        return HealthStatus(version=VERSION, workers=settings.workers, running=running, waiting=waiting)

    @app.get("/metrics", response_class=Response)
    async def metrics(request: Request) -> Response:
        """Prometheus metrics (text format; OpenMetrics if the Accept header asks for it)."""
        body, content_type = telemetry.render(request.headers.get("accept"))
        return Response(body, media_type=content_type)

    return app


def serve(settings: Settings, zenoh_settings: ZenohSettings | None = None) -> None:
    """Run the service with uvicorn (and zenoh, if enabled) until interrupted."""
    logging.basicConfig(level=settings.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    app = create_app(settings, zenoh_settings)
    uvicorn.run(app, host=settings.host, port=settings.port, log_level=settings.log_level)
