"""Every error of the HTTP service as one body shape, `ErrorBody`: `{"detail": [{"loc", "msg", "type"}]}`.

`loc` is the JSON path of the offending field, first the part of the request (`body`, `query`, `path`); `[]`
for errors that are about no field (a timeout, an internal error).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from service.api import PlanningError, PlanningTimeoutError, RequestError
from service.limits import LimitError
from service.schema import ErrorBody, ErrorDetail
from service.telemetry import route_of

Location = Sequence[str | int]


class ApiError(Exception):
    """An error response raised from a route: status, kind (the `type` of its detail), message and location."""

    def __init__(self, status: int, kind: str, msg: str, loc: Location = ()):
        super().__init__(msg)
        self.status, self.kind, self.msg, self.loc = status, kind, msg, loc


def error_response(
    request: Request, status: int, kind: str, details: list[ErrorDetail], headers: Mapping[str, str] | None = None
) -> JSONResponse:
    """The JSON error response, counted in the app's telemetry under `kind`."""
    request.app.state.telemetry.errors.labels(route_of(request), kind).inc()
    return JSONResponse(ErrorBody(detail=details).model_dump(), status_code=status, headers=headers)


def one(
    request: Request, status: int, kind: str, msg: str, loc: Location = (), headers: Mapping[str, str] | None = None
) -> JSONResponse:
    """An error response with one detail, of type `kind`."""
    return error_response(request, status, kind, [ErrorDetail(loc=list(loc), msg=msg, type=kind)], headers)


def json_path(body: Any, loc: Location, error_type: str) -> list[str | int]:
    """The JSON path in `body` of a pydantic error location: drops the union-member tags pydantic puts in it
    (`Pose`, `constrained-str`, `function-after[...]`), which are no key of the document."""
    if not loc or loc[0] != "body":
        return list(loc)
    path: list[str | int] = ["body"]
    node = body
    rest = loc[1:]
    for i, key in enumerate(rest):
        in_dict = isinstance(node, dict) and key in node
        in_list = isinstance(node, list) and isinstance(key, int) and 0 <= key < len(node)
        if in_dict or in_list:
            node = node[key]
        elif not (i == len(rest) - 1 and error_type == "missing"):
            continue
        path.append(key)
    return path


def validation_details(error: RequestValidationError) -> list[ErrorDetail]:
    """Pydantic's errors with JSON paths; a union member's type mismatch is left out where another member's
    error lies deeper (for a pose given as a goal, the error in the pose, not "Input should be a valid string")."""
    details: list[ErrorDetail] = []
    for e in error.errors():
        if e["type"] == "json_invalid":
            msg = f"invalid JSON at character {e['loc'][-1]}: {e.get('ctx', {}).get('error', e['msg'])}"
            details.append(ErrorDetail(loc=["body"], msg=msg, type="json_invalid"))
        elif e["type"] == "model_attributes_type" and isinstance(error.body, bytes | None):
            msg = "expected a JSON object as the body, sent with content-type: application/json"
            details.append(ErrorDetail(loc=["body"], msg=msg, type="json_invalid"))
        else:
            details.append(ErrorDetail(loc=json_path(error.body, e["loc"], e["type"]), msg=e["msg"], type=e["type"]))
    deeper = [d for d in details if not d.type.endswith("_type")]

    def shadowed(d: ErrorDetail) -> bool:
        return d.type.endswith("_type") and any(
            len(o.loc) > len(d.loc) and o.loc[: len(d.loc)] == d.loc for o in deeper
        )

    unique: list[ErrorDetail] = []
    for d in details:
        if not shadowed(d) and d not in unique:
            unique.append(d)
    return unique


def install_error_handlers(app: FastAPI) -> None:
    """Turn every known error into its status and `ErrorBody` (the middleware answers anything else with 500)."""

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, error: RequestValidationError) -> JSONResponse:
        return error_response(request, 422, "validation", validation_details(error))

    @app.exception_handler(ApiError)
    async def _api(request: Request, error: ApiError) -> JSONResponse:
        return one(request, error.status, error.kind, error.msg, error.loc)

    @app.exception_handler(RequestError)
    async def _unknown(request: Request, error: RequestError) -> JSONResponse:
        return one(request, 422, "unknown_name", error.message, ("body", *error.location))

    @app.exception_handler(PlanningError)
    async def _planning(request: Request, error: PlanningError) -> JSONResponse:
        return one(request, 422, "planning_error", str(error), ("body",))

    @app.exception_handler(LimitError)
    async def _limit(request: Request, error: LimitError) -> JSONResponse:
        return one(request, 413, "limit_exceeded", str(error), ("body",))

    @app.exception_handler(PlanningTimeoutError)
    async def _timeout(request: Request, error: PlanningTimeoutError) -> JSONResponse:
        budget = request.app.state.settings.plan_time_budget_s
        msg = f"{error} (budget {budget:g} s from arrival, HANDOVER_PLAN_TIME_BUDGET_S)"
        return one(request, 504, "timeout", msg)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, error: StarletteHTTPException) -> JSONResponse:
        kind = HTTPStatus(error.status_code).phrase.lower().replace(" ", "_")
        loc = ("path",) if error.status_code == 404 else ()
        return one(request, error.status_code, kind, str(error.detail), loc, error.headers)
