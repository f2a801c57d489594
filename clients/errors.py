"""The clients' errors: `ClientError` is the base of every error the robot side raises on purpose; `ServiceError`
is the service answering with an error, over HTTP or zenoh alike."""

from __future__ import annotations

from typing import Optional

from pydantic import ValidationError

from service.wire import ErrorBody


class ClientError(Exception):
    """An error of the robot side (the HTTP and zenoh clients, the executor) that it reports with a message."""


class ServiceError(ClientError):
    """The service answered with an error: `status_code` (HTTP's statuses, over zenoh too), `body` (its
    `ErrorBody`, or None when the answer was not one, e.g. from a proxy) and the raw `text`."""

    def __init__(self, status_code: int, body: Optional[ErrorBody], text: str, transport: str = "HTTP"):
        self.status_code, self.body, self.text = status_code, body, text
        if body is None:
            message = text[:200]
        else:
            message = "; ".join(f"{'.'.join(map(str, d.loc)) or '-'}: {d.msg}" for d in body.detail)
        super().__init__(f"{transport} {status_code}: {message}")

    @classmethod
    def from_payload(cls, status_code: int, payload: bytes, transport: str) -> ServiceError:
        try:
            body: Optional[ErrorBody] = ErrorBody.model_validate_json(payload)
        except ValidationError:
            body = None
        return cls(status_code, body, payload.decode(errors="replace"), transport)
