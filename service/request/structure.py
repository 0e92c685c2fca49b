"""Structural limits of a decoded request document, checked before it reaches a worker.

A body under the size limit can still be hostile in shape: nested hundreds of levels deep
(which the pickling of the document for the worker cannot survive), with 100,000 members in
one object, a member name of megabytes, or an integer of a thousand digits. :func:`check_structure`
walks the decoded document once, iteratively (no recursion, O(size)), and reports the first
violation with the JSON pointer of the place:

- too deep, too many members (one object or all), a member name too long: the JSON is
  *structurally* unacceptable -> :class:`StructureError` (``kind="structure"``, HTTP 400
  ``malformed-json``, like the body nested 100,000 deep that the parser refuses);
- a string too long, an integer beyond 2**53 (I-JSON, RFC 7493: not exactly representable as
  a double): a value no field accepts -> ``kind="value"`` (HTTP 422 ``invalid-request``).
"""

from __future__ import annotations

from dataclasses import dataclass

from .pointers import to_pointer

__all__ = [
    "DEFAULT_STRUCTURE_LIMITS",
    "MAX_SAFE_INTEGER",
    "StructureError",
    "StructureLimits",
    "check_structure",
    "clip",
]

#: Largest integer magnitude accepted anywhere in a request (2**53, RFC 7493 section 2.2).
MAX_SAFE_INTEGER = 2**53

#: Longest pointer put in an error (characters); a longer one is cut (with its length).
_MAX_POINTER_CHARS = 400


def clip(text: str, limit: int = 100) -> str:
    """``text`` when it has at most ``limit`` characters, else its start, an ellipsis and the
    original length (``"aaaa… (1900000 characters)"``)."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}… ({len(text)} characters)"


@dataclass(frozen=True, slots=True)
class StructureLimits:
    """The structural limits (the HTTP layer fills them from its settings)."""

    max_depth: int = 64
    max_keys: int = 100_000
    max_object_keys: int = 256
    max_key_chars: int = 256
    max_string_chars: int = 4096


DEFAULT_STRUCTURE_LIMITS = StructureLimits()


class StructureError(ValueError):
    """A structural limit is exceeded at ``pointer``; ``kind`` is ``structure`` or ``value``."""

    def __init__(self, kind: str, pointer: str, detail: str, limit: str) -> None:
        super().__init__(detail)
        self.kind = kind
        self.pointer = clip(pointer, _MAX_POINTER_CHARS)
        self.detail = detail
        self.limit = limit


def _where(path: tuple[str | int, ...]) -> str:
    return to_pointer(path) or "the request"


def check_structure(doc: object, limits: StructureLimits = DEFAULT_STRUCTURE_LIMITS) -> None:
    """Raise :class:`StructureError` at the first place ``doc`` exceeds ``limits``.

    The root object is level 1; ``{"a": [1]}`` is two levels deep.
    """
    keys = 0
    # (node, path, depth); the path is built only for containers and reported values
    stack: list[tuple[object, tuple[str | int, ...], int]] = [(doc, (), 1)]
    while stack:
        node, path, depth = stack.pop()
        if isinstance(node, dict):
            if depth > limits.max_depth:
                raise StructureError(
                    "structure",
                    to_pointer(path),
                    f"the JSON is nested more than {limits.max_depth} levels deep at "
                    f"{clip(_where(path))}",
                    "max_json_depth",
                )
            n = len(node)
            if n > limits.max_object_keys:
                raise StructureError(
                    "structure",
                    to_pointer(path),
                    f"the object at {clip(_where(path))} has {n} members; the limit is "
                    f"{limits.max_object_keys}",
                    "max_object_keys",
                )
            keys += n
            if keys > limits.max_keys:
                raise StructureError(
                    "structure",
                    "",
                    f"the request has more than {limits.max_keys} object members in total",
                    "max_json_keys",
                )
            for key, value in node.items():
                if len(key) > limits.max_key_chars:
                    raise StructureError(
                        "structure",
                        to_pointer(path),
                        f"a member name in the object at {clip(_where(path))} has {len(key)} "
                        f"characters ({clip(repr(key), 40)}); the limit is "
                        f"{limits.max_key_chars}",
                        "max_key_chars",
                    )
                if isinstance(value, dict | list | str | int) and not isinstance(value, bool):
                    stack.append((value, (*path, key), depth + 1))
        elif isinstance(node, list):
            if depth > limits.max_depth:
                raise StructureError(
                    "structure",
                    to_pointer(path),
                    f"the JSON is nested more than {limits.max_depth} levels deep at "
                    f"{clip(_where(path))}",
                    "max_json_depth",
                )
            for i, value in enumerate(node):
                if isinstance(value, dict | list | str) or (
                    type(value) is int and not -MAX_SAFE_INTEGER <= value <= MAX_SAFE_INTEGER
                ):
                    stack.append((value, (*path, i), depth + 1))
        elif isinstance(node, str):
            if len(node) > limits.max_string_chars:
                raise StructureError(
                    "value",
                    to_pointer(path),
                    f"{clip(_where(path))}: a string of {len(node)} characters; the limit is "
                    f"{limits.max_string_chars}",
                    "max_string_chars",
                )
        elif type(node) is int and not -MAX_SAFE_INTEGER <= node <= MAX_SAFE_INTEGER:
            digits = len(str(abs(node)))
            raise StructureError(
                "value",
                to_pointer(path),
                f"{clip(_where(path))}: an integer of {digits} digits; integers must be "
                f"within ±2**53 ({MAX_SAFE_INTEGER})",
                "max_safe_integer",
            )
