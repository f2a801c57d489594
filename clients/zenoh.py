"""The robot-side client of the planning service over zenoh: queries (plan, evaluate, the PR2's URDF) and pub/sub
(submit).

Results are the wire schema's models; an error answer raises `ServiceError` with its status and `ErrorBody`, as
the HTTP client does. A query that no planner answers (none is running, or the one asked went away before
answering) is retried with exponential backoff, then raises `NoPlannerError`; no answer within `timeout_s`
raises `PlannerTimeoutError` and is not retried (the planner may still be computing it). Queries ask for one
answer: `QueryTarget.BEST_MATCHING` delivers them to one of the planners (they declare complete queryables).
This module imports zenoh, pydantic and the wire modules only, never torch.
"""

from __future__ import annotations

import logging
import threading
import time
import uuid
from concurrent.futures import Future
from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Set, Type, TypeVar, Union

import zenoh
from pydantic import BaseModel, ValidationError

from clients.errors import ClientError, ServiceError
from clients.retry import RETRIED_STATUSES, Retry
from service.wire import EvaluateRequest, EvaluateResponse, PlanRequest, PlanResponse
from service.wire.fit import FitRequest, FitResponse
from service.wire.zenoh import (
    ALIVE,
    DEFAULT_ENDPOINT,
    EVALUATE_KEY,
    FIT_KEY,
    PLAN_KEY,
    PLANS,
    PR2_URDF_KEY,
    URDF_ENCODING,
    Mode,
    chunk,
    init_logging,
    open_session,
    plan_key,
    planner_key,
    request_key,
    resolve,
    retry_after_of,
    session_config,
    status_of,
)

JSON = "application/json"
M = TypeVar("M", bound=BaseModel)
logger = logging.getLogger("clients.zenoh")


class NoPlannerError(ClientError, ConnectionError):
    """No planner answered, after every retry."""


class PlannerTimeoutError(ClientError, TimeoutError):
    """A planner took the query but gave no answer within the client's timeout."""


def answer(model: Type[M], status: Optional[int], payload: bytes) -> M:
    """The response model of a 200 answer; ServiceError for any other."""
    if status == 200:
        return model.model_validate_json(payload)
    raise ServiceError.from_payload(status or 0, payload, "zenoh")


def matching(publisher: zenoh.Publisher) -> bool:
    """Whether any subscriber matches (the stubs say `matching_status` is a bool; it is a `MatchingStatus`)."""
    status: Any = publisher.matching_status
    return bool(status.matching)


class ZenohClient:
    """A blocking client: `with ZenohClient(["tcp/127.0.0.1:7447"]) as client: client.plan(PlanRequest(...))`.

    Its session is a peer connecting to `connect` (`tcp/127.0.0.1:7447` by default) and listening on `listen`
    (none by default), or a client of a router with `mode="client"`; multicast scouting is off. `config_file`: a
    zenoh configuration file (TLS, user/password, ...; ZenohConfigError if zenoh cannot read it), whose mode and
    endpoints stand for those not given. Open it after any fork, in the process that uses it.
    """

    def __init__(
        self,
        connect: Optional[Sequence[str]] = None,
        *,
        mode: Optional[Mode] = None,
        listen: Optional[Sequence[str]] = None,
        timeout_s: float = 60.0,
        retry: Retry = Retry(retries=5),
        config_file: Union[str, PathLike, None] = None,
    ):
        self.timeout_s, self.retry = timeout_s, retry
        init_logging(None)  # zenoh's own logs on stdout only if RUST_LOG asks: stdout is the robot's output
        chosen, listen, connect = resolve(config_file, mode, listen, connect, lambda _: ([], [DEFAULT_ENDPOINT]))
        self.session = open_session(session_config(chosen, listen, connect, config_file), config_file)
        self._lock = threading.Lock()
        self._subscribers: Dict[str, zenoh.Subscriber[None]] = {}
        self._pending: Dict[str, Future] = {}
        self._alive: Set[str] = set()
        self._turn = 0
        self._liveliness = self.session.liveliness().declare_subscriber(f"{ALIVE}/*", self._on_alive, history=True)

    def plan(self, request: PlanRequest) -> PlanResponse:
        """The ranked plans, from the next planner in turn (see `spread`)."""
        return self.spread("plan", PLAN_KEY, request.model_dump_json().encode(), PlanResponse)

    def evaluate(self, request: EvaluateRequest) -> EvaluateResponse:
        """One candidate in full detail, from the next planner in turn (see `spread`)."""
        return self.spread("evaluate", EVALUATE_KEY, request.model_dump_json().encode(), EvaluateResponse)

    def fit(self, request: FitRequest) -> FitResponse:
        """A person's choice model fitted to observed handovers, from the next planner in turn (see `spread`)."""
        return self.spread("fit", FIT_KEY, request.model_dump_json().encode(), FitResponse)

    def spread(self, operation: str, shared_key: str, payload: bytes, model: Type[M]) -> M:
        """Query the planners seen alive in turn (round robin over their own keys, `planner_key`), so that several
        planners share the load; while none is seen, or when the one in turn does not answer (it has just gone),
        the shared key, which zenoh routes to any planner, with the client's retries."""
        with self._lock:
            alive = sorted(self._alive)
            self._turn += 1
            turn = self._turn
        if alive:
            own = planner_key(alive[turn % len(alive)], operation)
            try:
                result = self._ask(own, own, payload, retries=0)
                if status_of(result.encoding) not in RETRIED_STATUSES:  # a busy planner: ask any other
                    return answer(model, status_of(result.encoding), result.payload.to_bytes())
            except NoPlannerError:
                logger.info("planner %s did not answer; asking on %s", own, shared_key)
        return self.query(shared_key, payload, model)

    def _on_alive(self, sample: zenoh.Sample) -> None:
        """On zenoh's thread: a planner's liveliness token appeared (PUT) or went (DELETE)."""
        instance = str(sample.key_expr).rsplit("/", 1)[-1]
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive.add(instance)
            else:
                self._alive.discard(instance)

    def pr2_urdf(self, torso: Optional[float] = None) -> str:
        """Query `handover/v1/models/pr2.urdf?torso=...`: the URDF of the PR2's right arm that the planner plans
        with (as HTTP's GET /v1/models/pr2.urdf; the planner's default torso lift where not given), e.g. for
        `clients.executor.arm_model`; ServiceError 422 for a torso lift out of range."""
        selector = zenoh.Selector(PR2_URDF_KEY, {} if torso is None else {"torso": repr(float(torso))})
        result = self._ask(PR2_URDF_KEY, selector, None)
        if isinstance(result, zenoh.Sample) and str(result.encoding) == URDF_ENCODING:
            return result.payload.to_string()
        raise ServiceError.from_payload(status_of(result.encoding) or 0, result.payload.to_bytes(), "zenoh")

    def query(self, key: str, payload: bytes, model: Type[M]) -> M:
        """Send `payload` (JSON bytes) to the planner on `key` and read its answer as `model`; a planner shedding
        load (503, 429) is asked again after the wait its answer gives, within the client's retries."""
        for attempt in range(self.retry.retries + 1):
            result = self._ask(key, key, payload)
            status = status_of(result.encoding)
            if status not in RETRIED_STATUSES or attempt == self.retry.retries:
                break
            delay = self.retry.delay(attempt, retry_after_of(result.encoding))
            logger.warning("the planner on %s is busy (%s); retrying in %.2f s", key, status, delay)
            time.sleep(delay)
        return answer(model, status, result.payload.to_bytes())

    def _ask(
        self, key: str, selector: Union[str, zenoh.Selector], payload: Optional[bytes], retries: Optional[int] = None
    ) -> Union[zenoh.Sample, zenoh.ReplyError]:
        """The first answer to a query of `selector` (on `key`), with `payload` as JSON if any; retried while no
        planner answers (NoPlannerError after the last try), PlannerTimeoutError on zenoh's query timeout."""
        retries = self.retry.retries if retries is None else retries
        for attempt in range(retries + 1):
            replies = self.session.get(
                selector,
                payload=payload,
                encoding=JSON if payload is not None else None,
                target=zenoh.QueryTarget.BEST_MATCHING,
                consolidation=zenoh.ConsolidationMode.NONE,
                timeout=self.timeout_s,
            )
            reply = next(replies, None)
            if reply is not None:
                result = reply.result
                if isinstance(result, zenoh.ReplyError) and status_of(result.encoding) is None:  # zenoh's timeout
                    raise PlannerTimeoutError(f"no answer on {key} within {self.timeout_s:g} s ({result.payload})")
                return result
            if attempt < retries:
                delay = self.retry.delay(attempt)
                logger.warning("no planner answered on %s; retrying in %.2f s", key, delay)
                time.sleep(delay)
        raise NoPlannerError(f"no planner answered on {key} in {retries + 1} tries")

    def submit(self, request: PlanRequest, robot_id: str, request_id: Optional[str] = None) -> Future:
        """Publish a plan request on `handover/v1/requests/{robot_id}/{request_id}` (a random id by default) and
        return at once: the future resolves with the plan published on `handover/v1/plans/{robot_id}/{request_id}`
        (or raises ServiceError). While no planner subscribes, retries as `query` does, then NoPlannerError."""
        request_id = uuid.uuid4().hex if request_id is None else chunk("request_id", request_id)
        future: Future = Future()
        key, answer_key = request_key(robot_id, request_id), plan_key(robot_id, request_id)
        with self._lock:
            if robot_id not in self._subscribers:
                self._subscribers[robot_id] = self.session.declare_subscriber(f"{PLANS}/{robot_id}/*", self._on_plan)
            self._pending[answer_key] = future
        publisher = self.session.declare_publisher(key, encoding=JSON)
        try:
            for attempt in range(self.retry.retries + 1):
                if matching(publisher):
                    publisher.put(request.model_dump_json())
                    return future
                if attempt < self.retry.retries:
                    delay = self.retry.delay(attempt)
                    logger.warning("no planner subscribes to %s; retrying in %.2f s", key, delay)
                    time.sleep(delay)
        finally:
            publisher.undeclare()
        with self._lock:
            del self._pending[answer_key]
        raise NoPlannerError(f"no planner subscribed to {key} in {self.retry.retries + 1} tries")

    def _on_plan(self, sample: zenoh.Sample) -> None:
        """On zenoh's thread: resolve the future of a pending request (answers to others are not ours)."""
        with self._lock:
            future = self._pending.pop(str(sample.key_expr), None)
        if future is None:
            return
        try:
            future.set_result(answer(PlanResponse, status_of(sample.encoding), sample.payload.to_bytes()))
        except (ServiceError, ValidationError) as error:
            future.set_exception(error)

    def planners(self, timeout_s: float = 3.0) -> List[str]:
        """The instances of the planners running now (their liveliness tokens `handover/v1/alive/{instance}`).

        While none has answered, asks again until `timeout_s` has passed: a session just opened may not have
        reached its peers yet.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            wait = max(0.05, min(0.5, deadline - time.monotonic()))
            replies = self.session.liveliness().get(f"{ALIVE}/*", timeout=wait)
            found = sorted(str(r.ok.key_expr).rsplit("/", 1)[-1] for r in replies if r.ok is not None)
            if found or time.monotonic() >= deadline:
                return found

    def close(self) -> None:
        """Undeclare the subscribers, cancel the pending futures and close the session."""
        with self._lock:
            subscribers, self._subscribers = list(self._subscribers.values()), {}
            pending, self._pending = list(self._pending.values()), {}
        self._liveliness.undeclare()
        for subscriber in subscribers:
            subscriber.undeclare()
        for future in pending:
            future.cancel()
        self.session.close()

    def __enter__(self) -> ZenohClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
