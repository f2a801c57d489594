"""`handover batch`: plan and evaluate the requests of a JSON Lines file on an `Engine`, resumably.

Each request is answered by `service.runtime.planning` (`run_plan`, `run_evaluate`), as the HTTP service answers
it, in whichever process the engine gives it; its record is the JSON of a `BatchResult`. Known errors (an unknown
object or goal, a problem the planner cannot answer) are the error table's (`service.runtime.replies`), any other
exception an `internal_error` record with its message: a request's failure never ends the batch. Bad lines are
recorded by the reading process without planning.

Records are appended in the order the requests finish, not the input's (each carries its id and line: sort by
`line` for the input's order). Requests whose id the results file already answers are skipped.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from service.batch.engine import Engine
from service.batch.files import Line, ResultsWriter, answered_ids, count_lines, read_requests
from service.wire import ErrorBody, ErrorDetail
from service.wire.batch import BatchResult


@functools.cache
def _settings():
    from service.runtime.settings import Settings

    return Settings()


def answer(line: Line) -> tuple[int, str]:
    """The status and the result record (JSON) of a request line: its response, or its error."""
    from service.runtime.planning import run_evaluate, run_plan
    from service.runtime.replies import error_reply

    request = line.request
    assert request is not None
    try:
        if request.plan is not None:
            record = BatchResult(id=line.id, line=line.number, status=200, plan=run_plan(request.plan))
        else:
            assert request.evaluate is not None
            record = BatchResult(id=line.id, line=line.number, status=200, evaluate=run_evaluate(request.evaluate))
    except Exception as error:
        reply = error_reply(error, _settings())
        if reply is None:
            detail = ErrorDetail(loc=[], msg=f"{type(error).__name__}: {error}", type="internal_error")
            status, body = 500, ErrorBody(detail=[detail])
        else:  # the error table's locations are in an HTTP body; here the request is under its kind's key
            details = [d.model_copy(update={"loc": [request.kind, *d.loc[1:]] if d.loc else []}) for d in reply.details]
            status, body = reply.status, ErrorBody(detail=details)
        record = BatchResult(id=line.id, line=line.number, status=status, error=body)
    return record.status, record.line_json()


@dataclass
class Summary:
    """What a run did: requests answered (by status), skipped as answered before, and the bad lines."""

    answered: dict[int, int] = field(default_factory=dict)
    skipped: int = 0
    bad_lines: list[int] = field(default_factory=list)

    def count(self, status: int) -> None:
        self.answered[status] = self.answered.get(status, 0) + 1

    def text(self) -> str:
        total = sum(self.answered.values())
        statuses = ", ".join(f"{n} with status {s}" for s, n in sorted(self.answered.items())) or "none"
        bad = f"; bad lines: {', '.join(map(str, self.bad_lines[:20]))}" if self.bad_lines else ""
        more = " ..." if len(self.bad_lines) > 20 else ""
        return f"{total} recorded ({statuses}), {self.skipped} skipped as already answered{bad}{more}"


def run_batch(requests: Path, results: Path, engine: Engine, progress: bool = True) -> Summary:
    """Answer every request of `requests` not yet answered in `results`, appending a record for each."""
    from rich.progress import Progress

    done = answered_ids(results)
    total = count_lines(requests)
    summary = Summary()

    def todo(writer: ResultsWriter) -> Iterator[Line]:
        for line in read_requests(requests):
            if line.id in done:
                summary.skipped += 1
                bar.advance(task)
            elif line.error is not None:
                writer.write(line.error.line_json())
                summary.count(line.error.status)
                summary.bad_lines.append(line.number)
                bar.advance(task)
            else:
                yield line

    with ResultsWriter(results) as writer, Progress(disable=not progress, transient=True) as bar:
        task = bar.add_task(f"batch on {engine.describe()}", total=total)
        for _, (status, record) in engine.run(answer, todo(writer)):
            writer.write(record)
            summary.count(status)
            bar.advance(task)
    return summary
