"""Shared pytest hooks: the contract-fuzzing case counts are printed in the terminal summary;
the compiled kernels are compiled (into numba's disk cache) once before any test runs."""

from __future__ import annotations

import math
from typing import Any

import _report
import pytest


@pytest.fixture(scope="session", autouse=True)
def _compiled_kernels() -> None:
    """Compile every kernel in this process first, so that worker processes started by the
    tests load them from the disk cache (a fraction of a second) instead of each compiling
    them while a test waits on its first request."""
    from planner_core.planner import warm_up

    assert not math.isnan(warm_up()), "the compiled kernels failed to compile"


def pytest_terminal_summary(terminalreporter: Any) -> None:
    for title, lines in _report.SECTIONS.items():
        if lines():
            terminalreporter.section(title, sep="-")
            for line in lines():
                terminalreporter.write_line(line)
