"""Request bodies of the HTTP adapter: read up to the size limit (refused at once when the Content-Length says
more, or as soon as the stream passes it), then decoded off the event loop by the runtime."""

from __future__ import annotations

from typing import TypeVar

from fastapi import Request
from pydantic import BaseModel

from service.runtime.decoding import check_body_size, decode
from service.runtime.errors import InvalidRequestError
from service.runtime.settings import LimitSettings
from service.wire import ErrorDetail

M = TypeVar("M", bound=BaseModel)
JSON_TYPES = ("application/json",)


async def read_body(request: Request, limits: LimitSettings) -> bytes:
    """The body, at most `limits.max_body_bytes` of it; LimitError before reading past the limit."""
    declared = request.headers.get("content-length", "")
    if declared.isdigit():
        check_body_size(int(declared), limits)
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        check_body_size(size, limits)
        chunks.append(chunk)
    return b"".join(chunks)


async def json_body(request: Request, model: type[M], limits: LimitSettings) -> M:
    """`model` from a JSON request body (InvalidRequestError without a JSON content type)."""
    content_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if content_type not in JSON_TYPES and not content_type.endswith("+json"):
        msg = "expected a JSON object as the body, sent with content-type: application/json"
        raise InvalidRequestError([ErrorDetail(loc=["body"], msg=msg, type="json_invalid")])
    return await decode(model, await read_body(request, limits))
