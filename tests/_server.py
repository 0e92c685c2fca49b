"""A real ``python -m service`` (uvicorn) on a free loopback port, for the process-level tests.

Shared by tests/test_api_uvicorn.py, tests/test_faults.py and tests/test_security.py (and the
load run in bench/load.py uses the same command line). The server runs the injectable test
task (tests/test_pool_tasks.py) unless ``task=`` says otherwise; settings are passed as
keyword arguments and become ``UAV_PLANNER_*`` variables; ``nofile`` caps the server's open
file descriptors (to provoke ``accept()`` failures).
"""

from __future__ import annotations

import os
import pathlib
import resource
import signal
import socket
import subprocess
import sys
from collections.abc import Mapping
from typing import Any

import httpx
from _wait import wait_until

ROOT = pathlib.Path(__file__).resolve().parents[1]
TESTS = ROOT / "tests"
PREFIX = "urn:uav-mission-planner:problem:"
JSON = {"content-type": "application/json"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def problem_type(r: httpx.Response) -> str:
    """The problem ``type`` slug of a problem+json answer (asserting it is one)."""
    assert r.headers["content-type"].startswith("application/problem+json"), r.text
    value: str = r.json()["type"]
    return value.removeprefix(PREFIX)


def _limit_files(count: int) -> None:
    """In the child before exec: at most ``count`` open file descriptors (RLIMIT_NOFILE)."""
    resource.setrlimit(resource.RLIMIT_NOFILE, (count, count))


class Server:
    """A ``python -m service`` subprocess on 127.0.0.1 with the given settings.

    ``cwd`` and ``env`` (extra variables) default to the repository and nothing; the process
    gets its own session (process group), like under a service manager.
    """

    def __init__(
        self,
        log_path: pathlib.Path,
        *,
        cwd: pathlib.Path | None = None,
        env: Mapping[str, str] | None = None,
        wait: bool = True,
        nofile: int | None = None,
        **settings: Any,
    ) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        full_env = {
            **os.environ,
            "PYTHONPATH": os.pathsep.join([str(TESTS), str(ROOT)]),
            "UAV_PLANNER_TASK": "test_pool_tasks:scenario_task",
            "UAV_PLANNER_LOG_LEVEL": "warning",
        }
        full_env.update({f"UAV_PLANNER_{k.upper()}": str(v) for k, v in settings.items()})
        full_env.update(env or {})
        self.log_path = log_path
        self._log = log_path.open("wb")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "service", "--host", "127.0.0.1", "--port", str(self.port)],
            cwd=cwd or ROOT,
            env=full_env,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # its own process group, like a service manager's
            preexec_fn=None if nofile is None else lambda: _limit_files(nofile),
        )
        if wait:
            self.wait_ready()

    def wait_ready(self, timeout_s: float = 30.0, headers: Mapping[str, str] | None = None) -> None:
        def ready() -> bool:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited: {self.log_path.read_text()[-2000:]}")
            try:
                r = httpx.get(self.url + "/readyz", timeout=1.0, headers=headers)
            except httpx.HTTPError:
                return False
            return r.status_code == 200

        if not wait_until(ready, timeout_s, interval_s=0.05):
            raise RuntimeError(f"server not ready: {self.log_path.read_text()[-2000:]}")

    def log_text(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def pids(self) -> list[int]:
        """The server and all its descendants (forkserver, workers), from /proc."""
        children: dict[int, list[int]] = {}
        for entry in pathlib.Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            children.setdefault(ppid, []).append(int(entry.name))
        out, todo = [], [self.proc.pid]
        while todo:
            pid = todo.pop()
            out.append(pid)
            todo.extend(children.get(pid, []))
        return out

    def rss_mb(self) -> float:
        """Resident memory of the server and its descendants (MiB)."""
        total_kb = 0
        for pid in self.pids():
            try:
                status = pathlib.Path(f"/proc/{pid}/status").read_text()
            except OSError:
                continue
            for line in status.splitlines():
                if line.startswith("VmRSS:"):
                    total_kb += int(line.split()[1])
        return total_kb / 1024

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self._log.close()
        return self.proc.returncode
