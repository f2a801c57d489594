"""Prometheus metrics of the HTTP adapter: requests by route, method and status; latency; errors by kind."""

from __future__ import annotations

from fastapi import Request
from prometheus_client import CollectorRegistry, Counter, Histogram

LATENCY_BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0)
UNMATCHED = "<unmatched>"


def route_of(request: Request) -> str:
    """The route template that served a request (`/v1/objects/{name}`, not the name), to bound label values."""
    route = request.scope.get("route")
    return getattr(route, "path", UNMATCHED)


class HttpMetrics:
    """The HTTP adapter's metrics, in the runtime's registry."""

    def __init__(self, registry: CollectorRegistry) -> None:
        self.requests = Counter(
            "handover_http_requests",
            "HTTP requests answered, by route, method and status.",
            ["route", "method", "status"],
            registry=registry,
        )
        self.latency = Histogram(
            "handover_http_request_duration_seconds",
            "Time from receiving a request to its response, by route and method.",
            ["route", "method"],
            buckets=LATENCY_BUCKETS,
            registry=registry,
        )
        self.errors = Counter(
            "handover_http_errors",
            "Error responses, by route and kind (validation, unknown_name, not_found, limit_exceeded, timeout, ...).",
            ["route", "kind"],
            registry=registry,
        )

    def observe(self, request: Request, status: int, seconds: float) -> None:
        route = route_of(request)
        self.requests.labels(route, request.method, str(status)).inc()
        self.latency.labels(route, request.method).observe(seconds)
