"""The zenoh adapter: queryables for plans, evaluations, fits of a person's model and the PR2's URDF, a
subscriber for published plan requests, and a liveliness token, over the runtime's planning service (the same
admission, time budget and compute pool as HTTP).

One session per process, opened in the app's lifespan (so after any fork of a process manager). zenoh runs
callbacks on its own threads: they only hand the query or sample to the event loop, where it is parsed, admitted
and computed on the pool, then answered on the queryable's own key (never the query's, which may be a glob).
Closing undeclares the token, queryables and subscriber first, lets the requests in flight answer, then closes
the session, so a process never hangs at exit.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable, Coroutine
from functools import partial
from typing import Any, Protocol, TypeVar

import anyio
import zenoh
from prometheus_client import Counter
from pydantic import BaseModel, ValidationError

from service.runtime.decoding import body_too_large, decode
from service.runtime.errors import InvalidRequestError
from service.runtime.models import pr2_urdf
from service.runtime.replies import INTERNAL, error_reply, one, validation_details
from service.runtime.service import PlanningService
from service.wire import EvaluateRequest, PlanRequest, RobotSpec
from service.wire.fit import FitRequest
from service.wire.zenoh import (
    EVALUATE_KEY,
    FIT_KEY,
    PLAN_KEY,
    PLANS,
    PR2_URDF_KEY,
    REQUESTS,
    REQUESTS_SUBSCRIPTION,
    URDF_ENCODING,
    alive_key,
    encoding,
    init_logging,
    open_session,
    planner_key,
    session_config,
)

M = TypeVar("M", bound=BaseModel)
Compute = Callable[[bytes | None, float], Awaitable[BaseModel | str]]
Job = Callable[[], Coroutine[Any, Any, None]]
SHUTTING_DOWN = one(503, "shutting_down", "the planner is shutting down; ask another one or try again")
logger = logging.getLogger("service.zenoh")


class Declared(Protocol):
    """A queryable, subscriber or liveliness token."""

    def undeclare(self) -> Any: ...


class ZenohBridge:
    """`async with ZenohBridge(planning) as bridge:` serves until the block ends (`planning` started)."""

    def __init__(self, planning: PlanningService):
        self.planning = planning
        self.answers = Counter(
            "handover_zenoh_answers",
            "Answers given over zenoh, by key (plan, evaluate, fit, requests, pr2.urdf) and status.",
            ["key", "status"],
            registry=planning.telemetry.registry,
        )
        self.tasks: set[asyncio.Task[None]] = set()
        self.entities: list[Declared] = []
        self.closing = False

    async def __aenter__(self) -> ZenohBridge:
        self.loop = asyncio.get_running_loop()
        z = self.planning.settings.zenoh
        init_logging("error")  # zenoh's own logs, as RUST_LOG says
        mode, listen, connect = z.session()
        config = session_config(mode, listen, connect, z.config_file)
        self.session = await anyio.to_thread.run_sync(open_session, config, z.config_file)
        self.instance = str(self.session.zid())
        declare = self.session.declare_queryable
        own_plan, own_evaluate = planner_key(self.instance, "plan"), planner_key(self.instance, "evaluate")
        own_fit = planner_key(self.instance, "fit")
        self.entities = [
            declare(PLAN_KEY, partial(self._on_query, PLAN_KEY, self.plan), complete=True),
            declare(EVALUATE_KEY, partial(self._on_query, EVALUATE_KEY, self.evaluate), complete=True),
            declare(own_plan, partial(self._on_query, own_plan, self.plan), complete=True),
            declare(own_evaluate, partial(self._on_query, own_evaluate, self.evaluate), complete=True),
            declare(FIT_KEY, partial(self._on_query, FIT_KEY, self.fit), complete=True),
            declare(own_fit, partial(self._on_query, own_fit, self.fit), complete=True),
            declare(PR2_URDF_KEY, self._on_urdf_query, complete=True),
            self.session.declare_subscriber(REQUESTS_SUBSCRIPTION, self._on_request),
            self.session.liveliness().declare_token(alive_key(self.instance)),
        ]
        configured = f", configuration file {z.config_file}" if z.config_file else ""
        logger.info("zenoh %s %s: listen %s, connect %s%s", mode, alive_key(self.instance), listen, connect, configured)
        return self

    async def __aexit__(self, *exc: object) -> None:
        self.closing = True
        for entity in reversed(self.entities):
            entity.undeclare()
        await asyncio.sleep(0)  # run the hand-overs scheduled before the undeclarations: they are refused
        if self.tasks:  # the requests in flight answer within the grace; the rest are cancelled
            _, late = await asyncio.wait(set(self.tasks), timeout=self.planning.settings.shutdown_grace_s)
            for task in late:
                task.cancel()
        self.session.close()
        logger.info("zenoh session %s closed", self.instance)

    # Callbacks, on zenoh's threads: no work beyond handing over to the event loop.

    def _bounded(self, payload: zenoh.ZBytes | None) -> bytes | None:
        """The payload's bytes; None (answered 413 on the event loop) past the body-size limit, not copied."""
        if payload is None:
            return b""
        return payload.to_bytes() if len(payload) <= self.planning.settings.limits.max_body_bytes else None

    def _on_query(self, key: str, compute: Compute, query: zenoh.Query) -> None:
        arrival = time.perf_counter()
        payload = self._bounded(query.payload)
        self._hand_over(partial(self._answer_query, query, key, compute, payload, arrival), query)

    def _on_urdf_query(self, query: zenoh.Query) -> None:
        arrival = time.perf_counter()
        torso = query.parameters.get("torso")
        self._hand_over(partial(self._answer_urdf, query, partial(self.pr2_urdf, torso), arrival), query)

    def _on_request(self, sample: zenoh.Sample) -> None:
        if sample.kind != zenoh.SampleKind.PUT:
            return
        arrival = time.perf_counter()
        answer_key = PLANS + str(sample.key_expr).removeprefix(REQUESTS)
        payload = self._bounded(sample.payload)
        self._hand_over(partial(self._answer_request, answer_key, payload, arrival), answer_key)

    def _hand_over(self, job: Job, refuse_to: zenoh.Query | str) -> None:
        try:
            self.loop.call_soon_threadsafe(self._start, job, refuse_to)
        except RuntimeError:  # the event loop is closed
            self._refuse(refuse_to)

    # On the event loop.

    def _start(self, job: Job, refuse_to: zenoh.Query | str) -> None:
        if self.closing:
            self._refuse(refuse_to)
            return
        task = asyncio.create_task(job())
        self.tasks.add(task)
        task.add_done_callback(self.tasks.discard)

    def _refuse(self, to: zenoh.Query | str) -> None:
        body, status = SHUTTING_DOWN.body.model_dump_json(), SHUTTING_DOWN.status
        if isinstance(to, str):
            self.session.put(to, body, encoding=encoding(status))
        else:
            with to:
                to.reply_err(body, encoding=encoding(status))

    async def _answer_query(
        self, query: zenoh.Query, key: str, compute: Compute, payload: bytes | None, at: float
    ) -> None:
        with query:  # drops the query when answered: the querier's get ends without waiting for its timeout
            status, text, form = await self._answer(key, compute, payload, at)
            if status == 200:
                query.reply(key, text, encoding=form)
            else:
                query.reply_err(text, encoding=form)

    async def _answer_urdf(self, query: zenoh.Query, compute: Compute, at: float) -> None:
        with query:
            status, text, form = await self._answer(PR2_URDF_KEY, compute, b"", at)
            if status == 200:
                query.reply(PR2_URDF_KEY, text, encoding=URDF_ENCODING)
            else:
                query.reply_err(text, encoding=form)

    async def _answer_request(self, answer_key: str, payload: bytes | None, at: float) -> None:
        _, text, form = await self._answer(REQUESTS, self.plan, payload, at)
        self.session.put(answer_key, text, encoding=form)

    async def _answer(self, key: str, compute: Compute, payload: bytes | None, arrival: float) -> tuple[int, str, str]:
        """(status, text, encoding): the response (JSON, or a URDF), or the error body HTTP gives for the same
        request, with its Retry-After in the encoding where HTTP sends one."""
        retry_after_s = None
        try:
            result = await compute(payload, arrival)
            status, text = 200, result if isinstance(result, str) else result.model_dump_json()
        except Exception as error:
            reply = error_reply(error, self.planning.settings)
            if reply is None:
                logger.exception("internal error on zenoh %s", key)
                reply = INTERNAL
            status, text, retry_after_s = reply.status, reply.body.model_dump_json(), reply.retry_after_s
        self.answers.labels(key.rsplit("/", 1)[-1], str(status)).inc()
        return status, text, encoding(status, retry_after_s)

    async def _decode(self, model: type[M], payload: bytes | None) -> M:
        if payload is None:
            raise body_too_large(self.planning.settings.limits)
        return await decode(model, payload)

    async def plan(self, payload: bytes | None, arrival: float) -> str:
        return await self.planning.plan_json(await self._decode(PlanRequest, payload), arrival)

    async def evaluate(self, payload: bytes | None, arrival: float) -> str:
        return await self.planning.evaluate_json(await self._decode(EvaluateRequest, payload), arrival)

    async def fit(self, payload: bytes | None, arrival: float) -> str:
        return await self.planning.fit_json(await self._decode(FitRequest, payload), arrival)

    async def pr2_urdf(self, torso: str | None, payload: bytes | None, arrival: float) -> str:
        """The URDF of the planner's PR2 arm (`kinematics.PR2Arm`) at the query's `torso` (the wire's default if
        none; validated as HTTP's query parameter), built off the event loop."""
        try:
            spec = RobotSpec() if torso is None else RobotSpec.model_validate({"torso": torso})
        except ValidationError as error:
            errors = [{**e, "loc": ("query", *e["loc"])} for e in error.errors()]
            raise InvalidRequestError(validation_details(errors, None)) from error
        return await anyio.to_thread.run_sync(pr2_urdf, spec)
