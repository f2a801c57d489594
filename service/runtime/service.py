"""The planning service, transport-neutral: admission, time budget from arrival, the compute pool (worker
processes) and the runtime's telemetry. The HTTP and zenoh adapters only decode, call it, and encode.

Each call has two forms: `plan` / `evaluate` give the response model; `plan_json` / `evaluate_json` give its
JSON text, serialised in the worker, which an adapter sends as it is (no validation or serialisation on the API
process's event loop). Both take `disconnected`, an async callable (HTTP: `request.is_disconnected`) asked
while the job waits or runs: once it says True the job is dropped or stopped and the call raises
CancelledRequestError.
"""

from __future__ import annotations

from typing import Any

from service.runtime.admission import ONE_POSE, admit
from service.runtime.fitting import admit_fit, run_fit
from service.runtime.planning import run_evaluate, run_plan
from service.runtime.pool import ComputePool, Disconnected
from service.runtime.settings import Settings
from service.runtime.telemetry import Telemetry
from service.wire import EvaluateRequest, EvaluateResponse, PlanRequest, PlanResponse
from service.wire.fit import FitRequest, FitResponse

# A tiny plan each worker computes once before it takes jobs: the first plan of a process pays ~1 s of set-up.
WARM_UP = PlanRequest.model_validate(
    {
        "object": "mug",
        "region": {"counts": [1, 1, 1], "orientations": 1},
        "human_resolution": {"metres": 0.05, "radians": 1.0},
        "top_k": 1,
    }
)


def warm_up() -> None:
    """In a worker: the first plan's set-up, before any request pays it."""
    run_plan(WARM_UP)


# Jobs, run in a worker as `job(deadline, ...)`. The planner function travels by reference (pickled as its
# module and name), so the worker runs the one the caller named.


def plan_job(deadline: float, run: Any, request: PlanRequest, as_json: bool) -> tuple[PlanResponse | str, int]:
    response: PlanResponse = run(request, deadline=deadline)
    return (response.model_dump_json() if as_json else response), response.candidates


def evaluate_job(deadline: float, run: Any, request: EvaluateRequest, as_json: bool) -> EvaluateResponse | str:
    response: EvaluateResponse = run(request, deadline=deadline)
    return response.model_dump_json() if as_json else response


def fit_job(deadline: float, run: Any, request: FitRequest, as_json: bool) -> FitResponse | str:
    response: FitResponse = run(request, deadline=deadline)
    return response.model_dump_json() if as_json else response


class PlanningService:
    """Plans and evaluations of one server process; `start` it on the event loop that serves, `stop` it there."""

    def __init__(self, settings: Settings):
        self.settings = settings
        self.telemetry = Telemetry()
        compute = settings.compute
        self.pool = ComputePool(
            compute.workers,
            compute.intra_op_threads(),
            self.telemetry,
            max_queue=compute.queue_limit(),
            cancel_grace_s=compute.cancel_grace_s,
            max_rss_mb=compute.worker_max_rss_mb,
            retry_after_s=compute.retry_after_s,
            warm_up=warm_up,
        )

    def start(self) -> None:
        """Start the workers; returns at once (they warm up in their own processes; requests wait meanwhile)."""
        self.pool.start()

    async def ready(self, timeout_s: float = 120) -> None:
        """Until every worker is warm."""
        await self.pool.wait_ready(timeout_s)

    async def stop(self, grace_s: float) -> None:
        """Refuse new requests (ShuttingDownError, 503), let the accepted ones finish within `grace_s`, then end
        the workers."""
        await self.pool.stop(grace_s)

    def deadline(self, arrival: float) -> float:
        """The `time.perf_counter()` value by which a request arrived at `arrival` must be answered."""
        return arrival + self.settings.compute.plan_time_budget_s

    async def plan(
        self, request: PlanRequest, arrival: float, disconnected: Disconnected | None = None
    ) -> PlanResponse:
        """RequestError, LimitError, PlanningError, PlanningTimeoutError, OverloadedError, ShuttingDownError,
        CancelledRequestError or WorkerLostError, or the response."""
        response = await self._plan(request, arrival, disconnected, as_json=False)
        assert isinstance(response, PlanResponse)
        return response

    async def plan_json(self, request: PlanRequest, arrival: float, disconnected: Disconnected | None = None) -> str:
        """As `plan`, the response's JSON text."""
        response = await self._plan(request, arrival, disconnected, as_json=True)
        assert isinstance(response, str)
        return response

    async def evaluate(
        self, request: EvaluateRequest, arrival: float, disconnected: Disconnected | None = None
    ) -> EvaluateResponse:
        """As `plan`, for one candidate."""
        response = await self._evaluate(request, arrival, disconnected, as_json=False)
        assert isinstance(response, EvaluateResponse)
        return response

    async def evaluate_json(
        self, request: EvaluateRequest, arrival: float, disconnected: Disconnected | None = None
    ) -> str:
        """As `evaluate`, the response's JSON text."""
        response = await self._evaluate(request, arrival, disconnected, as_json=True)
        assert isinstance(response, str)
        return response

    async def _plan(
        self, request: PlanRequest, arrival: float, disconnected: Disconnected | None, as_json: bool
    ) -> PlanResponse | str:
        deadline = self.deadline(arrival)
        admit(request, request.region, self.settings.limits)
        response, candidates = await self.pool.run(
            plan_job, run_plan, request, as_json, deadline=deadline, disconnected=disconnected
        )
        self.telemetry.candidates.inc(candidates)
        return response

    async def _evaluate(
        self, request: EvaluateRequest, arrival: float, disconnected: Disconnected | None, as_json: bool
    ) -> EvaluateResponse | str:
        deadline = self.deadline(arrival)
        admit(request, ONE_POSE, self.settings.limits)
        return await self.pool.run(
            evaluate_job, run_evaluate, request, as_json, deadline=deadline, disconnected=disconnected
        )

    async def fit(self, request: FitRequest, arrival: float, disconnected: Disconnected | None = None) -> FitResponse:
        """As `plan`, a person's model fitted to observed handovers (`service.runtime.fitting`)."""
        response = await self._fit(request, arrival, disconnected, as_json=False)
        assert isinstance(response, FitResponse)
        return response

    async def fit_json(self, request: FitRequest, arrival: float, disconnected: Disconnected | None = None) -> str:
        """As `fit`, the response's JSON text."""
        response = await self._fit(request, arrival, disconnected, as_json=True)
        assert isinstance(response, str)
        return response

    async def _fit(
        self, request: FitRequest, arrival: float, disconnected: Disconnected | None, as_json: bool
    ) -> FitResponse | str:
        deadline = self.deadline(arrival)
        admit_fit(request, self.settings.limits)
        return await self.pool.run(fit_job, run_fit, request, as_json, deadline=deadline, disconnected=disconnected)
