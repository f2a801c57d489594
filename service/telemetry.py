"""Prometheus metrics of the HTTP service, one registry per app (so that several apps share a process)."""

from __future__ import annotations

from fastapi import Request
from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram
from prometheus_client.exposition import choose_encoder

LATENCY_BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0)
UNMATCHED = "<unmatched>"


def route_of(request: Request) -> str:
    """The route template that served a request (`/v1/objects/{name}`, not the name), to bound label values."""
    route = request.scope.get("route")
    return getattr(route, "path", UNMATCHED)


class Telemetry:
    """Requests by route, method and status; latency; error responses by kind; candidates scored."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "handover_http_requests",
            "HTTP requests answered, by route, method and status.",
            ["route", "method", "status"],
            registry=self.registry,
        )
        self.latency = Histogram(
            "handover_http_request_duration_seconds",
            "Time from receiving a request to its response, by route and method.",
            ["route", "method"],
            buckets=LATENCY_BUCKETS,
            registry=self.registry,
        )
        self.errors = Counter(
            "handover_http_errors",
            "Error responses, by route and kind (validation, unknown_name, not_found, limit_exceeded, timeout, ...).",
            ["route", "kind"],
            registry=self.registry,
        )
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

    def observe(self, request: Request, status: int, seconds: float) -> None:
        route = route_of(request)
        self.requests.labels(route, request.method, str(status)).inc()
        self.latency.labels(route, request.method).observe(seconds)

    def render(self, accept: str | None) -> tuple[bytes, str]:
        """The exposition (Prometheus text, or OpenMetrics if `accept` asks for it) and its content type."""
        encoder, content_type = choose_encoder(accept or "")
        return encoder(self.registry), content_type
