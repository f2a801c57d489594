"""Errors of the planning core."""

from service.errors import HandoverError


class PlanningError(HandoverError, ValueError):
    """A problem the planner cannot answer (the message says why)."""


class PlanningTimeoutError(HandoverError, TimeoutError):
    """The plan ran past its deadline (checked between batches of work)."""
