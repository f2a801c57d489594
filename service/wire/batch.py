"""Batch files of `handover batch` (JSON Lines): one request a line in, one result record a line out.

A request line holds exactly one of `plan` (a PlanRequest) or `evaluate` (an EvaluateRequest), and optionally an
`id`; a line without one is known by its line number ("7" for line 7). A result record repeats the `id` and the
line, and holds the answer under the same key (`plan`: a PlanResponse, `evaluate`: an EvaluateResponse), or an
`error` (the body of the HTTP service's error answer) with its HTTP-like `status`.
"""

from typing import Any, Literal, Optional

from pydantic import Field, model_validator
from typing_extensions import Annotated

from service.wire.geometry import Strict
from service.wire.requests import EvaluateRequest, PlanRequest
from service.wire.responses import ErrorBody, EvaluateResponse, PlanResponse

BatchId = Annotated[str, Field(min_length=1, max_length=128)]
Kind = Literal["plan", "evaluate"]


class BatchRequest(Strict):
    """One line of a batch: a plan or an evaluate request, and the id its result carries."""

    id: Annotated[
        Optional[BatchId], Field(description="The request's id, unique in the file (default: its line number).")
    ] = None
    plan: Annotated[Optional[PlanRequest], Field(description="A plan request (exclusive of `evaluate`).")] = None
    evaluate: Annotated[Optional[EvaluateRequest], Field(description="An evaluate request (exclusive of `plan`).")] = (
        None
    )

    @model_validator(mode="before")
    @classmethod
    def _one_request(cls, data: Any) -> Any:
        if isinstance(data, dict) and ("plan" in data) == ("evaluate" in data):
            raise ValueError("a batch line holds exactly one of 'plan' or 'evaluate'")
        return data

    @property
    def kind(self) -> Kind:
        return "plan" if self.plan is not None else "evaluate"


class BatchResult(Strict):
    """One record of a batch's results: the answer to the request of `id` (on `line` of the input), or its
    error."""

    id: Annotated[BatchId, Field(description="The request's id (its line number where the line gives none).")]
    line: Annotated[int, Field(ge=1, description="The request's line in the input file, from 1.")]
    status: Annotated[int, Field(description="HTTP-like: 200 answered, 422 a bad line or request, 413, 500.")]
    plan: Annotated[Optional[PlanResponse], Field(description="The answer to a plan request.")] = None
    evaluate: Annotated[Optional[EvaluateResponse], Field(description="The answer to an evaluate request.")] = None
    error: Annotated[Optional[ErrorBody], Field(description="Why there is no answer.")] = None

    def line_json(self) -> str:
        """The record as one line of JSON, without the keys it does not hold."""
        return self.model_dump_json(exclude={k for k in ("plan", "evaluate", "error") if getattr(self, k) is None})
