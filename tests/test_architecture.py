"""docs/architecture.md and docs/architecture.svg list every module that exists."""

from __future__ import annotations

import pathlib
import xml.etree.ElementTree as ET

from service.devtools import architecture

DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs"


def test_the_map_lists_exactly_the_modules_on_disk() -> None:
    listed = [path for layer in architecture.LAYERS for path, _ in layer.modules]
    assert len(listed) == len(set(listed)), "a module is listed twice"
    on_disk = architecture.modules_on_disk()
    assert set(listed) - on_disk == set(), "listed but not on disk"
    assert on_disk - set(listed) == set(), "on disk but not on the map (add it to LAYERS)"


def test_committed_picture_and_tables_are_the_rendered_ones() -> None:
    svg = (DOCS / "architecture.svg").read_text(encoding="utf-8")
    assert svg == architecture.render_svg(), "run make docs"
    ET.fromstring(svg.encode())
    md = (DOCS / "architecture.md").read_text(encoding="utf-8")
    assert architecture.render_markdown() in md, "run make docs"
    for path in architecture.modules_on_disk():
        assert f"`{path}`" in md
