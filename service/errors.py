"""The base of every error the service raises on purpose; each layer declares its own in its `errors` module
(`service.core.errors`, `service.runtime.errors`, `service.http.errors`)."""


class HandoverError(Exception):
    """An error of the planning service that it answers with a message (not a bug)."""
