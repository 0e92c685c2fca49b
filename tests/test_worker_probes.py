"""The worker's probes (``python -m service worker --probe live|ready``) against a real
worker process: ready once it reached its job store, not live while it is frozen (SIGSTOP),
live again when it runs on. The worker Deployment and compose use these commands."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from _wait import wait_until

pytestmark = pytest.mark.slow


def _probe(env: dict[str, str], kind: str) -> bool:
    cmd = [sys.executable, "-m", "service", "worker", "--probe", kind]
    return subprocess.run(cmd, env=env, capture_output=True, timeout=60).returncode == 0


def test_probes_follow_a_real_worker(tmp_path: Path) -> None:
    env = {
        **os.environ,
        "UAV_PLANNER_DATA_DIR": str(tmp_path / "data"),
        "UAV_PLANNER_WORKER_PROBE_DIR": str(tmp_path / "probe"),
        "UAV_PLANNER_JOB_LEASE_S": "3",  # a maintenance pass a second: fresh for 8 s
        "UAV_PLANNER_JOB_WORKERS": "1",
    }
    assert not _probe(env, "live") and not _probe(env, "ready")  # no worker yet
    worker = subprocess.Popen(
        [sys.executable, "-m", "service", "worker"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        assert wait_until(lambda: _probe(env, "ready"), timeout_s=240, interval_s=0.5)
        assert _probe(env, "live")
        os.killpg(worker.pid, signal.SIGSTOP)  # frozen: its passes stop
        assert wait_until(lambda: not _probe(env, "live"), timeout_s=60, interval_s=0.5)
        os.killpg(worker.pid, signal.SIGCONT)
        assert wait_until(lambda: _probe(env, "live"), timeout_s=60, interval_s=0.5)
    finally:
        os.killpg(worker.pid, signal.SIGCONT)
        os.killpg(worker.pid, signal.SIGTERM)
        try:
            worker.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(worker.pid, signal.SIGKILL)
            worker.wait(timeout=10)
