"""The one error table: every known error as a status and an `ErrorBody`, the same for every transport.

`loc` is the JSON path of the offending field, led by the part of the request (`body`, `query`, `path`); `[]`
for errors about no field (a timeout, an internal error). Statuses are HTTP's, also on zenoh.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from service.core.errors import PlanningError, PlanningTimeoutError
from service.runtime.errors import (
    CancelledRequestError,
    InvalidRequestError,
    LimitError,
    OverloadedError,
    RequestError,
    ShuttingDownError,
    WorkerLostError,
)
from service.runtime.settings import Settings
from service.wire import ErrorBody, ErrorDetail

Location = Sequence[str | int]


@dataclass(frozen=True)
class ErrorReply:
    """An error answer: HTTP-like `status`, `kind` (for metrics; the `type` of a single detail) and details;
    `retry_after_s`, whole seconds after which the client may try again (HTTP's Retry-After), where it applies."""

    status: int
    kind: str
    details: list[ErrorDetail]
    retry_after_s: int | None = None

    @property
    def body(self) -> ErrorBody:
        return ErrorBody(detail=self.details)

    @property
    def headers(self) -> dict[str, str]:
        """The HTTP headers of the answer beside its body."""
        return {} if self.retry_after_s is None else {"Retry-After": str(self.retry_after_s)}


def one(status: int, kind: str, msg: str, loc: Location = (), retry_after_s: int | None = None) -> ErrorReply:
    """An error with one detail, of type `kind`."""
    return ErrorReply(status, kind, [ErrorDetail(loc=list(loc), msg=msg, type=kind)], retry_after_s)


INTERNAL = one(500, "internal_error", "internal server error (logged by the server)")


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


def validation_details(errors: Iterable[Mapping[str, Any]], body: Any) -> list[ErrorDetail]:
    """Pydantic's errors (locations led by `body`) with JSON paths; a union member's type mismatch is left out
    where another member's error lies deeper (for a pose given as a goal, the error in the pose, not "Input
    should be a valid string")."""
    details: list[ErrorDetail] = []
    for e in errors:
        if e["type"] == "json_invalid":
            msg = f"invalid JSON at character {e['loc'][-1]}: {e.get('ctx', {}).get('error', e['msg'])}"
            details.append(ErrorDetail(loc=["body"], msg=msg, type="json_invalid"))
        elif e["type"] == "model_attributes_type" and isinstance(body, bytes | None):
            msg = "expected a JSON object as the body, sent with content-type: application/json"
            details.append(ErrorDetail(loc=["body"], msg=msg, type="json_invalid"))
        else:
            details.append(ErrorDetail(loc=json_path(body, e["loc"], e["type"]), msg=e["msg"], type=e["type"]))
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


def error_reply(error: Exception, settings: Settings) -> ErrorReply | None:
    """The answer to a known error of a request; None for any other exception (a bug: answer `INTERNAL`)."""
    if isinstance(error, InvalidRequestError):
        return ErrorReply(422, "validation", error.details)
    if isinstance(error, RequestError):
        return one(422, error.kind, error.message, ("body", *error.location))
    if isinstance(error, PlanningError):
        return one(422, "planning_error", str(error), ("body",))
    if isinstance(error, LimitError):
        return one(413, "limit_exceeded", str(error), ("body",))
    if isinstance(error, PlanningTimeoutError):
        budget_s, variable = settings.compute.plan_time_budget_s, Settings.env_name("compute", "plan_time_budget_s")
        budget = f"budget {budget_s:g} s from arrival, {variable}"
        return one(504, "timeout", f"{error} ({budget})")
    if isinstance(error, OverloadedError):
        queue = f"compute.max_queue, {Settings.env_name('compute', 'max_queue')}"
        workers = f"compute.workers, {Settings.env_name('compute', 'workers')}"
        msg = (
            f"the planner is overloaded: {error.waiting} requests already wait for its {error.workers} workers "
            f"({workers}), as many as its queue holds ({queue}); retry after {error.retry_after_s} s"
        )
        return one(503, "overloaded", msg, retry_after_s=error.retry_after_s)
    if isinstance(error, ShuttingDownError):
        return one(503, "shutting_down", str(error))
    if isinstance(error, CancelledRequestError):
        return one(499, "cancelled", f"{error}: the request was cancelled")
    if isinstance(error, WorkerLostError):
        return INTERNAL
    return None
