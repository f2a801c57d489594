"""Bearer-token authentication of the HTTP service, off unless tokens are configured (`HttpSettings.tokens`).

A pure ASGI middleware answers a request without `Authorization: Bearer <token>` of an accepted token with 401
before the app routes it: its body is never read and nothing is computed. `/healthz` and the API documentation
(`/docs`, `/redoc`, `/openapi.json`, which hold no secret and which a browser fetches without the token) stay open.
Tokens are compared by their SHA-256 digests with `hmac.compare_digest`, against every accepted token, so the
time taken tells nothing of a token's content or length, nor which token came closest.
"""

from __future__ import annotations

import hashlib
import hmac
from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI, Request
from starlette.routing import Match
from starlette.types import ASGIApp, Receive, Scope, Send

from service.http.errors import error_response
from service.wire import ErrorDetail

SCHEME = "bearerAuth"
LOC = ["header", "authorization"]
MISSING = "this service needs a bearer token: send the header 'Authorization: Bearer <token>'"
WRONG = "the bearer token is not one this service accepts"


def digest(token: bytes) -> bytes:
    return hashlib.sha256(token).digest()


def presented(scope: Scope) -> bytes | None:
    """The token of the request's first Authorization header if it is a bearer token (the scheme in any case)."""
    for name, value in scope["headers"]:
        if name == b"authorization":
            scheme, _, token = value.strip().partition(b" ")
            return token.strip() if scheme.lower() == b"bearer" and token.strip() else None
    return None


class BearerAuth:
    """Pure ASGI middleware: lets through the requests with an accepted bearer token, and those to `open_paths`."""

    def __init__(self, app: ASGIApp, tokens: Sequence[str], open_paths: frozenset[str]):
        self.app, self.open_paths = app, open_paths
        self.digests = [digest(t.encode()) for t in tokens]

    def accepts(self, token: bytes) -> bool:
        given, accepted = digest(token), False
        for expected in self.digests:  # no early exit: every token is compared
            accepted |= hmac.compare_digest(given, expected)
        return accepted

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["path"] in self.open_paths:
            await self.app(scope, receive, send)
            return
        token = presented(scope)
        if token is not None and self.accepts(token):
            await self.app(scope, receive, send)
            return
        scope["route"] = next((r for r in scope["app"].router.routes if r.matches(scope)[0] != Match.NONE), None)
        challenge = "Bearer" if token is None else 'Bearer error="invalid_token"'
        detail = ErrorDetail(loc=LOC, msg=MISSING if token is None else WRONG, type="unauthorized")
        response = error_response(Request(scope), 401, "unauthorized", [detail], {"WWW-Authenticate": challenge})
        await response(scope, receive, send)


def require_tokens(app: FastAPI, tokens: Sequence[str]) -> None:
    """With any tokens, ask every request but those to `/healthz` and the API documentation for one of them, and
    declare the bearer scheme and the 401 answer in the OpenAPI document; without, do nothing."""
    if not tokens:
        return
    docs = [app.openapi_url, app.docs_url, app.redoc_url, app.swagger_ui_oauth2_redirect_url]
    open_paths = frozenset(["/healthz", *(path for path in docs if path)])
    app.add_middleware(BearerAuth, tokens=list(tokens), open_paths=open_paths)
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        document = generate()
        schemes = document.setdefault("components", {}).setdefault("securitySchemes", {})
        schemes[SCHEME] = {"type": "http", "scheme": "bearer", "description": "A token the service accepts."}
        unauthorized = {
            "description": "No bearer token, or one the service does not accept (`WWW-Authenticate: Bearer`).",
            "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ErrorBody"}}},
        }
        for path, operations in document.get("paths", {}).items():
            if path not in open_paths:
                for operation in operations.values():
                    operation["security"] = [{SCHEME: []}]
                    operation.setdefault("responses", {})["401"] = unauthorized
        return document

    app.openapi = openapi  # type: ignore[method-assign]
