"""JSON logs with a per-request id.

One JSON object per line on stderr: ``ts`` (ISO 8601 UTC), ``level``, ``logger``,
``message``, ``request_id`` (when inside a request) and any ``fields`` passed as
``extra={"fields": {...}}``. Info-level lines never carry mission geometry: the access line
has method, route, status, duration and queue/worker figures only.
"""

from __future__ import annotations

import contextvars
import json
import logging
import sys
import time
import uuid

__all__ = [
    "JsonFormatter",
    "configure_logging",
    "request_id_from_header",
    "request_id_var",
]

#: The id of the request being served (``""`` outside a request).
request_id_var: contextvars.ContextVar[str] = contextvars.ContextVar("request_id", default="")


def request_id_from_header(value: str | None) -> str:
    """``value`` when it is a valid UUID (normalised), else a fresh random UUID."""
    if value:
        try:
            return str(uuid.UUID(value.strip()))
        except ValueError:
            pass
    return str(uuid.uuid4())


class JsonFormatter(logging.Formatter):
    """Render a record as one JSON line."""

    def format(self, record: logging.LogRecord) -> str:
        doc: dict[str, object] = {
            "ts": time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(record.created))
            + f".{int(record.msecs):03d}Z",
            "level": record.levelname.lower(),
            "logger": record.name,
            "message": record.getMessage(),
        }
        rid = request_id_var.get()
        if rid:
            doc["request_id"] = rid
        fields = getattr(record, "fields", None)
        if isinstance(fields, dict):
            for key, value in fields.items():
                doc.setdefault(str(key), value)
        if record.exc_info:
            doc["exc"] = self.formatException(record.exc_info)
        return json.dumps(doc, default=str, ensure_ascii=False)


def configure_logging(level: str = "info") -> None:
    """Send every logger (uvicorn's included) through one JSON handler on stderr."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(JsonFormatter())
    root = logging.getLogger()
    for old in list(root.handlers):
        if isinstance(old.formatter, JsonFormatter):
            root.removeHandler(old)
    root.addHandler(handler)
    root.setLevel(level.upper())
    for name in ("uvicorn", "uvicorn.error"):
        lg = logging.getLogger(name)
        lg.handlers.clear()
        lg.propagate = True
    # The service writes its own access line (with the request id); silence uvicorn's.
    access = logging.getLogger("uvicorn.access")
    access.handlers.clear()
    access.propagate = False
    access.disabled = True
