"""The planning service, transport-neutral: admission, time budget from arrival, the compute pool and the
runtime's telemetry. The HTTP and zenoh adapters only decode, call it, and encode."""

from __future__ import annotations

from service.runtime.admission import ONE_POSE, admit
from service.runtime.planning import run_evaluate, run_plan
from service.runtime.pool import ComputePool
from service.runtime.settings import Settings
from service.runtime.telemetry import Telemetry
from service.wire import EvaluateRequest, EvaluateResponse, PlanRequest, PlanResponse


class PlanningService:
    """Plans and evaluations of one server process; `start` it on the event loop that serves."""

    def __init__(self, settings: Settings):
        self.settings = settings
        self.telemetry = Telemetry()
        self.pool = ComputePool(settings.compute.workers, settings.compute.intra_op_threads(), self.telemetry)

    def start(self) -> None:
        self.pool.start()

    def deadline(self, arrival: float) -> float:
        """The `time.perf_counter()` value by which a request arrived at `arrival` must be answered."""
        return arrival + self.settings.compute.plan_time_budget_s

    async def plan(self, request: PlanRequest, arrival: float) -> PlanResponse:
        """RequestError, LimitError, PlanningError or PlanningTimeoutError, or the response."""
        deadline = self.deadline(arrival)
        admit(request, request.region, self.settings.limits)
        response = await self.pool.run(lambda: run_plan(request, deadline), deadline)
        self.telemetry.candidates.inc(response.candidates)
        return response

    async def evaluate(self, request: EvaluateRequest, arrival: float) -> EvaluateResponse:
        deadline = self.deadline(arrival)
        admit(request, ONE_POSE, self.settings.limits)
        return await self.pool.run(lambda: run_evaluate(request), deadline)
