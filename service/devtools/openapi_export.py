"""``python -m service.devtools.openapi_export PATH``: write the OpenAPI document (make openapi).

The committed ``openapi/openapi.json`` must equal ``app.openapi()``; ``tests/test_openapi.py``
fails on drift, and this command regenerates it.
"""

from __future__ import annotations

import json
import pathlib
import sys
from typing import Any

from ..http.app import create_app
from ..settings import Settings


def openapi_document() -> dict[str, Any]:
    """The OpenAPI document of the service (no worker pool is started)."""
    return create_app(Settings(), start_pool=False).openapi()


def render(doc: dict[str, Any]) -> str:
    """Stable text form: 2-space indent, UTF-8, trailing newline."""
    return json.dumps(doc, indent=2, ensure_ascii=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write the document to ``argv[0]`` (``-`` for stdout)."""
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 1:
        print("usage: python -m service.devtools.openapi_export PATH", file=sys.stderr)
        return 2
    text = render(openapi_document())
    if args[0] == "-":
        sys.stdout.write(text)
    else:
        path = pathlib.Path(args[0])
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        print(f"wrote {path} ({len(text)} bytes)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
