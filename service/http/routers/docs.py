"""``/docs`` (Swagger UI) and ``/redoc`` (ReDoc) served offline, from the package.

FastAPI's own viewers load their JavaScript, CSS, favicon (and ReDoc its Google fonts) from
CDNs, which leaves a blank page on an air-gapped network. The distribution files are vendored
under ``service/http/static/`` (package data, so an installed wheel has them; versions,
sources and checksums in ``service/http/static/README.md``) and served at :data:`STATIC_PATH`;
the two HTML pages reference nothing but same-origin URLs.

The assets are immutable for a given release of the package, so they are served with a
day of ``Cache-Control: private, max-age`` (and an ETag) instead of the ``no-store`` every
other answer gets (:mod:`service.http.middleware.headers` keeps a header a route has set).
"""

from __future__ import annotations

from importlib import resources

from fastapi import APIRouter, FastAPI, Request
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles
from starlette.types import Message, Receive, Scope, Send

__all__ = [
    "ASSETS",
    "DOCS_PATH",
    "REDOC_PATH",
    "STATIC_PATH",
    "install_docs",
    "static_files",
]

DOCS_PATH = "/docs"
REDOC_PATH = "/redoc"
#: Where the vendored viewer assets are served.
STATIC_PATH = "/static/docs"

#: The vendored files (relative to ``service/http/static``) the pages load, with their
#: media types (checked by the tests; the LICENSE files ship next to them).
ASSETS: dict[str, str] = {
    "swagger-ui/swagger-ui-bundle.js": "text/javascript",
    "swagger-ui/swagger-ui.css": "text/css",
    "swagger-ui/favicon-32x32.png": "image/png",
    "redoc/redoc.standalone.js": "text/javascript",
}

_CACHE_CONTROL = "private, max-age=86400"


def static_files() -> resources.abc.Traversable:
    """The packaged ``service/http/static`` directory."""
    return resources.files("service.http").joinpath("static")


class _CachedStaticFiles(StaticFiles):
    """:class:`StaticFiles` whose answers may be cached by the browser (see the module doc)."""

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        async def send_cached(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = [(n, v) for n, v in message.get("headers", ()) if n != b"cache-control"]
                headers.append((b"cache-control", _CACHE_CONTROL.encode()))
                message["headers"] = headers
            await send(message)

        await super().__call__(scope, receive, send_cached)


def _url(root_path: str, name: str) -> str:
    return f"{root_path}{STATIC_PATH}/{name}"


def install_docs(app: FastAPI) -> None:
    """Add ``/docs``, ``/redoc`` and the static assets to ``app``.

    ``app`` must have been created with ``docs_url=None, redoc_url=None`` (FastAPI's CDN
    pages would shadow these).
    """
    router = APIRouter(include_in_schema=False)

    @router.get(DOCS_PATH, response_class=HTMLResponse)
    async def swagger_ui(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "").rstrip("/")
        return get_swagger_ui_html(
            openapi_url=root + (app.openapi_url or "/openapi.json"),
            title=f"{app.title} - Swagger UI",
            swagger_js_url=_url(root, "swagger-ui/swagger-ui-bundle.js"),
            swagger_css_url=_url(root, "swagger-ui/swagger-ui.css"),
            swagger_favicon_url=_url(root, "swagger-ui/favicon-32x32.png"),
            oauth2_redirect_url=None,  # no OAuth2 flows: the API keys are headers
        )

    @router.get(REDOC_PATH, response_class=HTMLResponse)
    async def redoc(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "").rstrip("/")
        return get_redoc_html(
            openapi_url=root + (app.openapi_url or "/openapi.json"),
            title=f"{app.title} - ReDoc",
            redoc_js_url=_url(root, "redoc/redoc.standalone.js"),
            redoc_favicon_url=_url(root, "swagger-ui/favicon-32x32.png"),
            with_google_fonts=False,
        )

    app.include_router(router)
    app.mount(
        STATIC_PATH,
        _CachedStaticFiles(directory=str(static_files()), check_dir=True),
        name="docs-static",
    )
