"""Injectable worker tasks for the pool and API tests (no tests here).

Each is called in a worker as ``fn(doc, limits=..., time_budget_s=..., fmt=...)`` like
``service.planning.plan_rendered``; the request document says what to do, so one pool can
serve every scenario: ``{"action": "echo" | "sleep" | "spin" | "crash" | "invalid" |
"infeasible" | "budget" | "bug" | "memory" | "allocate" | "vmsize" | "rlimit" | "gil",
"seconds": float, "megabytes": int, "n": int}``.
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path
from typing import Any

from planner_core import (
    ComputeBudgetExceededError,
    Deadline,
    FieldError,
    InfeasibleMissionError,
    MissionValidationError,
)


def _document(doc: dict[str, Any], **extra: Any) -> dict[str, Any]:
    return {
        "type": "FeatureCollection",
        "features": [],
        "plan": {
            "algorithm": "test",
            "worker_pid": os.getpid(),
            "echo": doc.get("echo"),
            "timings_ms": {"search": 1.5, "total": 2.0},
            **extra,
        },
    }


def scenario_task(
    doc: Any,
    *,
    limits: Any = None,
    time_budget_s: float | None = None,
    fmt: str = "geojson",
    **_options: Any,
) -> Any:
    """Do what ``doc["action"]`` says (default: echo)."""
    action = doc.get("action", "echo") if isinstance(doc, dict) else "echo"
    seconds = float(doc.get("seconds", 0.0)) if isinstance(doc, dict) else 0.0
    if isinstance(doc, dict) and doc.get("pid_file"):
        with open(doc["pid_file"], "w") as fh:  # lets a test find (and kill) this worker
            fh.write(str(os.getpid()))
    if action == "sleep":
        time.sleep(seconds)
    elif action == "spin":  # ignores the cooperative deadline: only the hard kill stops it
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            pass
    elif action == "cooperative":  # honours the deadline like the planner
        deadline = Deadline.after(time_budget_s)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            deadline.check("search")
            time.sleep(0.01)
    elif action == "crash":
        os._exit(17)
    elif action == "invalid":
        raise MissionValidationError(
            [
                FieldError(("vehicle", "turn_radius_m"), "vehicle.turn_radius_m must be > 0"),
                FieldError(("options", "routes"), "options.routes must be >= 1"),
            ]
        )
    elif action == "infeasible":
        raise InfeasibleMissionError(
            "range",
            "straight-line distance 312 km exceeds max_range_m 300 km",
            diagnostics={"distance_m": 312000.0, "max_range_m": 300000.0},
        )
    elif action == "budget":
        raise ComputeBudgetExceededError("max_nodes", "graph would have 9000 nodes > 5000")
    elif action == "bug":
        raise ZeroDivisionError("division by zero")
    elif action == "memory":
        raise MemoryError
    elif action == "allocate":  # really allocate (and touch) `megabytes` MiB
        block = bytearray(int(doc.get("megabytes", 64)) * 1024 * 1024)
        block[:: 1 << 16] = b"x" * len(block[:: 1 << 16])
        del block
    elif action == "vmsize":  # report the worker's address-space size (MiB)
        status = Path("/proc/self/status").read_text()
        vm = next(
            int(line.split()[1]) for line in status.splitlines() if line.startswith("VmSize:")
        )
        return _document(doc, vmsize_mb=vm // 1024)
    elif action == "gil":  # one long C call holding the GIL: no heartbeat meanwhile
        sum(range(int(doc.get("n", 100_000_000))))
    elif action == "rlimit":  # report the worker's RLIMIT_AS (bytes; -1 = unlimited)
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        return _document(doc, rlimit_as=soft if soft != resource.RLIM_INFINITY else -1)
    seen = dataclasses.asdict(limits) if dataclasses.is_dataclass(limits) else limits
    return _document(doc if isinstance(doc, dict) else {}, limits=seen)
