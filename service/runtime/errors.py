"""Errors of the runtime: requests that name what does not exist, break the schema or exceed a limit; bad
object files and settings."""

from __future__ import annotations

from collections.abc import Sequence

from service.errors import HandoverError
from service.wire import ErrorDetail


class RequestError(HandoverError, ValueError):
    """A request that names something that does not exist (or, `kind`, is otherwise impossible); `location` is the
    JSON path of the offending field."""

    def __init__(self, location: Sequence[str | int], message: str, kind: str = "unknown_name"):
        super().__init__(message)
        self.location = tuple(location)
        self.message = message
        self.kind = kind


class InvalidRequestError(HandoverError, ValueError):
    """A request body that is no valid JSON or breaks the schema; `details` as in a 422 answer."""

    def __init__(self, details: list[ErrorDetail]):
        super().__init__("; ".join(d.msg for d in details))
        self.details = details


class LimitError(HandoverError, ValueError):
    """A search larger than a server limit; the message names the limit, its setting and both numbers."""


class ObjectFileError(HandoverError, ValueError):
    """An object file that is no valid YAML or JSON, or breaks the object schema (the message names the file)."""


class SettingsError(HandoverError, ValueError):
    """Settings that break their schema; the message names each bad environment variable."""


class OverloadedError(HandoverError):
    """Refused at once: `waiting` requests already wait for the `workers`, as many as the queue holds
    (`max_queue`); the client should retry after `retry_after_s` seconds (answered 503 with Retry-After)."""

    def __init__(self, waiting: int, max_queue: int, workers: int, retry_after_s: int):
        super().__init__(f"{waiting} requests already wait for {workers} workers")
        self.waiting, self.max_queue, self.workers, self.retry_after_s = waiting, max_queue, workers, retry_after_s


class ShuttingDownError(HandoverError):
    """Refused: the service is stopping (answered 503)."""


class CancelledRequestError(HandoverError):
    """The client went away while its request waited or ran; the job was dropped or stopped. The answer (499,
    nginx's "client closed request") reaches no one; it is counted."""


class WorkerLostError(HandoverError):
    """The worker process computing the request died (a crash, or killed for memory); answered as an internal
    error (500), and logged with the worker's exit status."""
