"""Request bodies, as every transport decodes them: bounded in size before they are read in full, parsed as strict
JSON (UTF-8, no duplicate keys, no NaN or Infinity, nested at most `MAX_DEPTH` levels) and validated; off the
event loop (and off zenoh's callback threads) unless they are small.

Every way a body can fail to be a JSON object is one 422 detail at `["body"]` of type `json_invalid`, whatever
the transport, so HTTP and zenoh answer the same bad body with the same error.
"""

from __future__ import annotations

import json
from typing import Any, NoReturn, TypeVar

import anyio
from pydantic import BaseModel, ValidationError

from service.runtime.errors import InvalidRequestError, LimitError
from service.runtime.replies import validation_details
from service.runtime.settings import LimitSettings, Settings
from service.wire import ErrorDetail

M = TypeVar("M", bound=BaseModel)
# Bodies up to this size are decoded on the caller's thread: a few kB parse in tens of microseconds, less than the
# hand-over to a worker thread costs; larger ones would hold the event loop for milliseconds.
INLINE_BYTES = 16 * 1024
MAX_DEPTH = 32  # arrays and objects within one another; a request nests 7 deep at most
JSON_TYPES = {list: "an array", str: "a string", int: "a number", float: "a number", bool: "a boolean"}


def body_too_large(limits: LimitSettings) -> LimitError:
    """The error (413) for a body or payload of more than `limits.max_body_bytes`."""
    return LimitError(
        f"the request body has more than {limits.max_body_bytes:,} bytes, this server's limit "
        f"(limits.max_body_bytes, {Settings.env_name('limits', 'max_body_bytes')})"
    )


def check_body_size(size: int, limits: LimitSettings) -> None:
    if size > limits.max_body_bytes:
        raise body_too_large(limits)


async def decode(model: type[M], payload: bytes) -> M:
    """`model` from a JSON body, on a worker thread if it is larger than `INLINE_BYTES` (InvalidRequestError as
    `parse_body` gives it)."""
    if len(payload) <= INLINE_BYTES:
        return parse_body(model, payload)
    return await anyio.to_thread.run_sync(parse_body, model, payload)


def parse_body(model: type[M], payload: bytes) -> M:
    """A request model from raw JSON bytes; InvalidRequestError (422) with the JSON path of each invalid field,
    or one `json_invalid` detail at `["body"]` if the body is no JSON object."""
    body = load_json(payload)
    if not isinstance(body, dict):
        kind = "null" if body is None else JSON_TYPES[type(body)]
        invalid(f"expected a JSON object as the body, got {kind}")
    try:
        return model.model_validate(body)
    except ValidationError as error:
        errors = [{**e, "loc": ("body", *e["loc"])} for e in error.errors()]
        raise InvalidRequestError(validation_details(errors, body)) from error


def load_json(payload: bytes) -> Any:
    """The JSON document of `payload`, strictly: InvalidRequestError naming what is wrong otherwise."""
    if not payload.strip():
        invalid("the body is empty; expected a JSON object")
    try:
        text = payload.decode("utf-8")
    except UnicodeDecodeError as error:
        invalid(f"the body is not UTF-8: {error.reason} at byte {error.start}")
    try:
        document = json.loads(text, object_pairs_hook=_unique_keys, parse_constant=_no_constant)
    except json.JSONDecodeError as error:
        invalid(f"invalid JSON at character {error.pos}: {error.msg}")
    except RecursionError:
        invalid(f"the JSON nests deeper than {MAX_DEPTH} levels")
    except ValueError as error:  # a duplicate key, NaN or Infinity, or an integer of thousands of digits
        invalid(f"invalid JSON: {error}")
    if _depth(document) > MAX_DEPTH:
        invalid(f"the JSON nests deeper than {MAX_DEPTH} levels")
    return document


def invalid(msg: str) -> NoReturn:
    raise InvalidRequestError([ErrorDetail(loc=["body"], msg=msg, type="json_invalid")])


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    document = dict(pairs)
    if len(document) != len(pairs):
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise ValueError(f"duplicate key {key!r} in an object (each key may appear once)")
            seen.add(key)
    return document


def _no_constant(name: str) -> NoReturn:
    raise ValueError(f"{name} is not a JSON number")


def _depth(document: Any) -> int:
    """How deeply arrays and objects nest in `document` (0 for a scalar), without recursion."""
    deepest, stack = 0, [(document, 1)]
    while stack:
        node, depth = stack.pop()
        children = node.values() if isinstance(node, dict) else node if isinstance(node, list) else None
        if children is not None:
            deepest = max(deepest, depth)
            stack.extend((child, depth + 1) for child in children if isinstance(child, dict | list))
    return deepest
