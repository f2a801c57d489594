"""Where a batch's or a study's tasks run: local worker processes, or a Ray cluster.

A task is a picklable function of one item (a module-level function, as `pickle` and Ray ship it by reference)
that returns a picklable result. `Engine.run` yields `(index, result)` as tasks finish; `Engine.map` returns the
results in the items' order, with a progress bar. Each task runs with `torch_threads` intra-op threads (default
1) under the thread policy of `service.runtime.threads`, set in the process that runs it, wherever that is. The
thread count is the one setting that changes a result: torch splits float64 sums by thread, so 1 and 2 threads
differ in the last bits (about 1e-15 relative in the studies' costs); with the same count the same item gives
the same result, bit for bit, in this process, in local workers and on a cluster.

- Locally, `processes` worker processes (default: every core this process may use), started with 'spawn' (no
  fork of a process that may hold threads) as tasks need them. One process runs the tasks in this process. A
  worker that dies ends the run with its error.
- On Ray (`ray` an address: "auto" for the cluster this machine belongs to, "HOST:6379", "ray://HOST:10001"; or
  an already initialised `ray`), each task is a Ray task reserving `torch_threads` CPUs, so that Ray's scheduler
  never puts more threads on a node than it has cores. Ray is the optional `ray` extra.

At most `window` tasks (default 4 per parallel task slot) are submitted ahead, so that items are read lazily.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import signal
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any, TypeVar

from service.errors import HandoverError

T = TypeVar("T")
R = TypeVar("R")

WINDOW_PER_SLOT = 4
RAY_INSTALL_HINT = "Ray is not installed: pip install 'handover-planner[ray]'"


class EngineError(HandoverError):
    """The engine cannot run: Ray missing or unreachable, or bad process counts."""


def _start_worker(threads: int) -> None:
    """A local worker: Ctrl-C reaches the whole process group, the parent stops us; the thread policy."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from service.runtime.threads import configure

    configure(threads)


def _call(fn: Callable[[T], R], threads: int, item: T) -> R:
    """A task where it runs: its thread count set in that process (Ray reuses workers across tasks)."""
    from service.runtime.threads import configure

    configure(threads)
    return fn(item)


@dataclass(frozen=True)
class Engine:
    """Local worker processes (`processes`, default all cores), or the Ray cluster at `ray`."""

    processes: int | None = None
    ray: str | None = None
    torch_threads: int | None = None
    window: int | None = None

    def __post_init__(self) -> None:
        if self.processes is not None and self.processes < 1:
            raise EngineError(f"processes must be at least 1, not {self.processes}")
        if self.torch_threads is not None and self.torch_threads < 1:
            raise EngineError(f"torch threads must be at least 1, not {self.torch_threads}")
        if self.ray is not None and self.processes is not None:
            raise EngineError("give processes (local workers) or a Ray address, not both")

    def describe(self) -> str:
        if self.ray is not None:
            return f"Ray cluster {self.ray}, {self._threads()} torch thread(s) per task"
        return f"{self._processes()} local process(es), {self._threads()} torch thread(s) each"

    def _processes(self) -> int:
        from service.runtime.threads import available_cores

        return self.processes if self.processes is not None else available_cores()

    def _threads(self) -> int:
        return self.torch_threads or 1

    def run(self, fn: Callable[[T], R], items: Iterable[T]) -> Iterator[tuple[int, R]]:
        """`(index, fn(item))` for every item, as the tasks finish; a task's exception is raised here."""
        if self.ray is not None:
            return self._run_ray(fn, items)
        if self._processes() == 1:
            return self._run_here(fn, items)
        return self._run_local(fn, items)

    def map(self, fn: Callable[[T], R], items: Iterable[T], description: str, progress: bool = True) -> list[R]:
        """`fn(item)` for every item, in the items' order, with a progress bar (`description`) unless not
        `progress`."""
        from rich.progress import Progress

        items = list(items)
        results: list[Any] = [None] * len(items)
        with Progress(disable=not progress, transient=True) as bar:
            task = bar.add_task(description, total=len(items))
            for index, result in self.run(fn, items):
                results[index] = result
                bar.advance(task)
        return results

    def _run_here(self, fn: Callable[[T], R], items: Iterable[T]) -> Iterator[tuple[int, R]]:
        threads = self._threads()
        for index, item in enumerate(items):
            yield index, _call(fn, threads, item)

    def _run_local(self, fn: Callable[[T], R], items: Iterable[T]) -> Iterator[tuple[int, R]]:
        processes = self._processes()
        context = multiprocessing.get_context("spawn")
        executor = concurrent.futures.ProcessPoolExecutor(
            processes, mp_context=context, initializer=_start_worker, initargs=(self._threads(),)
        )
        pending: dict[concurrent.futures.Future[R], int] = {}
        source = enumerate(items)
        window = self.window or WINDOW_PER_SLOT * processes
        try:
            while True:
                for index, item in source:
                    pending[executor.submit(fn, item)] = index
                    if len(pending) >= window:
                        break
                if not pending:
                    return
                done, _ = concurrent.futures.wait(pending, return_when=concurrent.futures.FIRST_COMPLETED)
                for future in done:
                    yield pending.pop(future), future.result()
        finally:
            for future in pending:
                future.cancel()
            executor.shutdown(wait=True, cancel_futures=True)

    def connect(self) -> None:
        """Connect to the Ray cluster, unless this process already is (EngineError if Ray is not installed or
        the cluster not there); nothing for local processes."""
        if self.ray is None:
            return
        try:
            import ray
        except ImportError as error:
            raise EngineError(RAY_INSTALL_HINT) from error
        if not ray.is_initialized():
            try:
                ray.init(address=self.ray, include_dashboard=False, log_to_driver=False)
            except (ConnectionError, RuntimeError, ValueError) as error:
                raise EngineError(f"no Ray cluster at {self.ray!r}: {error}") from error

    def _run_ray(self, fn: Callable[[T], R], items: Iterable[T]) -> Iterator[tuple[int, R]]:
        self.connect()
        import ray

        threads = self._threads()
        task: Any = ray.remote(_call).options(num_cpus=threads)
        slots = max(1, int(ray.cluster_resources().get("CPU", 1) // threads))
        window = self.window or WINDOW_PER_SLOT * slots
        pending: dict[Any, int] = {}
        source = enumerate(items)
        try:
            while True:
                for index, item in source:
                    pending[task.remote(fn, threads, item)] = index
                    if len(pending) >= window:
                        break
                if not pending:
                    return
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    yield pending.pop(ref), ray.get(ref)
        finally:
            for ref in pending:
                ray.cancel(ref)
