"""Retries with exponential backoff, shared by the HTTP and zenoh clients."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Retry:
    """`retries` more tries after a failure that may pass (no connection, no planner answering), waiting
    `backoff_s * 2**n` before try n + 1 (at most `max_backoff_s`)."""

    retries: int = 3
    backoff_s: float = 0.2
    max_backoff_s: float = 5.0

    def delay(self, attempt: int) -> float:
        return min(self.max_backoff_s, self.backoff_s * 2**attempt)
