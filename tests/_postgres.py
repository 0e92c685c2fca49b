"""A throw-away PostgreSQL server for the tests (no tests here).

:func:`postgres_server` creates a cluster in a fresh temporary directory with ``initdb``,
starts it with ``pg_ctl`` on a free loopback port (its socket in that directory, trust
authentication for the local user ``postgres``), yields its URL and removes it afterwards.
PostgreSQL refuses to run as root, so under root (CI) the cluster belongs to the ``postgres``
system user (or ``nobody``) and every command runs through ``runuser``. The binaries come
from ``PATH`` or ``/usr/lib/postgresql/*/bin`` (``make test`` installs the Debian package
when neither has them).
"""

from __future__ import annotations

import contextlib
import glob
import os
import pwd
import shutil
import subprocess
import tempfile
from collections.abc import Iterator

from _server import free_port

__all__ = ["pg_bin", "postgres_server"]


def pg_bin(name: str) -> str | None:
    """The path of PostgreSQL program ``name`` (newest installed version), or ``None``."""
    found = shutil.which(name)
    if found:
        return found
    candidates = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"))
    return candidates[-1] if candidates else None


def _owner() -> str | None:
    """The unprivileged user to run the server as (``None``: the current user, not root)."""
    if os.geteuid() != 0:
        return None
    for name in ("postgres", "nobody"):
        with contextlib.suppress(KeyError):
            pwd.getpwnam(name)
            return name
    raise RuntimeError("running as root and neither a postgres nor a nobody user exists")


def _run(owner: str | None, *cmd: str) -> None:
    full = ["runuser", "-u", owner, "--", *cmd] if owner else list(cmd)
    subprocess.run(full, check=True, capture_output=True, timeout=120)


@contextlib.contextmanager
def postgres_server() -> Iterator[str]:
    """A running PostgreSQL server; yields ``postgresql://postgres@127.0.0.1:PORT/postgres``."""
    initdb, pg_ctl = pg_bin("initdb"), pg_bin("pg_ctl")
    if initdb is None or pg_ctl is None:
        raise RuntimeError("PostgreSQL is not installed (make test installs it: apt-get)")
    owner = _owner()
    root = tempfile.mkdtemp(prefix="uav-planner-pg-")
    if owner:
        entry = pwd.getpwnam(owner)
        os.chown(root, entry.pw_uid, entry.pw_gid)
    data, port = os.path.join(root, "data"), free_port()
    try:
        _run(owner, initdb, "-D", data, "-U", "postgres", "-A", "trust", "--no-sync", "-E", "UTF8")
        options = f"-p {port} -k {root} -c listen_addresses=127.0.0.1 -c fsync=off"
        _run(owner, pg_ctl, "-D", data, "-o", options, "-l", f"{root}/log", "-w", "start")
        try:
            yield f"postgresql://postgres@127.0.0.1:{port}/postgres"
        finally:
            with contextlib.suppress(subprocess.SubprocessError):
                _run(owner, pg_ctl, "-D", data, "-m", "immediate", "-w", "stop")
    finally:
        shutil.rmtree(root, ignore_errors=True)
