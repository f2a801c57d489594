"""Settings of the HTTP service, read from `HANDOVER_*` environment variables (pure pydantic, no torch)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

ENV_PREFIX = "HANDOVER_"


class Settings(BaseModel):
    """What a server runs with; each field `name` is read from the variable `HANDOVER_<NAME>`."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    host: str = "127.0.0.1"
    port: Annotated[int, Field(ge=0, le=65535)] = 8000
    workers: Annotated[int, Field(ge=1, le=64, description="plans and evaluations computed at once")] = 2
    torch_threads: Annotated[
        int | None, Field(ge=1, le=64, description="torch intra-op threads of each worker; default cores // workers")
    ] = None
    max_candidates: Annotated[int, Field(ge=1, description="robot grasps x handover poses of one search")] = 500_000
    max_human_ik_targets: Annotated[int, Field(ge=1, description="human IK targets of one request")] = 2_000_000
    plan_time_budget_s: Annotated[
        float, Field(gt=0, allow_inf_nan=False, description="from arrival to answer, queueing included")
    ] = 30.0
    log_level: Literal["critical", "error", "warning", "info", "debug"] = "info"

    def intra_op_threads(self) -> int:
        """`torch_threads`, or the cores shared out among the workers, so that busy workers never oversubscribe
        the cores (OpenMP threads that wait for a busy core slow small torch operations tenfold)."""
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        return self.torch_threads or max(1, cores // self.workers)

    @staticmethod
    def env_name(field: str) -> str:
        return ENV_PREFIX + field.upper()

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> Settings:
        """Defaults overridden by the `HANDOVER_*` variables set; ValueError naming any bad variable."""
        environ = os.environ if environ is None else environ
        values = {name: environ[cls.env_name(name)] for name in cls.model_fields if cls.env_name(name) in environ}
        try:
            return cls.model_validate(values)
        except ValidationError as error:
            problems = "; ".join(f"{cls.env_name(str(e['loc'][0]))}: {e['msg']}" for e in error.errors())
            raise ValueError(f"bad service settings: {problems}") from error
