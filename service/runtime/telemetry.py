"""Prometheus metrics of a server, one registry per app (so that several apps share a process). The runtime
counts computations and the compute pool's queue, refusals, cancellations and worker restarts; each adapter adds
its own metrics (requests, answers) to the same registry."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge
from prometheus_client.exposition import choose_encoder

CANCEL_REASONS = ("disconnected", "deadline")
RESTART_REASONS = ("crashed", "memory", "stuck")


class Telemetry:
    """The runtime's metrics, and the registry the adapters add theirs to."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.candidates = Counter(
            "handover_candidates_scored",
            "Candidates (robot grasp x handover pose) scored by successful plans.",
            registry=self.registry,
        )
        self.computations = Gauge(
            "handover_computations_in_progress",
            "Plans and evaluations running or waiting for a worker.",
            registry=self.registry,
        )
        self.queue = Gauge(
            "handover_compute_queue_length",
            "Plans and evaluations waiting for a free worker.",
            registry=self.registry,
        )
        self.busy = Gauge(
            "handover_compute_workers_busy",
            "Worker processes computing a job (a cancelled one included until it stops).",
            registry=self.registry,
        )
        self.shed = Counter(
            "handover_requests_shed",
            "Requests refused at once (503 overloaded) because the queue for the workers was full.",
            registry=self.registry,
        )
        self.cancelled = Counter(
            "handover_requests_cancelled",
            "Requests whose job was dropped from the queue or stopped: the client went away (disconnected) or "
            "the time budget ran out (deadline).",
            ["reason"],
            registry=self.registry,
        )
        self.restarts = Counter(
            "handover_worker_restarts",
            "Worker processes replaced: it died (crashed), passed compute.worker_max_rss_mb after a job (memory), "
            "or its cancelled job did not stop within compute.cancel_grace_s (stuck).",
            ["reason"],
            registry=self.registry,
        )
        for reason in CANCEL_REASONS:
            self.cancelled.labels(reason)
        for reason in RESTART_REASONS:
            self.restarts.labels(reason)

    def render(self, accept: str | None) -> tuple[bytes, str]:
        """The exposition (Prometheus text, or OpenMetrics if `accept` asks for it) and its content type."""
        encoder, content_type = choose_encoder(accept or "")
        return encoder(self.registry), content_type
