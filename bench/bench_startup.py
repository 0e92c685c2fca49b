"""Start-up time of the service: process start to ``/readyz`` 200 (``python -m bench startup``).

Compiles the kernel cache first (``python -m planner_core.compile_kernels``: a cache load when
it is warm), then starts ``python -m service`` ``STARTUP_RUNS`` times (default 5) in each of
two set-ups and polls ``/readyz`` every 20 ms (each poll costs the starting server CPU):

- ``warm cache``: numba's cache as ``make run`` leaves it (in the package, or
  ``NUMBA_CACHE_DIR``);
- ``image``: like the container, an empty ``NUMBA_CACHE_DIR`` in a fresh directory each run,
  filled from the prebuilt cache (``PLANNER_CORE_PREBUILT_KERNELS``) at import.

Prints the median, minimum and maximum seconds from process start to the first 200 (one
worker ready: the pool accepts plans) and to every worker live, with 2 workers. Nothing is
asserted: the machines are shared. ``STARTUP_PYTHON``, ``STARTUP_CWD`` and ``STARTUP_UID`` run
another installation (e.g. a read-only one, as a non-root user); docs/service.md, "Deploying".
"""

from __future__ import annotations

import os
import pathlib
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping

import httpx

from .bench_http import _free_port

ROOT = pathlib.Path(__file__).resolve().parents[1]
WORKERS = 2


def time_to_ready(
    python: str, *, cwd: str, env: Mapping[str, str], uid: int | None = None, timeout_s: float = 120
) -> tuple[float, float]:
    """Seconds from starting ``python -m service`` to its first ``/readyz`` 200, and to
    every worker live; the server is stopped (SIGTERM) before returning."""
    port = _free_port()
    url = f"http://127.0.0.1:{port}/readyz"
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [python, "-m", "service", "--host", "127.0.0.1", "--port", str(port)],
        cwd=cwd,
        env=dict(env),
        user=uid,
        group=uid,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    first: float | None = None
    try:
        with httpx.Client(timeout=0.5) as client:
            while time.perf_counter() - t0 < timeout_s:
                if proc.poll() is not None:
                    raise RuntimeError(f"the service exited during start-up ({proc.returncode})")
                try:
                    r = client.get(url)
                except httpx.HTTPError:
                    r = None
                if r is not None and r.status_code == 200:
                    first = first or time.perf_counter() - t0
                    if r.json().get("workers_live") == int(env["UAV_PLANNER_WORKERS"]):
                        return first, time.perf_counter() - t0
                time.sleep(0.02)
        raise RuntimeError(f"the service was not ready within {timeout_s} s")
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _row(name: str, times: list[tuple[float, float]]) -> str:
    cells = []
    for values in zip(*times, strict=True):
        cells.append(f"{statistics.median(values):6.2f} {min(values):6.2f} {max(values):6.2f}")
    return f"{name:<11} {len(times):4d}   " + "   ".join(cells)


def _compile(python: str, cwd: str, env: Mapping[str, str]) -> pathlib.Path:
    """Run ``python -m planner_core.compile_kernels``; the ``kernels-<key>`` it filled."""
    out = subprocess.run(
        [python, "-m", "planner_core.compile_kernels"],
        cwd=cwd,
        env=dict(env),
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    print(out)
    return pathlib.Path(out.split(" cached in ", 1)[1].rsplit(" (", 1)[0])


def main() -> None:
    """Run the set-ups (``STARTUP_SETUPS``, default ``warm,image``) and print the table."""
    python = os.environ.get("STARTUP_PYTHON", sys.executable)
    cwd = os.environ.get("STARTUP_CWD", str(ROOT))
    uid = int(os.environ["STARTUP_UID"]) if os.environ.get("STARTUP_UID") else None
    runs = int(os.environ.get("STARTUP_RUNS", "5"))
    setups = os.environ.get("STARTUP_SETUPS", "warm,image").split(",")
    base = {
        **os.environ,
        "UAV_PLANNER_WORKERS": str(WORKERS),
        "UAV_PLANNER_LOG_LEVEL": "warning",
        "PYTHONDONTWRITEBYTECODE": "1",
    }
    prebuilt_env = base.pop("PLANNER_CORE_PREBUILT_KERNELS", None)
    scratch = pathlib.Path(tempfile.mkdtemp(prefix="bench-startup-"))
    scratch.chmod(0o755)  # the runs may be another user's
    try:
        if prebuilt_env is None or "warm" in setups:  # the cache as make run builds it
            cache = _compile(python, cwd, base)
        if prebuilt_env is None:  # the image's prebuilt cache: a copy of that one
            shutil.copytree(cache, scratch / "prebuilt" / cache.name)
        prebuilt = prebuilt_env or str(scratch / "prebuilt")
        print(f"{WORKERS} workers, {os.cpu_count()} CPUs, python {python}, cwd {cwd}, uid {uid}")
        print("set-up      runs   first 200: median min max (s)   all workers: median min max (s)")
        if "warm" in setups:
            warm = [time_to_ready(python, cwd=cwd, env=base, uid=uid) for _ in range(runs)]
            print(_row("warm cache", warm), flush=True)
        if "image" in setups:
            image = []
            for i in range(runs):  # a fresh /tmp each run, as a new container gets
                tmp = scratch / f"tmp{i}"
                tmp.mkdir()
                if uid is not None:
                    os.chown(tmp, uid, uid)
                env = {
                    **base,
                    "TMPDIR": str(tmp),
                    "NUMBA_CACHE_DIR": str(tmp / "numba-cache"),
                    "PLANNER_CORE_PREBUILT_KERNELS": prebuilt,
                }
                image.append(time_to_ready(python, cwd=cwd, env=env, uid=uid))
            print(_row("image", image))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
