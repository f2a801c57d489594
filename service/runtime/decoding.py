"""Request bodies, as every transport decodes them: bounded in size before they are read in full, and parsed
and validated off the event loop (and off zenoh's callback threads) unless they are small."""

from __future__ import annotations

from typing import TypeVar

import anyio
from pydantic import BaseModel

from service.runtime.errors import LimitError
from service.runtime.replies import parse_body
from service.runtime.settings import LimitSettings, Settings

M = TypeVar("M", bound=BaseModel)
# Bodies up to this size are decoded on the caller's thread: a few kB parse in tens of microseconds, less than the
# hand-over to a worker thread costs; larger ones would hold the event loop for milliseconds.
INLINE_BYTES = 16 * 1024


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
