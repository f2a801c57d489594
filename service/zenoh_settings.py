"""Settings of the service's zenoh bridge, read from `HANDOVER_ZENOH*` environment variables (no torch)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError, field_validator, model_validator

from service.zenoh_wire import DEFAULT_ENDPOINT, Mode

ENV = {
    "enabled": "HANDOVER_ZENOH",
    "mode": "HANDOVER_ZENOH_MODE",
    "listen": "HANDOVER_ZENOH_LISTEN",
    "connect": "HANDOVER_ZENOH_CONNECT",
}


class ZenohSettings(BaseModel):
    """Whether the service speaks zenoh, its session's mode and endpoints (comma-separated in the environment;
    an empty string is none). A peer or router listens on `tcp/127.0.0.1:7447` by default and connects nowhere;
    a client listens nowhere and connects to a router there."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    enabled: bool = False
    mode: Mode = "peer"
    listen: list[str] = [DEFAULT_ENDPOINT]
    connect: list[str] = []

    @model_validator(mode="before")
    @classmethod
    def _defaults(cls, values: Any) -> Any:
        if not isinstance(values, dict):
            return values
        listen, connect = ([], [DEFAULT_ENDPOINT]) if values.get("mode") == "client" else ([DEFAULT_ENDPOINT], [])
        return {"listen": listen, "connect": connect} | values

    @field_validator("listen", "connect", mode="before")
    @classmethod
    def _split(cls, value: Any) -> Any:
        items = value.split(",") if isinstance(value, str) else value
        return [v.strip() for v in items if v.strip()] if isinstance(items, list) else items

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None, **overrides: Any) -> ZenohSettings:
        """Defaults overridden by the variables set, then by the `overrides` that are not None; ValueError
        naming any bad variable."""
        environ = os.environ if environ is None else environ
        values = {field: environ[name] for field, name in ENV.items() if name in environ}
        values |= {field: value for field, value in overrides.items() if value is not None}
        try:
            return cls.model_validate(values)
        except ValidationError as error:
            problems = "; ".join(f"{ENV[str(e['loc'][0])]}: {e['msg']}" for e in error.errors())
            raise ValueError(f"bad zenoh settings: {problems}") from error
