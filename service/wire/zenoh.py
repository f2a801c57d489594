"""The zenoh side of the wire: key expressions, how an answer says its status, and session configuration.

Shared by the service's bridge and the robot-side client; imports zenoh and nothing of the planner (no torch).
Payloads are the JSON of `service.wire`, exactly as over HTTP. Every answer (query reply, error reply,
publication) has the encoding `application/json;status=<HTTP-like status>`: 200 with the response model, any
other with an `ErrorBody`; only a URDF (`PR2_URDF_KEY`) is answered as `URDF_ENCODING`, its errors as any other.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from typing import Literal

import zenoh

PREFIX = "handover/v1"
PLAN_KEY = f"{PREFIX}/plan"
EVALUATE_KEY = f"{PREFIX}/evaluate"
REQUESTS = f"{PREFIX}/requests"
PLANS = f"{PREFIX}/plans"
ALIVE = f"{PREFIX}/alive"
PLANNERS = f"{PREFIX}/planners"
# The URDF of the PR2's right arm the planner plans with (selector parameter `torso`, metres), as HTTP's
# GET /v1/models/pr2.urdf: the robot side's arm model when it has no URDF file of its own.
PR2_URDF_KEY = f"{PREFIX}/models/pr2.urdf"
URDF_ENCODING = "application/xml"
REQUESTS_SUBSCRIPTION = f"{REQUESTS}/*/*"
CHUNK = re.compile(r"^[A-Za-z0-9_.\-]+$")
STATUS = re.compile(r"^application/json;status=(\d{3})(?:;retry-after=(\d+))?$")
DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
# Reconnect quickly to a restarted peer or router (zenoh's default waits 1 s, then up to 4 s, between tries).
RECONNECT = {"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}

Mode = Literal["peer", "client", "router"]


def chunk(name: str, value: str) -> str:
    """`value` as one chunk of a key expression (letters, digits, `_`, `.`, `-`); ValueError naming `name`."""
    if not CHUNK.match(value):
        raise ValueError(f"{name} must be letters, digits, '_', '.' or '-', got {value!r}")
    return value


def request_key(robot_id: str, request_id: str) -> str:
    """Where a robot publishes a plan request."""
    return f"{REQUESTS}/{chunk('robot_id', robot_id)}/{chunk('request_id', request_id)}"


def plan_key(robot_id: str, request_id: str) -> str:
    """Where the planner publishes the answer to the request published on `request_key(robot_id, request_id)`."""
    return f"{PLANS}/{chunk('robot_id', robot_id)}/{chunk('request_id', request_id)}"


def planner_key(instance: str, operation: str) -> str:
    """One planner's own key of an operation (`plan`, `evaluate`): clients spread their queries over the planners
    they see alive by querying these, instead of the shared key that zenoh routes to one fixed planner."""
    return f"{PLANNERS}/{chunk('instance', instance)}/{chunk('operation', operation)}"


def alive_key(instance: str) -> str:
    """The liveliness token of one planner process."""
    return f"{ALIVE}/{chunk('instance', instance)}"


def encoding(status: int, retry_after_s: int | None = None) -> str:
    """The encoding of an answer with `status` (and, from a planner shedding load, HTTP's Retry-After)."""
    return f"application/json;status={status}" + ("" if retry_after_s is None else f";retry-after={retry_after_s}")


def status_of(encoding: object) -> int | None:
    """The status an answer's encoding carries; None for an encoding of none of this service's answers."""
    match = STATUS.match(str(encoding))
    return int(match.group(1)) if match else None


def retry_after_of(encoding: object) -> int | None:
    """The seconds after which a planner shedding load says to try again, where its answer's encoding says."""
    match = STATUS.match(str(encoding))
    return int(match.group(2)) if match and match.group(2) else None


def session_config(mode: Mode, listen: Sequence[str], connect: Sequence[str]) -> zenoh.Config:
    """A zenoh configuration with exactly these endpoints (none implied) and multicast scouting off."""
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    config.insert_json5("connect/retry", json.dumps(RECONNECT))
    config.insert_json5("scouting/multicast/enabled", "false")
    return config
