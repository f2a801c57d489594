"""Retries with exponential backoff, shared by the HTTP and zenoh clients; a planner that sheds load says when to
come back (`Retry-After`), and that wait is honoured instead."""

from __future__ import annotations

import math
import random
import time
from dataclasses import dataclass
from email.utils import parsedate_to_datetime
from typing import Optional

RETRIED_STATUSES = (429, 503)  # answers a client may retry, after the planner's Retry-After


@dataclass(frozen=True)
class Retry:
    """`retries` more tries after a failure that may pass (no connection, no planner answering, a planner
    shedding load with 503 or 429), waiting `backoff_s * 2**n` before try n + 1 (at most `max_backoff_s`), or the
    planner's Retry-After (at most `max_retry_after_s`) stretched by up to `jitter` of itself at random, so that
    clients refused together do not all come back at the same instant."""

    retries: int = 3
    backoff_s: float = 0.2
    max_backoff_s: float = 5.0
    max_retry_after_s: float = 30.0
    jitter: float = 0.5

    def delay(self, attempt: int, retry_after_s: Optional[float] = None) -> float:
        """The wait before try `attempt + 1`: at least the planner's `retry_after_s` where it gave one (at most
        `max_retry_after_s`, times 1 to 1 + `jitter`), else the backoff."""
        if retry_after_s is not None:
            return min(self.max_retry_after_s, retry_after_s) * (1 + self.jitter * random.random())
        return min(self.max_backoff_s, self.backoff_s * 2**attempt)


def retry_after(value: Optional[str]) -> Optional[float]:
    """Seconds to wait from a `Retry-After` value (delta-seconds or an HTTP date); None if absent or unreadable."""
    if not value:
        return None
    try:
        seconds = float(value)
    except ValueError:
        try:
            seconds = parsedate_to_datetime(value).timestamp() - time.time()
        except (TypeError, ValueError):
            return None
    return max(0.0, seconds) if math.isfinite(seconds) else None
