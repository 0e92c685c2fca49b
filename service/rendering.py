"""Renderings of a response document (``?format=``), run inside the planner workers.

The registry maps a format name to its media type and a function from the response
document (a dict) to bytes. Only ``geojson`` exists today; a new format is one entry here,
the HTTP layer picks up the names for validation and OpenAPI.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["DEFAULT_FORMAT", "RENDERINGS", "Rendering", "render"]


@dataclass(frozen=True, slots=True)
class Rendering:
    """One output format: its media type and renderer ``document -> bytes``."""

    media_type: str
    render: Callable[[Mapping[str, Any]], bytes]


def _geojson(doc: Mapping[str, Any]) -> bytes:
    # allow_nan=False: a NaN would make the document invalid JSON; it is a planner bug.
    return json.dumps(doc, allow_nan=False, ensure_ascii=False, separators=(",", ":")).encode()


DEFAULT_FORMAT = "geojson"

RENDERINGS: dict[str, Rendering] = {
    "geojson": Rendering("application/geo+json", _geojson),
}


def render(doc: Mapping[str, Any], fmt: str = DEFAULT_FORMAT) -> tuple[bytes, str]:
    """Render ``doc`` in format ``fmt``; returns ``(body, media_type)``. O(size of doc)."""
    rendering = RENDERINGS[fmt]
    return rendering.render(doc), rendering.media_type
