"""What every request passes before the app reads a byte of its body (docs/api.md, "Control
server API"): an ASGI middleware in front of every route; and the log filter that
keeps the token out of the logs (:class:`RedactSecrets`).

1. ``Host`` must name this server: a loopback name, the bound address, or one given with
   ``--allow-host`` ("*" for any). A page on another name that rebinds its DNS to this
   machine sends its own name and is refused (400; WebSocket: 403).
2. A browser's ``Origin`` (REST mutations and every WebSocket) must be this server's own
   (the same host:port as ``Host``) or one given with ``--allow-origin``; requests without
   an ``Origin`` (curl, scripts) are not from a page and pass (403 otherwise).
3. A REST mutation needs the token (when the server has one) before its body is read (401).
4. ``OPTIONS`` on a route answers 204 with every method of its path in ``Allow``, and a
   method the path does not have 405 with the same ``Allow`` (the router alone would name
   only the first route of the path).

Bodies larger than :data:`MAX_BODY_BYTES` are refused (413) by the app's own body limit
(``FastAPI(max_body_size=...)``): at once when ``Content-Length`` says so, else as soon as
the bytes received pass it; the body is never read further.
"""

from __future__ import annotations

import json
import logging
import re
from typing import Any, Awaitable, Callable
from urllib.parse import urlsplit

from server.api.deps import token_ok
from server.settings import Settings

#: Largest request body accepted, bytes (the largest legitimate body is a few kB).
MAX_BODY_BYTES = 1 << 20

LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")
SAFE_METHODS = {"GET", "HEAD", "OPTIONS"}

Scope = dict[str, Any]
Message = dict[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]


def host_name(host_header: str) -> str:
    """``example.org:8000`` -> ``example.org``; ``[::1]:8000`` -> ``::1``."""
    try:
        return (urlsplit("//" + host_header).hostname or "").lower()
    except ValueError:  # a malformed port or bracket
        return ""


def allowed_hosts(settings: Settings) -> frozenset[str] | None:
    """Host names this server answers to (None = any)."""
    if "*" in settings.allowed_hosts:
        return None
    names = {*LOOPBACK_NAMES, *(h.lower() for h in settings.allowed_hosts)}
    if settings.host not in ("0.0.0.0", "::"):
        names.add(settings.host.lower())
    return frozenset(names)


def origin_allowed(headers: dict[str, str], extra: tuple[str, ...]) -> bool:
    """Browsers send Origin: it must be this server (same host:port) or a configured one.

    Clients without Origin (scripts) are not browsers and cannot be tricked by a page."""
    origin = headers.get("origin")
    if origin is None:
        return True
    if origin in extra:
        return True
    return urlsplit(origin).netloc.lower() == headers.get("host", "").lower()


class Guard:
    """The ASGI middleware (``app.add_middleware(Guard, settings=...)``)."""

    def __init__(self, app: Callable, settings: Settings, openapi: Callable[[], dict]):
        self.app = app
        self.settings = settings
        self.hosts = allowed_hosts(settings)
        self.openapi = openapi
        self._paths: list[tuple[re.Pattern, set[str]]] | None = None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        refusal = self._refusal(scope, headers)
        if refusal is not None:
            status, detail = refusal
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008, "reason": detail})
            else:
                await _respond(send, status, detail)
            return
        methods = self._methods(scope) if scope["type"] == "http" else set()
        if methods and scope["method"] not in methods:
            allow = [(b"allow", ", ".join(sorted(methods | {"OPTIONS"})).encode())]
            if scope["method"] == "OPTIONS":
                await send({"type": "http.response.start", "status": 204, "headers": allow})
                await send({"type": "http.response.body", "body": b""})
            else:
                await _respond(send, 405, "method not allowed", allow)
            return
        await self.app(scope, receive, send)

    def _methods(self, scope: Scope) -> set[str]:
        """Every method the API answers on this path, from the app's own OpenAPI schema;
        empty: not an API path."""
        if self._paths is None:
            # Most literal characters first: /api/recordings/x.csv is {rec_id}.csv, not {rec_id}.
            templates = sorted(self.openapi()["paths"].items(), key=lambda p: -len(re.sub(r"\{[^/]+?\}", "", p[0])))
            self._paths = [(re.compile("^" + re.sub(r"\\\{[^/]+?\\\}", "[^/]+", re.escape(path)) + "$"),
                            {m.upper() for m in operations}) for path, operations in templates]
        return next((methods for pattern, methods in self._paths if pattern.match(scope["path"])), set())

    def _refusal(self, scope: Scope, headers: dict[str, str]) -> tuple[int, str] | None:
        if self.hosts is not None and host_name(headers.get("host", "")) not in self.hosts:
            return 400, "unknown Host: this server answers to its own names only (--allow-host)"
        mutation = scope["type"] == "http" and scope["method"] not in SAFE_METHODS
        if (mutation or scope["type"] == "websocket") and not origin_allowed(headers, self.settings.allowed_origins):
            return 403, "origin not allowed (--allow-origin)"
        if mutation and scope["path"].startswith("/api/"):
            scheme, _, token = headers.get("authorization", "").partition(" ")
            if not token_ok(self.settings.token, token if scheme.lower() == "bearer" and token else None):
                return 401, "this server needs its token: Authorization: Bearer <token>"
        return None


async def _respond(send: Send, status: int, detail: str, extra_headers: list | None = None) -> None:
    body = json.dumps({"detail": detail}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
               *(extra_headers or [])]
    if status == 401:
        headers.append((b"www-authenticate", b"Bearer"))
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})


class RedactSecrets(logging.Filter):
    """Takes the token out of every log line (uvicorn logs each WebSocket's URL with its
    query, ``/ws?token=...``): ``token=`` values and the token itself become ``***``."""

    QUERY_TOKEN = re.compile(r"(token=)[^&\s\"']+")

    def __init__(self, token: str | None):
        super().__init__()
        self.token = token

    def filter(self, record: logging.LogRecord) -> bool:
        message = record.getMessage()
        redacted = self.QUERY_TOKEN.sub(r"\1***", message)
        if self.token:
            redacted = redacted.replace(self.token, "***")
        if redacted != message:
            record.msg, record.args = redacted, ()
        return True

    def install(self) -> None:
        """On uvicorn's loggers (after uvicorn configured them: call it from the lifespan)."""
        for name in ("uvicorn.error", "uvicorn.access"):
            logging.getLogger(name).addFilter(self)

    def remove(self) -> None:
        for name in ("uvicorn.error", "uvicorn.access"):
            logging.getLogger(name).removeFilter(self)
