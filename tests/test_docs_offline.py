"""/docs and /redoc work offline: only same-origin URLs, assets served from the package."""

from __future__ import annotations

import pathlib
import re
import subprocess
import sys
import warnings
from collections.abc import Iterator

import pytest

from service.http.app import create_app
from service.http.routers.docs import ASSETS, STATIC_PATH, static_files
from service.settings import Settings

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

ROOT = pathlib.Path(__file__).resolve().parents[1]
LICENSES = ("swagger-ui/LICENSE", "swagger-ui/NOTICE", "redoc/LICENSE")


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(), start_pool=False)) as c:
        yield c


def _urls(html: str) -> list[str]:
    return re.findall(r"""(?:src|href|spec-url|url:)\s*=?\s*["']([^"']+)["']""", html)


@pytest.mark.parametrize(
    ("path", "expected"),
    [
        ("/docs", {"swagger-ui/swagger-ui-bundle.js", "swagger-ui/swagger-ui.css"}),
        ("/redoc", {"redoc/redoc.standalone.js"}),
    ],
)
def test_viewer_pages_reference_only_same_origin_urls(
    client: TestClient, path: str, expected: set[str]
) -> None:
    r = client.get(path)
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/html")
    urls = _urls(r.text)
    assert "/openapi.json" in urls
    for url in urls:
        assert url.startswith("/") and not url.startswith("//"), url  # no scheme, no host
    assert "http://" not in r.text and "https://" not in r.text  # no CDN, no Google fonts
    assert {f"{STATIC_PATH}/{name}" for name in expected} <= set(urls)
    for url in urls:  # everything the page loads is served here
        assert client.get(url).status_code == 200, url


def test_root_path_prefixes_the_asset_urls() -> None:
    with TestClient(create_app(Settings(), start_pool=False), root_path="/planner") as c:
        urls = _urls(c.get("/docs").text)
    assert urls and all(u.startswith("/planner/") for u in urls), urls


@pytest.mark.parametrize(("name", "media_type"), sorted(ASSETS.items()))
def test_assets_are_served_with_their_media_types(
    client: TestClient, name: str, media_type: str
) -> None:
    r = client.get(f"{STATIC_PATH}/{name}")
    assert r.status_code == 200
    assert r.headers["content-type"].split(";")[0] == media_type
    assert r.headers["x-content-type-options"] == "nosniff"  # so the type must be right
    assert r.headers["cache-control"] == "private, max-age=86400"
    assert r.content == static_files().joinpath(name).read_bytes()
    again = client.get(f"{STATIC_PATH}/{name}", headers={"if-none-match": r.headers["etag"]})
    assert again.status_code == 304


def test_assets_are_the_real_distributions() -> None:
    bundle = static_files().joinpath("swagger-ui/swagger-ui-bundle.js").read_text("utf-8")
    assert "SwaggerUIBundle" in bundle and len(bundle) > 500_000
    redoc = static_files().joinpath("redoc/redoc.standalone.js").read_text("utf-8")
    assert "Redoc" in redoc and len(redoc) > 500_000
    for name in LICENSES:
        assert static_files().joinpath(name).read_text("utf-8").strip()


@pytest.mark.parametrize("path", [f"{STATIC_PATH}/nope.js", f"{STATIC_PATH}/../app.py"])
def test_unknown_assets_are_404_problems(client: TestClient, path: str) -> None:
    r = client.get(path)
    assert r.status_code == 404
    assert r.headers["content-type"] == "application/problem+json"


def test_package_data_ships_the_assets(tmp_path: pathlib.Path) -> None:
    """What setuptools copies into a wheel (build_py: packages plus package data)."""
    setup = "from setuptools import setup; setup()"
    subprocess.run(
        [sys.executable, "-c", setup, "-q", "build_py", "--build-lib", str(tmp_path)],
        cwd=ROOT,
        check=True,
        timeout=120,
        capture_output=True,
    )
    static = tmp_path / "service" / "http" / "static"
    for name in (*ASSETS, *LICENSES, "README.md"):
        assert (static / name).is_file(), name
        assert (static / name).read_bytes() == static_files().joinpath(name).read_bytes()
    assert not (tmp_path / "service" / "devtools").exists()  # still excluded
