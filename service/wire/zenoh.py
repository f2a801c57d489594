"""The zenoh side of the wire: key expressions, how an answer says its status, and session configuration.

Shared by the service's bridge and the robot-side client; imports zenoh and nothing of the planner (no torch).
Payloads are the JSON of `service.wire`, exactly as over HTTP. Every answer (query reply, error reply,
publication) has the encoding `application/json;status=<HTTP-like status>`: 200 with the response model, any
other with an `ErrorBody`; only a URDF (`PR2_URDF_KEY`) is answered as `URDF_ENCODING`, its errors as any other.
"""

from __future__ import annotations

import json
import os
import re
from typing import Any, Callable, List, Literal, Optional, Sequence, Tuple, Union

import zenoh

PREFIX = "handover/v1"
PLAN_KEY = f"{PREFIX}/plan"
EVALUATE_KEY = f"{PREFIX}/evaluate"
FIT_KEY = f"{PREFIX}/fit"  # a person's choice model fitted to observed handovers (service.wire.fit)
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
Defaults = Callable[[Mode], Tuple[List[str], List[str]]]  # a mode's listen and connect endpoints
RUST_SOURCE = re.compile(r" at \S+\.rs:\d+\.?$")  # where in zenoh's sources an error was raised
_logging_started: List[bool] = []


class ZenohConfigError(ValueError):
    """A zenoh configuration file that zenoh cannot read or open a session with; the message names the file and
    gives zenoh's reason."""


def zenoh_message(error: Exception) -> str:
    """zenoh's error message, without the place in its Rust sources."""
    return RUST_SOURCE.sub("", str(error))


def init_logging(default: Optional[str]) -> None:
    """Send zenoh's own logs to stdout as `RUST_LOG` says (e.g. `RUST_LOG=zenoh=debug`), else at `default`
    (None: no logs); once per process, the first call's default holding."""
    if not _logging_started:
        _logging_started.append(True)
        if default is None:
            zenoh.try_init_log_from_env()
        else:
            zenoh.init_log_from_env_or(default)


def load_config(path: Union[str, os.PathLike]) -> zenoh.Config:
    """A zenoh configuration file (JSON5, JSON or YAML, zenoh's own format, as `zenohd -c` takes it);
    ZenohConfigError naming it."""
    try:
        return zenoh.Config.from_file(os.fspath(path))
    except zenoh.ZError as error:
        raise ZenohConfigError(f"zenoh configuration file {path}: {zenoh_message(error)}") from error


def resolve(
    file: Union[str, os.PathLike, None],
    mode: Optional[Mode],
    listen: Optional[Sequence[str]],
    connect: Optional[Sequence[str]],
    defaults: Defaults,
) -> Tuple[Mode, List[str], List[str]]:
    """A session's mode and endpoints: each the one given (not None), else the configuration file's (an empty
    list in it counting as none), else `defaults(mode)`'s."""
    config, pristine = (zenoh.Config() if file is None else load_config(file)), zenoh.Config()

    def found(key: str) -> Any:
        value = json.loads(config.get_json(key))
        return None if value == json.loads(pristine.get_json(key)) else value

    chosen: Mode = mode or found("mode") or "peer"
    default_listen, default_connect = defaults(chosen)

    def endpoints(key: str, given: Optional[Sequence[str]], default: List[str]) -> List[str]:
        if given is not None:
            return list(given)
        value = found(key)
        value = value.get(chosen) if isinstance(value, dict) else value  # per-mode endpoints
        return list(value) if value else default

    return (
        chosen,
        endpoints("listen/endpoints", listen, default_listen),
        endpoints("connect/endpoints", connect, default_connect),
    )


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


def encoding(status: int, retry_after_s: Optional[int] = None) -> str:
    """The encoding of an answer with `status` (and, from a planner shedding load, HTTP's Retry-After)."""
    return f"application/json;status={status}" + ("" if retry_after_s is None else f";retry-after={retry_after_s}")


def status_of(encoding: object) -> Optional[int]:
    """The status an answer's encoding carries; None for an encoding of none of this service's answers."""
    match = STATUS.match(str(encoding))
    return int(match.group(1)) if match else None


def retry_after_of(encoding: object) -> Optional[int]:
    """The seconds after which a planner shedding load says to try again, where its answer's encoding says."""
    match = STATUS.match(str(encoding))
    return int(match.group(2)) if match and match.group(2) else None


def session_config(
    mode: Mode, listen: Sequence[str], connect: Sequence[str], file: Union[str, os.PathLike, None] = None
) -> zenoh.Config:
    """A zenoh configuration with this mode and exactly these endpoints (none implied): the configuration file's
    (TLS, user/password, access control, ...) if any, else zenoh's defaults, with multicast scouting off and quick
    reconnection unless the file sets them. ZenohConfigError naming a bad file."""
    config = zenoh.Config() if file is None else load_config(file)
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    if json.loads(config.get_json("connect/retry")) is None:
        config.insert_json5("connect/retry", json.dumps(RECONNECT))
    if json.loads(config.get_json("scouting/multicast/enabled")) is None:
        config.insert_json5("scouting/multicast/enabled", "false")
    return config


def open_session(config: zenoh.Config, file: Union[str, os.PathLike, None]) -> zenoh.Session:
    """A zenoh session; ZenohConfigError naming the configuration file if zenoh cannot open one with it (e.g. a
    missing certificate or password dictionary)."""
    try:
        return zenoh.open(config)
    except zenoh.ZError as error:
        if file is None:
            raise
        raise ZenohConfigError(f"zenoh configuration file {file}: {zenoh_message(error)}") from error
