"""What a server runs with: one settings model in sections, read from `HANDOVER_*` environment variables.

A field `name` of section `section` is read from `HANDOVER_<SECTION>_<NAME>` (e.g. `HANDOVER_HTTP_PORT`,
`HANDOVER_COMPUTE_WORKERS`, `HANDOVER_ZENOH_MODE`); `log_level` from `HANDOVER_LOG_LEVEL`. Pure pydantic, no torch.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, SecretStr, ValidationError, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from service.runtime.errors import SettingsError
from service.runtime.tokens import file_tokens, listed_tokens
from service.wire.zenoh import DEFAULT_ENDPOINT, Mode, load_config, resolve

ENV_PREFIX = "HANDOVER_"


class Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class HttpSettings(Section):
    """Where the HTTP service listens, and the bearer tokens it accepts (none: no authentication)."""

    host: Annotated[str, Field(description="Address to listen on.")] = "127.0.0.1"
    port: Annotated[int, Field(ge=0, le=65535, description="Port to listen on.")] = 8000
    auth_tokens: Annotated[
        SecretStr | None, Field(description="Bearer tokens accepted, comma-separated (a secret, never printed).")
    ] = None
    auth_tokens_file: Annotated[
        Path | None, Field(description="File of the bearer tokens accepted, one a line ('#' starts a comment).")
    ] = None

    @field_validator("auth_tokens")
    @classmethod
    def _listed(cls, value: SecretStr | None) -> SecretStr | None:
        if value is not None:
            listed_tokens(value.get_secret_value())
        return value

    @field_validator("auth_tokens_file")
    @classmethod
    def _readable(cls, value: Path | None) -> Path | None:
        if value is not None:
            file_tokens(value)
        return value

    def tokens(self) -> list[str]:
        """The bearer tokens accepted, from both settings; none when neither is set (authentication off).
        ValueError naming the setting (never a token) for a file that cannot be read or a bad token."""
        listed = [] if self.auth_tokens is None else listed_tokens(self.auth_tokens.get_secret_value())
        return listed + ([] if self.auth_tokens_file is None else file_tokens(self.auth_tokens_file))


class ComputeSettings(Section):
    """How plans are computed: on `workers` worker processes at once, each with `torch_threads` intra-op
    threads, at most `max_queue` more waiting for a worker (beyond that a request is refused at once, 503 with a
    Retry-After), each answered within `plan_time_budget_s` of its arrival, queueing included. A worker whose
    resident memory passes `worker_max_rss_mb` after a job is replaced; one whose cancelled job has not stopped
    within `cancel_grace_s` is killed and replaced."""

    workers: Annotated[
        int,
        Field(
            ge=1,
            le=64,
            description="Worker processes computing plans and evaluations at once, by default one per available core.",
        ),
    ] = Field(default_factory=lambda: ComputeSettings.available_cores())
    torch_threads: Annotated[
        int | None, Field(ge=1, le=64, description="Torch intra-op threads of each worker; default cores // workers.")
    ] = None
    plan_time_budget_s: Annotated[
        float, Field(gt=0, allow_inf_nan=False, description="Seconds from arrival to answer, queueing included.")
    ] = 30.0
    max_queue: Annotated[
        int | None,
        Field(
            ge=0, le=10_000, description="Requests waiting for a worker before more are refused; default 2 per worker."
        ),
    ] = None
    retry_after_s: Annotated[
        float | None,
        Field(
            gt=0,
            le=3600,
            allow_inf_nan=False,
            description="Retry-After of a refused request, seconds; default estimated from the queue and job times.",
        ),
    ] = None
    cancel_grace_s: Annotated[
        float,
        Field(
            gt=0,
            le=60,
            allow_inf_nan=False,
            description="Seconds a cancelled job may take to stop before its worker is killed and replaced.",
        ),
    ] = 1.0
    worker_max_rss_mb: Annotated[
        int, Field(ge=100, description="Resident memory (MB) past which a worker is replaced after its job.")
    ] = 1500

    @staticmethod
    def available_cores() -> int:
        """The cores this process may use: its CPU affinity, capped by its cgroup's CPU quota."""
        from service.runtime.threads import available_cores

        return available_cores()

    def intra_op_threads(self) -> int:
        """`torch_threads`, or the cores shared out among the workers, so that busy workers never oversubscribe
        the cores (OpenMP threads that wait for a busy core slow small torch operations tenfold)."""
        from service.runtime.threads import share

        return share(self.workers, self.torch_threads)

    def queue_limit(self) -> int:
        """`max_queue`, or twice the workers."""
        return self.max_queue if self.max_queue is not None else 2 * self.workers


class LimitSettings(Section):
    """The largest search a server admits (counted before any work, from the request's TSR bounds): its size,
    the human IK solutions it computes, the configurations it lists and its estimated peak memory."""

    max_candidates: Annotated[int, Field(ge=1, description="Robot grasps x handover poses of one search.")] = 500_000
    max_human_ik_targets: Annotated[int, Field(ge=1, description="Human IK targets of one request.")] = 2_000_000
    max_ik_solutions: Annotated[
        int,
        Field(ge=1, description="Human IK solutions of one request: targets of every phase x solutions per target."),
    ] = 240_000_000
    max_listed_configurations: Annotated[
        int, Field(ge=1, description="Configurations an evaluation lists: human grasps x solutions x (1 + goals).")
    ] = 600_000
    max_request_memory_mb: Annotated[
        int, Field(ge=1, description="Estimated peak memory of one request (MB), counted before any work.")
    ] = 1024
    max_body_bytes: Annotated[
        int, Field(ge=1024, description="Bytes of one request body (HTTP) or payload (zenoh), counted while reading.")
    ] = 4 * 1024 * 1024


Endpoints = Annotated[list[str], NoDecode]


def service_endpoints(mode: Mode) -> tuple[list[str], list[str]]:
    """A planner's default listen and connect endpoints: a client connects to a router on loopback, a peer or
    router listens there."""
    return ([], [DEFAULT_ENDPOINT]) if mode == "client" else ([DEFAULT_ENDPOINT], [])


class ZenohSettings(Section):
    """Whether the service speaks zenoh, its session's mode and endpoints (comma-separated in the environment;
    an empty string is none), and a zenoh configuration file. A peer or router listens on `tcp/127.0.0.1:7447` by
    default and connects nowhere; a client listens nowhere and connects to a router there. With a file, the mode
    and endpoints set here win, the file's stand for the others (`session`)."""

    enabled: Annotated[bool, Field(description="Serve over zenoh too.")] = False
    mode: Annotated[Mode, Field(description="zenoh session mode.")] = "peer"
    listen: Annotated[Endpoints, Field(description="zenoh endpoints to listen on.")] = [DEFAULT_ENDPOINT]
    connect: Annotated[Endpoints, Field(description="zenoh endpoints to connect to.")] = []
    config_file: Annotated[
        Path | None,
        Field(description="zenoh configuration file (JSON5, as zenohd's -c takes it): TLS, user/password, access."),
    ] = None

    @model_validator(mode="before")
    @classmethod
    def _defaults(cls, values: Any) -> Any:
        if not isinstance(values, dict) or values.get("config_file") is not None:
            return values
        listen, connect = service_endpoints(values.get("mode", "peer"))
        return {"listen": listen, "connect": connect} | values

    @field_validator("config_file")
    @classmethod
    def _loads(cls, value: Path | None) -> Path | None:
        if value is not None:
            load_config(value)
        return value

    def session(self) -> tuple[Mode, list[str], list[str]]:
        """The session's mode and endpoints: those set, else the configuration file's, else the defaults."""
        given = self.model_fields_set
        return resolve(
            self.config_file,
            self.mode if "mode" in given else None,
            self.listen if "listen" in given else None,
            self.connect if "connect" in given else None,
            service_endpoints,
        )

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
    shutdown_grace_s: Annotated[
        float,
        Field(
            gt=0,
            le=600,
            allow_inf_nan=False,
            description="Seconds to finish in-flight work after SIGTERM (below Docker's 10 s stop timeout).",
        ),
    ] = 8.0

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
