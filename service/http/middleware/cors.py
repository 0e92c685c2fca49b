"""CORS (Starlette's middleware) with refused preflights answered as problem+json.

Starlette answers a refused preflight ``400 text/plain`` ("Disallowed CORS origin"); every
error of the service is an RFC 9457 problem, so the refusal becomes 400
``cors-preflight-refused`` naming what was refused (origin, method, headers), with the same
``Access-Control-*`` and ``Vary`` headers.
"""

from __future__ import annotations

from starlette.datastructures import Headers
from starlette.middleware.cors import CORSMiddleware
from starlette.responses import Response

from ..problems import Problem, problem_response

__all__ = ["ProblemCORSMiddleware"]


class ProblemCORSMiddleware(CORSMiddleware):
    """:class:`CORSMiddleware` whose refused preflights are problem documents."""

    def preflight_response(self, request_headers: Headers) -> Response:
        response = super().preflight_response(request_headers)
        if response.status_code < 400:
            return response
        refused = bytes(response.body).decode("utf-8", "replace").removeprefix("Disallowed CORS ")
        problem = Problem.at(
            "cors-preflight-refused",
            f"CORS preflight refused: {refused} not allowed",
            parameter={"origin": "Origin", "method": "Access-Control-Request-Method"}.get(
                refused.split(",")[0].strip(), "Access-Control-Request-Headers"
            ),
        )
        for name, value in response.headers.items():
            if name.lower().startswith("access-control-") or name.lower() == "vary":
                problem.headers[name] = value
        return problem_response(problem)
