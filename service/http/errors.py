"""Every error of the HTTP service as one body shape, `ErrorBody`: `{"detail": [{"loc", "msg", "type"}]}`.

`loc` is the JSON path of the offending field, first the part of the request (`body`, `query`, `path`); `[]`
for errors that are about no field (a timeout, an internal error). The mapping of the service's own errors to
statuses and bodies is `service.runtime.replies`, shared with the zenoh adapter.
"""

from __future__ import annotations

from collections.abc import Mapping
from http import HTTPStatus

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from service.errors import HandoverError
from service.http.metrics import route_of
from service.runtime.replies import INTERNAL, Location, error_reply, validation_details
from service.wire import ErrorBody, ErrorDetail


class ApiError(HandoverError):
    """An error response raised from a route: status, kind (the `type` of its detail), message and location."""

    def __init__(self, status: int, kind: str, msg: str, loc: Location = ()):
        super().__init__(msg)
        self.status, self.kind, self.msg, self.loc = status, kind, msg, loc


def error_response(
    request: Request, status: int, kind: str, details: list[ErrorDetail], headers: Mapping[str, str] | None = None
) -> JSONResponse:
    """The JSON error response, counted in the app's telemetry under `kind`."""
    request.app.state.metrics.errors.labels(route_of(request), kind).inc()
    return JSONResponse(ErrorBody(detail=details).model_dump(), status_code=status, headers=headers)


def one(
    request: Request, status: int, kind: str, msg: str, loc: Location = (), headers: Mapping[str, str] | None = None
) -> JSONResponse:
    """An error response with one detail, of type `kind`."""
    return error_response(request, status, kind, [ErrorDetail(loc=list(loc), msg=msg, type=kind)], headers)


def install_error_handlers(app: FastAPI) -> None:
    """Turn every known error into its status and `ErrorBody` (the middleware answers anything else with 500)."""

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, error: RequestValidationError) -> JSONResponse:
        return error_response(request, 422, "validation", validation_details(error.errors(), error.body))

    @app.exception_handler(ApiError)
    async def _api(request: Request, error: ApiError) -> JSONResponse:
        return one(request, error.status, error.kind, error.msg, error.loc)

    async def _known(request: Request, error: Exception) -> JSONResponse:
        reply = error_reply(error, request.app.state.settings) or INTERNAL
        return error_response(request, reply.status, reply.kind, reply.details, reply.headers)

    app.add_exception_handler(HandoverError, _known)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, error: StarletteHTTPException) -> JSONResponse:
        kind = HTTPStatus(error.status_code).phrase.lower().replace(" ", "_")
        loc = ("path",) if error.status_code == 404 else ()
        return one(request, error.status_code, kind, str(error.detail), loc, error.headers)
