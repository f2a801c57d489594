"""Prometheus metrics of the HTTP adapter: requests by route, method and status; latency; errors by kind. Every
label takes a bounded set of values: route templates (one `<unmatched>` for any other path) and the standard
methods (one `OTHER` for any other), so that no client can grow the metrics."""

from __future__ import annotations

from fastapi import Request
from prometheus_client import CollectorRegistry, Counter, Histogram
from starlette.routing import Match

LATENCY_BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0)
UNMATCHED = "<unmatched>"
OTHER_METHOD = "OTHER"
METHODS = frozenset({"GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"})


def route_of(request: Request) -> str:
    """The route template that served a request (`/v1/objects/{name}`, not the name; the documentation's routes,
    `/openapi.json` and `/docs`, included), or `UNMATCHED`."""
    route = request.scope.get("route")
    if route is not None:
        return str(route.path)
    for candidate in request.app.router.routes:
        if candidate.matches(request.scope)[0] != Match.NONE:  # PARTIAL: the path, not the method (405)
            return str(getattr(candidate, "path", UNMATCHED))
    return UNMATCHED


def method_of(request: Request) -> str:
    return request.method if request.method in METHODS else OTHER_METHOD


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
        route, method = route_of(request), method_of(request)
        self.requests.labels(route, method, str(status)).inc()
        self.latency.labels(route, method).observe(seconds)
