"""The package imports and keeps its core free of the web framework."""

import pathlib
import re

import planner_core

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_public_api_is_listed() -> None:
    for name in planner_core.__all__:
        assert hasattr(planner_core, name), name


def test_core_never_imports_web_framework() -> None:
    pattern = re.compile(r"^\s*(from|import)\s+(fastapi|starlette|uvicorn)\b", re.M)
    for path in (ROOT / "planner_core").rglob("*.py"):
        assert not pattern.search(path.read_text()), path
