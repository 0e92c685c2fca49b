"""Shared pytest hooks: the contract-fuzzing case counts are printed in the terminal summary."""

from __future__ import annotations

from typing import Any

import _report


def pytest_terminal_summary(terminalreporter: Any) -> None:
    for title, lines in _report.SECTIONS.items():
        if lines():
            terminalreporter.section(title, sep="-")
            for line in lines():
                terminalreporter.write_line(line)
