"""Robot-side scenarios of the zenoh tests, each run in its own interpreter by `tests.zenoh_live`:

    python -m tests.zenoh_robot SCENARIO '[ARGS as JSON]'    (or - to read them from stdin)

Each opens a `ZenohClient` (a peer connecting to the planners' endpoints), prints its result as one JSON line
last, and closes the client before it returns.
"""

from __future__ import annotations

import json
import logging
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import zenoh

from clients.executor import Keys, arm_model, current_state
from clients.messages import Duration, Header, JointState
from clients.ros import encode
from clients.zenoh import NoPlannerError, PlannerTimeoutError, Retry, ServiceError, ZenohClient
from service.wire import EvaluateRequest, EvaluateResponse, PlanRequest, PlanResponse
from service.wire.fit import FitRequest, FitResponse
from service.wire.zenoh import (
    EVALUATE_KEY,
    FIT_KEY,
    PLAN_KEY,
    PLANS,
    PR2_URDF_KEY,
    request_key,
    session_config,
    status_of,
)
from tests.zenoh_live import endpoint, free_port

QUICK_RETRY = Retry(retries=100, backoff_s=0.05, max_backoff_s=0.5)
HANDOVER_ROBOT = Path(sys.executable).with_name("handover-robot")


class Retries(logging.Handler):
    """Counts the client's warnings that it retries."""

    def __init__(self) -> None:
        super().__init__()
        self.count = 0

    def emit(self, record: logging.LogRecord) -> None:
        self.count += "retrying" in record.getMessage()


def outcome(call: Callable[[], Any]) -> dict[str, Any]:
    """{"ok": the response as JSON} or {"status", "body"} of a ServiceError."""
    try:
        return {"ok": call().model_dump(mode="json")}
    except ServiceError as error:
        return {"status": error.status_code, "body": None if error.body is None else error.body.model_dump()}


def round_trip(endpoints: list[str], plan: dict[str, Any]) -> dict[str, Any]:
    """A plan, then an evaluation of its best candidate, a fit of the person who took its likeliest grasp, and
    the planners' instances."""
    with ZenohClient(endpoints, retry=QUICK_RETRY, timeout_s=60) as client:
        request = PlanRequest.model_validate(plan)
        response = client.plan(request)
        best = response.plans[0]
        evaluation = client.evaluate(
            EvaluateRequest(
                **request.model_dump(include={"object", "goals", "human_resolution", "robot_resolution"}),
                world_T_object=best.world_T_object,
                object_T_tool=best.object_T_tool,
            )
        )
        observed = {
            **request.model_dump(mode="json", include={"object"}),
            "world_T_object": best.world_T_object.model_dump(),
            "object_T_tool": best.object_T_tool.model_dump(),
            "grasp": best.grasp_distribution[0].grasp,
        }
        fit = client.fit(
            FitRequest.model_validate({"observations": [observed], "human_resolution": plan["human_resolution"]})
        )
        return {
            "plan": response.model_dump(mode="json"),
            "evaluation": evaluation.model_dump(mode="json"),
            "fit": fit.model_dump(mode="json"),
            "planners": client.planners(),
        }


def raw_queries(endpoints: list[str], payloads: list[list[str]]) -> list[dict[str, Any]]:
    """Each payload ([operation, its bytes in hex], sent as they are) to `handover/v1/plan`,
    `handover/v1/evaluate` or `handover/v1/fit`, in turn."""
    keys = {
        "plan": (PLAN_KEY, PlanResponse),
        "evaluate": (EVALUATE_KEY, EvaluateResponse),
        "fit": (FIT_KEY, FitResponse),
    }
    with ZenohClient(endpoints, retry=QUICK_RETRY, timeout_s=60) as client:
        return [outcome(lambda key=keys[op], p=p: client.query(key[0], bytes.fromhex(p), key[1])) for op, p in payloads]


def relay(endpoints: list[str]) -> dict[str, int]:
    """Each line of stdin ([operation, payload bytes in hex]) as a query, its answer (as `raw_queries` gives it)
    as a line of stdout, until stdin closes: how many it relayed."""
    keys = {
        "plan": (PLAN_KEY, PlanResponse),
        "evaluate": (EVALUATE_KEY, EvaluateResponse),
        "fit": (FIT_KEY, FitResponse),
    }
    count = 0
    with ZenohClient(endpoints, retry=QUICK_RETRY, timeout_s=60) as client:
        for line in sys.stdin:
            operation, text = json.loads(line)
            key, model = keys[operation]
            payload = bytes.fromhex(text)
            answer = outcome(lambda k=key, p=payload, m=model: client.query(k, p, m))
            print(json.dumps(answer), flush=True)
            count += 1
    return {"relayed": count}


def raw_published(endpoints: list[str], payloads: list[str]) -> list[dict[str, Any]]:
    """Each payload (bytes in hex) published as a plan request of robot `raw`, in turn: the answer on its plan
    key, read as `outcome` reads an answer."""
    with ZenohClient(endpoints, retry=QUICK_RETRY, timeout_s=60) as client:
        answers: list[zenoh.Sample] = []
        arrived = threading.Semaphore(0)

        def on_plan(sample: zenoh.Sample) -> None:
            answers.append(sample)
            arrived.release()

        subscriber = client.session.declare_subscriber(f"{PLANS}/raw/*", on_plan)
        results = []
        try:
            for number, payload in enumerate(payloads):
                publisher = client.session.declare_publisher(request_key("raw", str(number)))
                deadline = time.monotonic() + 30
                while not publisher.matching_status.matching:  # a planner subscribes
                    assert time.monotonic() < deadline, "no planner subscribed"
                    time.sleep(0.05)
                publisher.put(bytes.fromhex(payload))
                publisher.undeclare()
                assert arrived.acquire(timeout=60), "no answer"
                sample = answers.pop()
                status, body = status_of(sample.encoding), sample.payload.to_bytes()
                results.append(
                    {"ok": json.loads(body)} if status == 200 else {"status": status, "body": json.loads(body)}
                )
        finally:
            subscriber.undeclare()
        return results


def oversized(endpoints: list[str], size: int, plan: dict[str, Any]) -> dict[str, Any]:
    """A plan payload of `size` bytes (a JSON request padded with goal names), then a small plan: the answers and
    how long the first took."""
    head, tail = b'{"object": "mug", "goals": [', b'"b"]}'
    payload = head + b'"a", ' * ((size - len(head) - len(tail)) // 5) + tail
    with ZenohClient(endpoints, retry=QUICK_RETRY, timeout_s=60) as client:
        start = time.perf_counter()
        refused = outcome(lambda: client.query(PLAN_KEY, payload, PlanResponse))
        seconds = time.perf_counter() - start
        after = outcome(lambda: client.plan(PlanRequest.model_validate(plan)))
    return {"refused": refused, "seconds": seconds, "after": "ok" in after}


def spread(endpoints: list[str], mode: str, plan: dict[str, Any], count: int) -> dict[str, Any]:
    """`count` plans from one client (of `mode`): whether each was answered, and the planners it saw."""
    with ZenohClient(endpoints, mode=mode, retry=QUICK_RETRY, timeout_s=60) as client:  # type: ignore[arg-type]
        seen = client.planners()
        deadline = time.monotonic() + 10
        while len(seen) < 2 and time.monotonic() < deadline:  # both planners' tokens reach the client's session
            time.sleep(0.1)
            seen = client.planners()
        time.sleep(0.5)  # and the client's own liveliness subscriber
        answered = [len(client.plan(PlanRequest.model_validate(plan)).plans) for _ in range(count)]
    return {"planners": seen, "answered": answered}


def pubsub(endpoints: list[str], robot_id: str, plans: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Submit every plan request at once, then wait for each answer."""
    with ZenohClient(endpoints, retry=QUICK_RETRY) as client:
        futures = [client.submit(PlanRequest.model_validate(p), robot_id, f"request-{i}") for i, p in enumerate(plans)]
        return [outcome(lambda f=f: f.result(timeout=60)) for f in futures]


def timeout(endpoints: list[str], plan: dict[str, Any], timeout_s: float) -> str:
    """A query with a client timeout shorter than the plan takes: the error's type."""
    with ZenohClient(endpoints, retry=QUICK_RETRY, timeout_s=timeout_s) as client:
        try:
            client.plan(PlanRequest.model_validate(plan))
        except PlannerTimeoutError as error:
            return type(error).__name__
        return "answered"


def nobody(endpoints: list[str], plan: dict[str, Any]) -> list[str]:
    """A query and a published request where no planner runs, with two quick retries: the errors' types."""
    with ZenohClient(endpoints, retry=Retry(retries=2, backoff_s=0.01)) as client:
        request = PlanRequest.model_validate(plan)
        errors = []
        for call in (lambda: client.plan(request), lambda: client.submit(request, "pr2")):
            try:
                call()
            except NoPlannerError as error:
                errors.append(type(error).__name__)
        return errors


def share_keys(endpoints: list[str], plan: dict[str, Any]) -> dict[str, Any]:
    """With several planners: their instances, how many answer one query of the client's kind and one to all,
    and the client's answer."""
    with ZenohClient(endpoints, retry=QUICK_RETRY, timeout_s=60) as client:
        payload = PlanRequest.model_validate(plan).model_dump_json()

        def answers(target: zenoh.QueryTarget) -> list[int | None]:
            none = zenoh.ConsolidationMode.NONE  # the default would merge the answers: they share a key
            replies = client.session.get(PLAN_KEY, payload=payload, target=target, consolidation=none, timeout=60)
            return [status_of(r.result.encoding) for r in replies]

        return {
            "planners": client.planners(),
            "best_matching": answers(zenoh.QueryTarget.BEST_MATCHING),
            "all": answers(zenoh.QueryTarget.ALL),
            "plans": len(client.plan(PlanRequest.model_validate(plan)).plans),
        }


def urdf(endpoints: list[str], torsos: list[float], selectors: list[str]) -> dict[str, Any]:
    """The PR2's URDF from `ZenohClient.pr2_urdf` at each torso lift (its text, or the error's status and body),
    and the raw answers to queries of `handover/v1/models/pr2.urdf` with each selector's parameters as given."""
    with ZenohClient(endpoints, retry=QUICK_RETRY, timeout_s=60) as client:
        texts: list[dict[str, Any]] = []
        for torso in torsos:
            try:
                texts.append({"ok": client.pr2_urdf(torso)})
            except ServiceError as error:
                texts.append(
                    {"status": error.status_code, "body": None if error.body is None else error.body.model_dump()}
                )
        raw = []
        for parameters in selectors:
            replies = client.session.get(f"{PR2_URDF_KEY}?{parameters}" if parameters else PR2_URDF_KEY, timeout=60)
            results = [r.result for r in replies]
            raw.append([{"encoding": str(r.encoding), "payload": r.payload.to_string()} for r in results])
        return {"default": client.pr2_urdf(), "texts": texts, "raw": raw}


def controllers(endpoints: list[str], current: list[float], cli_args: list[str]) -> dict[str, Any]:
    """A stand-in for the PR2: a peer listening on its own endpoint that publishes the arm's joint state (at
    `current`, for the joints of the planner's PR2 URDF) and records the commands that `handover-robot plan
    CLI_ARGS`, connected to it and the planners, sends; with the command's exit code and error output."""
    with ZenohClient(endpoints, retry=QUICK_RETRY, timeout_s=60) as client:
        joint_names = list(arm_model(client.pr2_urdf()).joint_names)
    here = endpoint(free_port())
    session = zenoh.open(session_config("peer", [here], []))
    received: dict[str, list[Any]] = {}
    keys = Keys()

    def record(sample: zenoh.Sample) -> None:
        received.setdefault(str(sample.key_expr), []).append(json.loads(sample.payload.to_bytes()))

    subscribers = [session.declare_subscriber(key, record) for key in (keys.arm, keys.gripper)]
    state = JointState(name=["torso_lift_joint", *joint_names], position=[0.2, *current]).model_dump_json()
    stop = threading.Event()

    def publish_state() -> None:
        while not stop.wait(0.05):
            session.put("pr2/joint_states", state)

    publisher = threading.Thread(target=publish_state)
    publisher.start()
    connect = [arg for e in [*endpoints, here] for arg in ("--connect", e)]
    command = [str(HANDOVER_ROBOT), "plan", *cli_args, *connect]
    try:
        result = subprocess.run(command, capture_output=True, text=True, timeout=60)
    finally:
        stop.set()
        publisher.join()
        for subscriber in subscribers:
            subscriber.undeclare()
        session.close()
    return {"returncode": result.returncode, "stderr": result.stderr, "received": received, "joint_names": joint_names}


def joint_states(wire: str, bad: int) -> dict[str, Any]:
    """`current_state` in `wire` while another session publishes `bad` malformed messages on its key (then none: it
    times out), then while it publishes one good ROS 2 shaped state: the error, the warnings logged, the state."""
    warnings: list[str] = []
    handler = logging.Handler()
    handler.emit = lambda record: warnings.append(record.getMessage())  # type: ignore[method-assign]
    logging.getLogger("clients.executor").addHandler(handler)
    keys = Keys.of("pr2", wire)  # type: ignore[arg-type]
    here = endpoint(free_port())
    listener = zenoh.open(session_config("peer", [here], []))
    talker = zenoh.open(session_config("peer", [], [here]))
    good = encode(wire, JointState(header=Header(stamp=Duration(secs=7, nsecs=9)), name=["a"], position=[0.5]))  # type: ignore[arg-type]
    if wire == "json":
        good = b'{"header": {"stamp": {"sec": 7, "nanosec": 9}}, "name": ["a"], "position": [0.5]}'
    stop = threading.Event()

    def talk(payload: bytes, count: int | None) -> None:
        sent = 0
        while not stop.wait(0.01) and (count is None or sent < count):
            talker.put(keys.joint_states, payload)
            sent += 1

    try:
        time.sleep(0.5)  # the sessions meet
        bad_talker = threading.Thread(target=talk, args=(b"\x00\x01garbage", bad))
        bad_talker.start()
        try:
            current_state(listener, keys, 1.0 + bad * 0.01)
            error = ""
        except TimeoutError as timeout:
            error = str(timeout)
        bad_talker.join()
        good_talker = threading.Thread(target=talk, args=(good, None))
        good_talker.start()
        state = current_state(listener, keys, 10.0)
        stop.set()
        good_talker.join()
    finally:
        stop.set()
        talker.close()
        listener.close()
    return {"error": error, "warnings": warnings, "state": state.model_dump(mode="json")}


def across_restart(endpoints: list[str], plan: dict[str, Any], slow_plan: dict[str, Any]) -> dict[str, Any]:
    """A plan; once told on stdin (the planner is down by then), a plan that waits for the planner's restart,
    with how many times the client retried and the planners it saw before asking; once told again, a slow plan
    (the planner is told to stop while it computes it)."""
    retries = Retries()
    logging.getLogger("clients.zenoh").addHandler(retries)
    with ZenohClient(endpoints, retry=QUICK_RETRY, timeout_s=60) as client:
        request = PlanRequest.model_validate(plan)
        print(json.dumps({"first": len(client.plan(request).plans)}), flush=True)
        sys.stdin.readline()
        planners_before = client.planners()
        second = len(client.plan(request).plans)
        print(json.dumps({"second": second, "retries": retries.count, "planners_before": planners_before}), flush=True)
        sys.stdin.readline()
        return {"slow": outcome(lambda: client.plan(PlanRequest.model_validate(slow_plan)))}


SCENARIOS: dict[str, Callable[..., Any]] = {
    f.__name__: f
    for f in (
        round_trip,
        raw_queries,
        raw_published,
        relay,
        oversized,
        spread,
        pubsub,
        timeout,
        nobody,
        share_keys,
        urdf,
        controllers,
        joint_states,
        across_restart,
    )
}

if __name__ == "__main__":
    arguments = json.loads(sys.stdin.read() if sys.argv[2] == "-" else sys.argv[2])
    print(json.dumps(SCENARIOS[sys.argv[1]](*arguments)), flush=True)
