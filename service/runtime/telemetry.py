"""Prometheus metrics of a server, one registry per app (so that several apps share a process). The runtime
counts computations; each adapter adds its own metrics (requests, answers) to the same registry."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge
from prometheus_client.exposition import choose_encoder


class Telemetry:
    """Candidates scored and computations in progress, and the registry the adapters add theirs to."""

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

    def render(self, accept: str | None) -> tuple[bytes, str]:
        """The exposition (Prometheus text, or OpenMetrics if `accept` asks for it) and its content type."""
        encoder, content_type = choose_encoder(accept or "")
        return encoder(self.registry), content_type
