"""Where the viewer's plans come from: this process, through the service's runtime, or a running service over
HTTP (`--url`). Both answer in the wire schema, so the viewer draws either the same way."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, TypeVar

import httpx

from clients.errors import ClientError
from clients.http import HandoverClient
from service.errors import HandoverError
from service.runtime import models
from service.runtime.catalog import builtin_object, object_summaries
from service.runtime.planning import run_evaluate, run_plan
from service.wire import (
    EvaluateRequest,
    EvaluateResponse,
    ObjectSpec,
    ObjectSummary,
    PersonSpec,
    PlanRequest,
    PlanResponse,
    RobotSpec,
)

T = TypeVar("T")


class PlanSource(Protocol):
    """What the viewer asks of a planner."""

    def objects(self) -> list[ObjectSummary]: ...
    def object_spec(self, name: str) -> ObjectSpec: ...
    def plan(self, request: PlanRequest) -> PlanResponse: ...
    def evaluate(self, request: EvaluateRequest) -> EvaluateResponse: ...
    def human_urdf(self, person: PersonSpec) -> str: ...
    def pr2_urdf(self, robot: RobotSpec) -> str: ...


class LocalSource:
    """Plans in this process with `run_plan` and `run_evaluate`, as the service's workers do."""

    def objects(self) -> list[ObjectSummary]:

        return object_summaries()

    def object_spec(self, name: str) -> ObjectSpec:

        return builtin_object(name)

    def plan(self, request: PlanRequest) -> PlanResponse:

        return run_plan(request)

    def evaluate(self, request: EvaluateRequest) -> EvaluateResponse:

        return run_evaluate(request)

    def human_urdf(self, person: PersonSpec) -> str:

        return models.human_urdf(person)

    def pr2_urdf(self, robot: RobotSpec) -> str:

        return models.pr2_urdf(robot)


class SourceError(HandoverError):
    """The running service the viewer plans on cannot be reached, or answered with an error."""


class RemoteSource:
    """Plans on a running service over HTTP (`clients.http.HandoverClient`); checks at once that it answers."""

    def __init__(self, url: str, timeout_s: float = 120.0):
        self.url = url
        self.client = HandoverClient(url, timeout_s=timeout_s)
        self._call(self.client.health)

    def _call(self, method: Callable[..., T], *args: Any) -> T:
        try:
            return method(*args)
        except (httpx.HTTPError, ClientError) as error:
            raise SourceError(f"the service at {self.url}: {error}") from error

    def objects(self) -> list[ObjectSummary]:
        return self._call(self.client.objects)

    def object_spec(self, name: str) -> ObjectSpec:
        return self._call(self.client.object_spec, name)

    def plan(self, request: PlanRequest) -> PlanResponse:
        return self._call(self.client.plan, request)

    def evaluate(self, request: EvaluateRequest) -> EvaluateResponse:
        return self._call(self.client.evaluate, request)

    def human_urdf(self, person: PersonSpec) -> str:
        return self._call(self.client.human_urdf, person.stature, person.side)

    def pr2_urdf(self, robot: RobotSpec) -> str:
        return self._call(self.client.pr2_urdf, robot.torso)
