"""HTTP header rules at the edge (pure ASGI): framing, body encoding, response headers.

- ``Content-Length`` together with ``Transfer-Encoding``: h11 lets Transfer-Encoding win and
  serves the request, but a proxy in front may frame it by Content-Length (request
  smuggling, RFC 9112 section 6.1). Refused with 400 ``malformed-request`` and
  ``Connection: close`` (the server closes the connection after the answer).
- ``Content-Encoding`` other than ``identity`` on a request: the service does not inflate
  bodies (nor would it risk a decompression bomb): 415 ``unsupported-media-type``.
- Every answer carries ``X-Content-Type-Options: nosniff`` and ``Cache-Control: no-store``
  (plans and problems are per-request; the interactive docs are as cheap to re-fetch),
  unless the route set its own ``Cache-Control`` (the vendored viewer assets do).
"""

from __future__ import annotations

from ..problems import Problem, problem_response
from ._asgi import ASGIApp, Message, Receive, Scope, Send

__all__ = ["SECURITY_HEADERS", "HeaderRulesMiddleware"]

#: Added to every answer (unless the route set them itself).
SECURITY_HEADERS: tuple[tuple[bytes, bytes], ...] = (
    (b"x-content-type-options", b"nosniff"),
    (b"cache-control", b"no-store"),
)


def _header_problem(scope: Scope) -> Problem | None:
    has_length = has_chunked = False
    encodings: list[str] = []
    for name, value in scope.get("headers", ()):
        if name == b"content-length":
            has_length = True
        elif name == b"transfer-encoding":
            has_chunked = True
        elif name == b"content-encoding":
            encodings += [
                v.strip().lower()
                for v in value.decode("latin-1").split(",")
                if v.strip() and v.strip().lower() != "identity"
            ]
    if has_length and has_chunked:
        problem = Problem.at(
            "malformed-request",
            "Content-Length and Transfer-Encoding must not both be sent (ambiguous framing)",
            parameter="Transfer-Encoding",
        )
        problem.headers["Connection"] = "close"
        return problem
    if encodings:
        shown = ", ".join(encodings)[:60]
        return Problem.at(
            "unsupported-media-type",
            f"Content-Encoding {shown!r} is not accepted; send the JSON uncompressed",
            parameter="Content-Encoding",
        )
    return None


class HeaderRulesMiddleware:
    """Refuse ambiguous framing and encoded bodies; add the security headers to answers."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def send_secured(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", ()))
                present = {name.lower() for name, _ in headers}
                headers += [(n, v) for n, v in SECURITY_HEADERS if n not in present]
                message["headers"] = headers
            await send(message)

        problem = _header_problem(scope)
        if problem is not None:
            await problem_response(problem)(scope, receive, send_secured)
            return
        await self.app(scope, receive, send_secured)
