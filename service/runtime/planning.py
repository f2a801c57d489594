"""Planning a wire request in this process: the one entry point of every adapter (HTTP and zenoh through the
compute pool, the CLI and the studies directly)."""

from __future__ import annotations

import time

from service.core import planner
from service.core.planner import Search
from service.core.problem import Problem
from service.runtime.poses import pose_to_matrix
from service.runtime.problems import build_problem, region
from service.runtime.responses import evaluate_response, plan_response
from service.wire import EvaluateRequest, EvaluateResponse, PlanRequest, PlanResponse


def run_plan(request: PlanRequest, deadline: float | None = None) -> PlanResponse:
    """Plan a request; `deadline` is a `time.perf_counter()` value past which PlanningTimeoutError is raised.

    The response's `timings_s` has the planner's phases, `setup` (the problem built from the request) and
    `total`, the time from the request to its response in this process (phases, set-up and the glue between).
    """
    start = time.perf_counter()
    problem = build_problem(request)
    setup = time.perf_counter() - start
    scored, selection = planner.plan(problem, region(request.region), request.metric, request.top_k, deadline)
    response = plan_response(problem, scored, selection)
    phases = {name: seconds for name, seconds in selection.timings.items() if name != "total"}
    return response.model_copy(update={"timings_s": {"setup": setup, **phases, "total": time.perf_counter() - start}})


def compile_planner() -> None:
    """Compile the planner's own kernels (the bounded search's, the metrics', the body checks'; or load them from
    Numba's cache) by planning the default request with a goal once: what the first plans of a process would
    otherwise pay, some seconds. `kinematics.compile_kernels` compiles the closed forms."""
    run_plan(PlanRequest(object="mug", goals=["shelf_right_upright"]))


def run_evaluate(request: EvaluateRequest, *, deadline: float | None = None) -> EvaluateResponse:
    """Evaluate one candidate of a request in full; `deadline` as in `run_plan`."""
    problem = build_problem(request)
    evaluation = planner.evaluate(
        problem, pose_to_matrix(request.world_T_object), pose_to_matrix(request.object_T_tool), deadline
    )
    return evaluate_response(problem, evaluation)


def select_plans(problem: Problem, scored: Search, metric: str, top_k: int) -> PlanResponse:
    """The best `top_k` plans by `metric` of a scored search (the studies score once, select per metric)."""
    return plan_response(problem, scored, planner.select(problem, scored, metric, top_k))
