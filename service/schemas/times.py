"""RFC 3339 date-times and times of day as request fields (strings, checked and parsed).

Request models are strict (no coercion), so instants travel as the strings the user wrote;
:data:`DateTime` and :data:`TimeOfDay` check them, :func:`parse_datetime` and
:func:`parse_time` turn them into aware :mod:`datetime` values. An offset is required
(``Z`` or ``+hh:mm``): a time without one is ambiguous for a zone's active period.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from datetime import datetime, time
from typing import Annotated

from pydantic import AfterValidator, Field, Strict, WithJsonSchema

__all__ = ["DateTime", "TimeOfDay", "parse_datetime", "parse_time"]

_OFFSET = r"(?:[Zz]|[+-]\d{2}:\d{2})"
_DATETIME = re.compile(r"\d{4}-\d{2}-\d{2}[Tt ]\d{2}:\d{2}:\d{2}(?:\.\d+)?" + _OFFSET)
_TIME = re.compile(r"\d{2}:\d{2}(?::\d{2}(?:\.\d+)?)?" + _OFFSET)


def _iso(text: str) -> str:
    """``text`` as :meth:`datetime.fromisoformat` reads it (``Z`` -> ``+00:00``, at most
    6 fraction digits)."""
    text = re.sub(r"[Zz]$", "+00:00", text)
    return re.sub(r"\.(\d{1,6})\d*", r".\1", text)


def parse_datetime(text: str) -> datetime:
    """An RFC 3339 date-time as an aware :class:`datetime` (``ValueError`` if it is not)."""
    if not _DATETIME.fullmatch(text):
        raise ValueError(
            f"{text!r} is not an RFC 3339 date-time with an offset "
            "(e.g. 2026-12-16T08:00:00Z or 2026-12-16T09:00:00+01:00)"
        )
    return datetime.fromisoformat(_iso(text).replace("t", "T"))


def parse_time(text: str) -> time:
    """An RFC 3339 time of day with an offset (``08:00Z``, ``08:00:00+01:00``) as an aware
    :class:`time`; ``24:00`` is not accepted (use ``00:00`` of the same window)."""
    if not _TIME.fullmatch(text):
        raise ValueError(
            f"{text!r} is not a time of day with an offset (e.g. 08:00Z or 08:00:00+01:00)"
        )
    return time.fromisoformat(_iso(text))


def _checked(parse: Callable[[str], object]) -> AfterValidator:
    def check(value: str) -> str:
        parse(value)
        return value

    return AfterValidator(check)


#: An RFC 3339 date-time string with an offset.
DateTime = Annotated[
    str,
    Strict(),
    _checked(parse_datetime),
    WithJsonSchema({"type": "string", "format": "date-time", "examples": ["2026-12-16T08:00:00Z"]}),
    Field(max_length=64),
]
#: An RFC 3339 time of day with an offset.
TimeOfDay = Annotated[
    str,
    Strict(),
    _checked(parse_time),
    WithJsonSchema(
        {
            "type": "string",
            "pattern": r"^\d{2}:\d{2}(:\d{2}(\.\d+)?)?([Zz]|[+-]\d{2}:\d{2})$",
            "examples": ["08:00Z"],
        }
    ),
    Field(max_length=32),
]
