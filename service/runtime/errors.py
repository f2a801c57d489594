"""Errors of the runtime: requests that name what does not exist, break the schema or exceed a limit; bad
object files and settings."""

from __future__ import annotations

from collections.abc import Sequence

from service.errors import HandoverError
from service.wire import ErrorDetail


class RequestError(HandoverError, ValueError):
    """A request that names something that does not exist; `location` is the JSON path of the offending field."""

    def __init__(self, location: Sequence[str | int], message: str):
        super().__init__(message)
        self.location = tuple(location)
        self.message = message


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
