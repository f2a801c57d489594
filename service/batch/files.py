"""A batch's files: the requests read line by line, and the results file, resumed where a run left it.

The results file is append-only, one record a line, each written whole and flushed as its request is answered.
A run that stopped mid-write leaves a last line without its newline: resuming cuts it off (its request is
answered again). Any other line that is no result record is the user's to mend: resuming refuses to append.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from pydantic import ValidationError

from service.errors import HandoverError
from service.runtime.replies import validation_details
from service.wire import ErrorBody, ErrorDetail
from service.wire.batch import BatchRequest, BatchResult


class BatchFileError(HandoverError):
    """A batch's input cannot be read, or its results file holds a line that is no result record."""


@dataclass(frozen=True)
class Line:
    """A request line, read: its number, its id, and its request or, for a bad line, the error record."""

    number: int
    id: str
    request: BatchRequest | None
    error: BatchResult | None = None


def bad_line(number: int, id: str, details: list[ErrorDetail]) -> BatchResult:
    return BatchResult(id=id, line=number, status=422, error=ErrorBody(detail=details))


def _id_of(document: Any, number: int) -> str:
    """The id a line gives (a string of at most 128 characters in a JSON object), else its number."""
    given = document.get("id") if isinstance(document, dict) else None
    return given if isinstance(given, str) and 0 < len(given) <= 128 else str(number)


def parse_line(text: str, number: int) -> Line:
    """One line of the input: its request, or an error record naming each problem (its JSON path in the line)."""
    try:
        document = json.loads(text)
    except ValueError as error:
        detail = ErrorDetail(loc=[], msg=f"invalid JSON: {error}", type="json_invalid")
        return Line(number, str(number), None, bad_line(number, str(number), [detail]))
    try:
        request = BatchRequest.model_validate(document)
    except ValidationError as error:
        located = [{**e, "loc": ("body", *e["loc"])} for e in error.errors()]
        details = [d.model_copy(update={"loc": d.loc[1:]}) for d in validation_details(located, document)]
        id = _id_of(document, number)
        return Line(number, id, None, bad_line(number, id, details))
    return Line(number, request.id or str(number), request)


def read_requests(path: Path) -> Iterator[Line]:
    """The non-blank lines of a requests file, parsed; a line that is no UTF-8 text, or whose id was seen
    before, is a bad line."""
    seen: dict[str, int] = {}
    with _open_requests(path) as handle:
        for number, raw in enumerate(handle, start=1):
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError as error:
                detail = ErrorDetail(loc=[], msg=f"the line is no UTF-8 text: {error}", type="json_invalid")
                yield Line(number, str(number), None, bad_line(number, str(number), [detail]))
                continue
            if not text.strip():
                continue
            line = parse_line(text, number)
            if line.id in seen:
                detail = ErrorDetail(
                    loc=["id"], msg=f"duplicate id {line.id!r}, first on line {seen[line.id]}", type="duplicate_id"
                )
                line = Line(number, line.id, None, bad_line(number, line.id, [detail]))
            else:
                seen[line.id] = number
            yield line


def _open_requests(path: Path) -> IO[bytes]:
    try:
        return path.open("rb")
    except OSError as error:
        raise BatchFileError(f"cannot read the requests {path}: {error.strerror}") from error


def count_lines(path: Path) -> int:
    """Non-blank lines of a requests file (for the progress bar's total)."""
    with _open_requests(path) as handle:
        return sum(1 for raw in handle if raw.strip())


def answered_ids(path: Path) -> set[str]:
    """The ids that a results file answers; cuts off a half-written last line (one without its newline).
    BatchFileError for any other line that is no result record."""
    if not path.exists():
        return set()
    data = path.read_bytes()
    complete = data.rfind(b"\n") + 1
    if complete < len(data):
        with path.open("r+b") as handle:
            handle.truncate(complete)
    ids = set()
    for number, raw in enumerate(data[:complete].splitlines(), start=1):
        if not raw.strip():
            continue
        try:
            record = json.loads(raw)
        except ValueError as error:
            raise BatchFileError(f"{path} line {number} is no JSON ({error}); mend or remove it to resume") from error
        if not (isinstance(record, dict) and isinstance(record.get("id"), str) and "status" in record):
            raise BatchFileError(f"{path} line {number} is no result record (no id and status); mend or remove it")
        ids.add(record["id"])
    return ids


class ResultsWriter:
    """Appends records to the results file, each a whole line, flushed to the system at once."""

    def __init__(self, path: Path):
        self.path = path
        self.handle: IO[str] | None = None

    def __enter__(self) -> ResultsWriter:
        try:
            self.handle = self.path.open("a", encoding="utf-8")
        except OSError as error:
            raise BatchFileError(f"cannot write the results {self.path}: {error.strerror}") from error
        return self

    def write(self, record: str) -> None:
        assert self.handle is not None
        self.handle.write(record + "\n")
        self.handle.flush()

    def __exit__(self, *_: object) -> None:
        assert self.handle is not None
        os.fsync(self.handle.fileno())
        self.handle.close()
