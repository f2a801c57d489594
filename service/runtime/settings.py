"""What a server runs with: one settings model in sections, read from `HANDOVER_*` environment variables.

A field `name` of section `section` is read from `HANDOVER_<SECTION>_<NAME>` (e.g. `HANDOVER_HTTP_PORT`,
`HANDOVER_COMPUTE_WORKERS`, `HANDOVER_ZENOH_MODE`); `log_level` from `HANDOVER_LOG_LEVEL`. Pure pydantic, no torch.
"""

from __future__ import annotations

import os
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from service.runtime.errors import SettingsError
from service.wire.zenoh import DEFAULT_ENDPOINT, Mode

ENV_PREFIX = "HANDOVER_"


class Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class HttpSettings(Section):
    """Where the HTTP service listens."""

    host: Annotated[str, Field(description="Address to listen on.")] = "127.0.0.1"
    port: Annotated[int, Field(ge=0, le=65535, description="Port to listen on.")] = 8000


class ComputeSettings(Section):
    """How plans are computed: at most `workers` at once, each with `torch_threads` intra-op threads, each
    answered within `plan_time_budget_s` of its arrival, queueing included."""

    workers: Annotated[int, Field(ge=1, le=64, description="Plans and evaluations computed at once.")] = 2
    torch_threads: Annotated[
        int | None, Field(ge=1, le=64, description="Torch intra-op threads of each worker; default cores // workers.")
    ] = None
    plan_time_budget_s: Annotated[
        float, Field(gt=0, allow_inf_nan=False, description="Seconds from arrival to answer, queueing included.")
    ] = 30.0

    def intra_op_threads(self) -> int:
        """`torch_threads`, or the cores shared out among the workers, so that busy workers never oversubscribe
        the cores (OpenMP threads that wait for a busy core slow small torch operations tenfold)."""
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        return self.torch_threads or max(1, cores // self.workers)


class LimitSettings(Section):
    """The largest search a server admits (counted before any work, from the request's TSR bounds)."""

    max_candidates: Annotated[int, Field(ge=1, description="Robot grasps x handover poses of one search.")] = 500_000
    max_human_ik_targets: Annotated[int, Field(ge=1, description="Human IK targets of one request.")] = 2_000_000


Endpoints = Annotated[list[str], NoDecode]


class ZenohSettings(Section):
    """Whether the service speaks zenoh, its session's mode and endpoints (comma-separated in the environment;
    an empty string is none). A peer or router listens on `tcp/127.0.0.1:7447` by default and connects nowhere;
    a client listens nowhere and connects to a router there."""

    enabled: Annotated[bool, Field(description="Serve over zenoh too.")] = False
    mode: Annotated[Mode, Field(description="zenoh session mode.")] = "peer"
    listen: Annotated[Endpoints, Field(description="zenoh endpoints to listen on.")] = [DEFAULT_ENDPOINT]
    connect: Annotated[Endpoints, Field(description="zenoh endpoints to connect to.")] = []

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


class Settings(BaseSettings):
    """Every setting of a server, by section."""

    model_config = SettingsConfigDict(
        env_prefix=ENV_PREFIX,
        env_nested_delimiter="_",
        env_nested_max_split=1,
        extra="forbid",
        frozen=True,
    )

    http: HttpSettings = HttpSettings()
    compute: ComputeSettings = ComputeSettings()
    limits: LimitSettings = LimitSettings()
    zenoh: ZenohSettings = ZenohSettings()
    log_level: Literal["critical", "error", "warning", "info", "debug"] = "info"

    @staticmethod
    def env_name(section: str, field: str | None = None) -> str:
        """The environment variable of a field of a section (or of a top-level field)."""
        return ENV_PREFIX + (section if field is None else f"{section}_{field}").upper()

    @classmethod
    def env_names(cls) -> list[str]:
        """Every variable a setting is read from."""
        names = [cls.env_name(name) for name, f in cls.model_fields.items() if not isinstance(f.default, Section)]
        for section, f in cls.model_fields.items():
            if isinstance(f.default, Section):
                names += [cls.env_name(section, name) for name in type(f.default).model_fields]
        return names

    @classmethod
    def from_env(cls, **sections: dict[str, Any]) -> Settings:
        """Defaults overridden by the `HANDOVER_*` variables set, then by the not-None values of `sections`
        (e.g. `http={"port": 8080}`); SettingsError naming any bad or unknown variable (a misspelt name would
        otherwise be ignored)."""
        known = set(cls.env_names())
        unknown = sorted(name for name in os.environ if name.startswith(ENV_PREFIX) and name not in known)
        if unknown:
            raise SettingsError(f"unknown settings variable(s) {unknown}; known: {sorted(known)}")
        overrides: dict[str, Any] = {
            section: {k: v for k, v in values.items() if v is not None} for section, values in sections.items()
        }
        try:
            return cls(**overrides)
        except ValidationError as error:
            problems = "; ".join(f"{cls.env_name(*map(str, e['loc'][:2]))}: {e['msg']}" for e in error.errors())
            raise SettingsError(f"bad service settings: {problems}") from error
