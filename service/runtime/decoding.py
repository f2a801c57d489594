"""Request bodies, as every transport decodes them: bounded in size before they are read in full, and parsed
and validated off the event loop (and off zenoh's callback threads)."""

from __future__ import annotations

from typing import TypeVar

import anyio
from pydantic import BaseModel

from service.runtime.errors import LimitError
from service.runtime.replies import parse_body
from service.runtime.settings import LimitSettings, Settings

M = TypeVar("M", bound=BaseModel)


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
    """`model` from a JSON body on a worker thread (InvalidRequestError as `parse_body` gives it)."""
    return await anyio.to_thread.run_sync(parse_body, model, payload)
