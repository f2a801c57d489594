"""The compute pool: jobs (a picklable function and its arguments) on worker processes owned by the runtime, off
the event loop and off the API process's GIL.

- `size` workers, started with the 'spawn' method (the API process has zenoh's and uvicorn's threads: it never
  forks), each applying the thread policy of `service.runtime.threads` with `torch_threads` intra-op threads,
  importing `warm` and running `warm_up` once before it takes jobs.
- A job `fn(deadline, *args)` gets a `Deadline`: the job's deadline as a `time.perf_counter()` value of the
  worker (deadlines travel as `time.monotonic()` values, which are system-wide on Linux), that also counts as
  passed once the job is cancelled, through a flag the pool shares with that worker. The planner compares
  `time.perf_counter() > deadline` between its batches of work, so it stops cooperatively with no change of its
  own; a cancelled job that has not stopped within `cancel_grace_s` is killed with its worker.
- At most `max_queue` jobs wait for a worker (besides one for each worker still warming up); beyond that `run`
  refuses at once with OverloadedError (503 with a Retry-After). A waiting job is dropped when its caller's
  `disconnected()` turns true or its deadline passes; a running one is cancelled then (disconnected), or left to
  raise PlanningTimeoutError at its deadline.
- A worker that dies is replaced and its job raises WorkerLostError (500); one whose resident memory passes
  `max_rss_mb` after a job is replaced (memory a large request took goes back to the system).
- `stop(grace_s)` refuses new jobs, lets those accepted finish within the grace, then ends the workers.

Everything but the per-worker reader threads (which block on the workers' pipes and hand each message to the
event loop) runs on the event loop that `start`ed the pool. Importing this module loads no torch.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import importlib
import itertools
import logging
import math
import multiprocessing
import os
import pickle
import signal
import threading
import time
import traceback
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from multiprocessing.reduction import ForkingPickler
from typing import Any, Final, TypeVar

from service.core.errors import PlanningTimeoutError
from service.runtime.errors import CancelledRequestError, OverloadedError, ShuttingDownError, WorkerLostError
from service.runtime.telemetry import Telemetry

T = TypeVar("T")
Disconnected = Callable[[], Awaitable[bool]]
logger = logging.getLogger("service.runtime.pool")

POLL_S = 0.2  # how often a waiting caller asks whether its client went away
START_METHOD: Final = "spawn"  # never fork the API process: it has zenoh's and uvicorn's threads
MAX_RETRY_AFTER_S = 60
MAX_START_BACKOFF_S = 30.0
READER_POLL_S = 1.0  # how often an idle worker's reader looks whether the event loop is still there


class Deadline(float):
    """A job's deadline: a `time.perf_counter()` value of the worker that also counts as passed once the job is
    cancelled (its worker's shared flag set). Any comparison with a time (`time.perf_counter() > deadline`, and
    `deadline < now`, which Python asks the subclass first) sees it; arithmetic gives plain floats."""

    flag: Any

    def __new__(cls, value: float, flag: Any) -> Deadline:
        deadline = super().__new__(cls, value)
        deadline.flag = flag
        return deadline

    def cancelled(self) -> bool:
        return bool(self.flag.value)

    def passed(self) -> bool:
        return self.cancelled() or time.perf_counter() > float(self)

    def __lt__(self, other: float) -> bool:
        return self.cancelled() or float(self) < other

    def __le__(self, other: float) -> bool:
        return self.cancelled() or float(self) <= other

    def __gt__(self, other: float) -> bool:
        return not self.cancelled() and float(self) > other

    def __ge__(self, other: float) -> bool:
        return not self.cancelled() and float(self) >= other

    def __reduce__(self) -> tuple[Any, ...]:
        return float, (float(self),)


def _rss_bytes() -> int:
    """This process's resident memory now (Linux), or its peak where /proc is not there."""
    try:
        with open("/proc/self/statm") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def _portable(error: BaseException) -> tuple[Any, ...]:
    """An exception as (type, args, attributes, traceback) that unpickles into an equal one even where its
    `__init__` takes other arguments than its `args` (the service's errors keep fields of their own); a
    RuntimeError with its text where the type or its attributes do not pickle."""
    text = "".join(traceback.format_exception(error))
    portable: tuple[Any, ...] = (type(error), error.args, dict(getattr(error, "__dict__", {})), text)
    try:
        pickle.loads(ForkingPickler.dumps(portable))
    except Exception:
        portable = (RuntimeError, (f"{type(error).__name__}: {error}",), {}, text)
    return portable


class WorkerError(Exception):
    """An error of a worker that could not be rebuilt in this process as its own type (an internal error)."""


class RemoteTracebackError(Exception):
    """The traceback of an error raised in a worker, as the `__cause__` of the error re-raised here."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def _rebuilt(portable: tuple[Any, ...]) -> BaseException:
    """The worker's error, rebuilt here; an error whose type cannot be rebuilt without its constructor's
    arguments (pydantic's ValidationError) becomes a WorkerError (500) carrying the worker's traceback."""
    kind, args, attributes, text = portable
    cause = RemoteTracebackError(f"\n\nin the worker process:\n{text}")
    try:
        error: BaseException = kind.__new__(kind)
        error.args = args
        error.__dict__.update(attributes)
    except Exception:
        error = WorkerError(f"{kind.__module__}.{kind.__qualname__} in the worker")
    error.__cause__ = cause
    return error


def _worker_main(
    conn: Connection, flag: Any, torch_threads: int, warm: Sequence[str], warm_up: Callable[[], object] | None
) -> None:
    """A worker: the thread policy, warm imports and warm-up, "ready", then jobs until told to stop (None) or
    the pool's end of the pipe closes (the API process is gone)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole process group: the pool stops us
    from service.runtime.threads import configure

    configure(torch_threads)
    for name in warm:
        importlib.import_module(name)
    if warm_up is not None:
        warm_up()
    conn.send(("ready", os.getpid(), _rss_bytes()))
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        job_id, fn, args, deadline_monotonic = message
        deadline = Deadline(time.perf_counter() + (deadline_monotonic - time.monotonic()), flag)
        start = time.perf_counter()
        try:
            outcome: tuple[Any, ...] = ("ok", fn(deadline, *args))
            payload = ForkingPickler.dumps((job_id, *outcome, time.perf_counter() - start, _rss_bytes()))
        except BaseException as error:  # a bug or a refusal, or a result that does not pickle: the caller's error
            outcome = ("error", _portable(error))
            payload = ForkingPickler.dumps((job_id, *outcome, time.perf_counter() - start, _rss_bytes()))
        try:
            conn.send_bytes(payload)
        except (BrokenPipeError, OSError):
            return


@dataclass(eq=False)
class _Job:
    id: int
    fn: Callable[..., Any]
    args: tuple[Any, ...]
    deadline: float  # time.perf_counter() of this process
    future: asyncio.Future[Any]
    worker: _Worker | None = None
    cancelled: str | None = None  # "disconnected" or "deadline" once cancelled


@dataclass(eq=False)
class _Worker:
    number: int
    process: BaseProcess
    conn: Connection
    flag: Any
    ready: bool = False
    job: _Job | None = None
    leaving: str | None = None  # why it is being replaced or stopped: "memory", "stuck", "stop"
    kill_timer: asyncio.TimerHandle | None = None
    pid: int | None = None
    rss: int = 0
    exited: asyncio.Event = field(default_factory=asyncio.Event)


class ComputePool:
    """Jobs on `size` worker processes, at most `max_queue` (default 2 x size) waiting for one; `start` it on
    the event loop that awaits it."""

    def __init__(
        self,
        size: int,
        torch_threads: int,
        telemetry: Telemetry,
        *,
        max_queue: int | None = None,
        cancel_grace_s: float = 1.0,
        max_rss_mb: float = 1500,
        retry_after_s: float | None = None,
        warm: Sequence[str] = ("service.runtime.planning",),
        warm_up: Callable[[], object] | None = None,
    ):
        self.size = size
        self.torch_threads = torch_threads
        self.telemetry = telemetry
        self.max_queue = 2 * size if max_queue is None else max_queue
        self.cancel_grace_s = cancel_grace_s
        self.max_rss_bytes = max_rss_mb * 1024 * 1024
        self.retry_after_s = retry_after_s
        self.warm = tuple(warm)
        self.warm_up = warm_up
        self.context = multiprocessing.get_context(START_METHOD)
        self.workers: list[_Worker] = []
        self.queue: collections.deque[_Job] = collections.deque()
        self.loop: asyncio.AbstractEventLoop | None = None
        self.closing = False
        self.job_s: float | None = None  # moving average of job times, for Retry-After
        self._ids = itertools.count()
        self._numbers = itertools.count()
        self._changed: asyncio.Event | None = None
        self._start_failures = 0  # workers in a row that died before they were ready

    # The API.

    def start(self) -> None:
        """Start the workers (each warms up in its own process: this returns at once; jobs wait until one is
        ready)."""
        if self.loop is not None:
            return
        self.loop = asyncio.get_running_loop()
        self._changed = asyncio.Event()
        for _ in range(self.size):
            self._spawn()

    async def wait_ready(self, timeout_s: float = 120) -> None:
        """Until every worker is warm (TimeoutError past `timeout_s`)."""
        async with asyncio.timeout(timeout_s):
            while not self.closing:
                live = [w for w in self.workers if w.leaving is None]
                if len(live) >= self.size and all(w.ready for w in live):
                    return
                await self._wait_change()

    def stats(self) -> tuple[int, int]:
        """(running: workers computing a job, a cancelled one until it stops; waiting for a worker)."""
        return sum(1 for w in self.workers if w.job is not None), len(self.queue)

    def pids(self) -> list[int]:
        """The process ids of the live workers (ready or warming up)."""
        return [w.process.pid for w in self.workers if w.process.pid is not None and w.leaving is None]

    def retry_after(self) -> int:
        """Seconds a refused client should wait: `retry_after_s`, or about when the last job waiting now would
        start (the jobs ahead of it, at the average job time, over the workers), 1 to 60."""
        if self.retry_after_s is not None:
            return max(1, math.ceil(self.retry_after_s))
        job_s = self.job_s if self.job_s is not None else 1.0
        return min(MAX_RETRY_AFTER_S, max(1, math.ceil(job_s * (len(self.queue) + 1) / self.size)))

    async def run(
        self, fn: Callable[..., T], *args: Any, deadline: float = math.inf, disconnected: Disconnected | None = None
    ) -> T:
        """`fn(worker_deadline, *args)` on a worker: its result, or the error it raised (re-raised here, with the
        worker's traceback as its cause). `deadline` is a `time.perf_counter()` value; `disconnected()` is
        asked every `POLL_S` while the job waits or runs. Raises OverloadedError (the queue is full),
        ShuttingDownError, CancelledRequestError (disconnected), PlanningTimeoutError (the deadline passed while
        waiting; or the job's own, raised at its deadline; or the job did not stop within the grace after it),
        WorkerLostError."""
        if self.loop is None or self.closing:
            raise ShuttingDownError("the planner is shutting down; ask another one or try again")
        if len(self.queue) >= self.max_queue + self._warming() and self._idle() is None:
            self.telemetry.shed.inc()
            raise OverloadedError(len(self.queue), self.max_queue, self.size, self.retry_after())
        job = _Job(next(self._ids), fn, args, deadline, self.loop.create_future())
        self.queue.append(job)
        self._dispatch()
        with self.telemetry.computations.track_inprogress():
            try:
                return await self._watch(job, disconnected)
            except asyncio.CancelledError:
                self._cancel(job, "disconnected")
                raise

    async def stop(self, grace_s: float) -> None:
        """Refuse new jobs, let the accepted ones (waiting or running) finish within `grace_s`, then end the
        workers; jobs still there then raise ShuttingDownError."""
        if self.loop is None:
            return
        self.closing = True
        end = time.perf_counter() + grace_s
        while (self.queue or any(w.job is not None for w in self.workers)) and time.perf_counter() < end:
            await self._wait_change(end - time.perf_counter())
        for job in list(self.queue):
            self._resolve(job, ShuttingDownError("the planner shut down before a worker was free"))
        self.queue.clear()
        self._gauges()
        workers = list(self.workers)
        for worker in workers:
            self._end(worker, "stop")
        try:
            async with asyncio.timeout(5):
                for worker in workers:
                    await worker.exited.wait()
        except TimeoutError:
            logger.warning("workers %s did not exit; killed", [w.pid for w in workers if not w.exited.is_set()])
            for worker in workers:
                worker.process.kill()

    # Waiting for a job.

    async def _wait_change(self, timeout_s: float | None = None) -> None:
        assert self._changed is not None
        self._changed.clear()
        try:
            async with asyncio.timeout(timeout_s):
                await self._changed.wait()
        except TimeoutError:
            pass

    def _notify(self) -> None:
        if self._changed is not None:
            self._changed.set()

    async def _watch(self, job: _Job, disconnected: Disconnected | None) -> Any:
        timed_out = False  # the deadline passed while the job ran: it stops itself, or is killed after the grace
        while True:
            wait_s = POLL_S if disconnected is not None else math.inf
            if not timed_out:
                wait_s = min(wait_s, max(0.0, job.deadline - time.perf_counter()) + 1e-3)
            await asyncio.wait([job.future], timeout=None if math.isinf(wait_s) else wait_s)
            if job.future.done():
                return job.future.result()
            if disconnected is not None and await disconnected():
                self._cancel(job, "disconnected")
                raise CancelledRequestError("the client went away")
            if not timed_out and time.perf_counter() > job.deadline:
                if job.worker is None:
                    self._cancel(job, "deadline")
                    raise PlanningTimeoutError("the request waited for a free worker past its time budget")
                timed_out = True
                self._cancel(job, "deadline")

    def _cancel(self, job: _Job, reason: str) -> None:
        """Drop a waiting job, or signal a running one to stop (and kill its worker if it has not stopped within
        the grace)."""
        if job.cancelled is not None or job.future.done():
            return
        job.cancelled = reason
        self.telemetry.cancelled.labels(reason).inc()
        if job.worker is None:
            if job in self.queue:
                self.queue.remove(job)
            self._resolve(job, self._cancel_error(job))
            self._gauges()
            return
        worker = job.worker
        worker.flag.value = 1
        assert self.loop is not None
        worker.kill_timer = self.loop.call_later(self.cancel_grace_s, self._kill_stuck, worker, job)

    @staticmethod
    def _cancel_error(job: _Job) -> Exception:
        if job.cancelled == "deadline":
            return PlanningTimeoutError("the plan exceeded its time budget and did not stop; its worker was replaced")
        return CancelledRequestError("the client went away")

    def _kill_stuck(self, worker: _Worker, job: _Job) -> None:
        if worker.job is job and worker.leaving is None:
            logger.warning(
                "worker %s did not stop its cancelled job within %g s: killed", worker.pid, self.cancel_grace_s
            )
            self._end(worker, "stuck")

    @staticmethod
    def _resolve(job: _Job, outcome: BaseException | tuple[Any]) -> None:
        if job.future.done():
            return
        if isinstance(outcome, BaseException):
            job.future.set_exception(outcome)
            if job.cancelled is not None:
                job.future.exception()  # nobody may await it any more: retrieved, so never logged as lost
        else:
            job.future.set_result(outcome[0])

    # Workers.

    def _spawn(self) -> None:
        parent, child = self.context.Pipe(duplex=True)
        flag = self.context.RawValue("b", 0)
        number = next(self._numbers)
        process = self.context.Process(
            target=_worker_main,
            args=(child, flag, self.torch_threads, self.warm, self.warm_up),
            name=f"handover-worker-{number}",
            daemon=True,
        )
        process.start()
        child.close()  # only the worker holds its end: its death closes the pipe
        worker = _Worker(number, process, parent, flag, pid=process.pid)
        self.workers.append(worker)
        threading.Thread(target=self._read, args=(worker,), name=f"handover-pool-reader-{number}", daemon=True).start()

    def _respawn(self) -> None:
        if not self.closing and sum(1 for w in self.workers if w.leaving is None) < self.size:
            self._spawn()

    def _read(self, worker: _Worker) -> None:
        """On a thread of its own: hand each message of the worker to the event loop; when its pipe closes, wait
        for the process to end and hand over its exit. Kills the worker once the event loop is closed (a pool
        left without `stop`)."""
        assert self.loop is not None
        while True:
            try:
                if not worker.conn.poll(READER_POLL_S):
                    if self.loop.is_closed():  # the pool was never stopped, and nobody can ask it anything now
                        worker.process.kill()
                        break
                    continue
                message = worker.conn.recv()
            except (EOFError, OSError):
                break
            except Exception:  # a message that does not unpickle here
                logger.exception("unreadable message from worker %s: killed", worker.pid)
                worker.process.kill()
                break
            if not self._post(self._on_message, worker, message):
                worker.process.kill()  # the event loop is gone: nobody will ask this worker anything
                break
        worker.process.join(timeout=30)
        worker.conn.close()
        self._post(self._on_exit, worker)

    def _post(self, callback: Callable[..., None], *args: Any) -> bool:
        assert self.loop is not None
        try:
            self.loop.call_soon_threadsafe(callback, *args)
        except RuntimeError:  # the event loop is closed
            return False
        return True

    def _on_message(self, worker: _Worker, message: tuple[Any, ...]) -> None:
        if message[0] == "ready":
            worker.ready, worker.pid, worker.rss = True, message[1], message[2]
            self._start_failures = 0
            logger.info("worker %s ready (%.0f MB)", worker.pid, worker.rss / 2**20)
            self._dispatch()
            self._notify()
            return
        job_id, status, value, seconds, worker.rss = message
        job = worker.job
        if job is None or job.id != job_id:
            return
        worker.job = None
        if worker.kill_timer is not None:
            worker.kill_timer.cancel()
            worker.kill_timer = None
        self.job_s = seconds if self.job_s is None else 0.8 * self.job_s + 0.2 * seconds
        if status == "ok":
            self._resolve(job, (value,))
        else:
            error = _rebuilt(value)
            if isinstance(error, PlanningTimeoutError) and job.cancelled is None:  # stopped at its own deadline
                self.telemetry.cancelled.labels("deadline").inc()
            self._resolve(job, error)
        if worker.rss > self.max_rss_bytes and worker.leaving is None and not self.closing:
            logger.info("worker %s at %.0f MB after a job: replaced", worker.pid, worker.rss / 2**20)
            self._end(worker, "memory")
        self._dispatch()
        self._notify()

    def _end(self, worker: _Worker, reason: str) -> None:
        """Stop a worker (asked, if idle; killed, if it computes) and, unless the pool stops, start another."""
        if worker.leaving is not None:
            return
        worker.leaving = reason
        if reason != "stop":
            self.telemetry.restarts.labels(reason).inc()
        if worker.job is None and worker.ready:
            with contextlib.suppress(OSError):
                worker.conn.send(None)
        else:  # computing, or still warming up
            worker.process.kill()
        if not self.closing:
            self._spawn()
        self._gauges()

    def _on_exit(self, worker: _Worker) -> None:
        if worker in self.workers:
            self.workers.remove(worker)
        if worker.kill_timer is not None:
            worker.kill_timer.cancel()
        job, worker.job = worker.job, None
        code = worker.process.exitcode
        if worker.leaving is None:  # nobody asked it to go
            logger.error("worker %s died (exit status %s)%s", worker.pid, code, " computing a job" if job else "")
            self.telemetry.restarts.labels("crashed").inc()
            if not worker.ready:  # it died warming up: back off, so that a broken start does not loop hot
                self._start_failures += 1
            if not self.closing:
                assert self.loop is not None
                delay_s = min(MAX_START_BACKOFF_S, 0.5 * 2 ** (self._start_failures - 1)) if self._start_failures else 0
                self.loop.call_later(delay_s, self._respawn)
        if job is not None:
            if job.cancelled is not None:
                error: Exception = self._cancel_error(job)
            elif worker.leaving == "stop":
                error = ShuttingDownError("the planner shut down while computing the request")
            else:
                error = WorkerLostError(f"the worker computing the request died (exit status {code})")
            self._resolve(job, error)
        worker.exited.set()
        self._dispatch()
        self._notify()

    def _warming(self) -> int:
        """Workers starting (at first, or in place of one that left): the jobs they will take are not counted
        against the queue."""
        return sum(1 for w in self.workers if not w.ready and w.leaving is None)

    def _idle(self) -> _Worker | None:
        for worker in self.workers:
            if worker.ready and worker.job is None and worker.leaving is None:
                return worker
        return None

    def _dispatch(self) -> None:
        """Give waiting jobs to idle workers, in their order of arrival."""
        while self.queue and (worker := self._idle()) is not None:
            job = self.queue.popleft()
            deadline = time.monotonic() + (job.deadline - time.perf_counter())
            try:
                payload = ForkingPickler.dumps((job.id, job.fn, job.args, deadline))
            except Exception as error:  # a job that does not pickle: the caller's error
                self._resolve(job, error)
                continue
            worker.flag.value = 0
            try:
                worker.conn.send_bytes(payload)
            except OSError:  # it died a moment ago: its exit is on the way; the job waits for another
                self.queue.appendleft(job)
                worker.leaving = worker.leaving or "crashed"
                self.telemetry.restarts.labels("crashed").inc()
                if not self.closing:
                    self._spawn()
                continue
            job.worker, worker.job = worker, job
        self._gauges()

    def _gauges(self) -> None:
        self.telemetry.queue.set(len(self.queue))
        self.telemetry.busy.set(sum(1 for w in self.workers if w.job is not None))
