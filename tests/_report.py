"""Figures tests want shown in pytest's terminal summary (see tests/conftest.py)."""

from __future__ import annotations

from collections.abc import Callable

#: Section title -> a function returning the lines to print (empty: nothing to show).
SECTIONS: dict[str, Callable[[], list[str]]] = {}
