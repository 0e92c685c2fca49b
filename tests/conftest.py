"""Shared pytest hooks: the contract-fuzzing case counts are printed in the terminal summary;
the compiled kernels are compiled (into numba's disk cache) once before any test runs; job
stores go to a temporary directory."""

from __future__ import annotations

import math
import os
import tempfile
from typing import Any

import _report
import pytest

# Servers and apps built by the tests keep their job store in a temporary directory and
# run no job workers unless a test asks for them (tests/test_jobs*.py do).
os.environ.setdefault("UAV_PLANNER_DATA_DIR", tempfile.mkdtemp(prefix="uav-planner-data-"))
os.environ.setdefault("UAV_PLANNER_JOB_WORKERS", "0")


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
