"""The Dockerfile stays consistent with the package (no docker engine here: read its text)."""

from __future__ import annotations

import ast
import importlib
import json
import pathlib
import re
import shlex

ROOT = pathlib.Path(__file__).resolve().parents[1]
TEXT = (ROOT / "Dockerfile").read_text()


def instructions() -> list[tuple[str, str]]:
    joined = re.sub(r"\\\n", " ", TEXT)
    out = []
    for line in joined.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            word, _, rest = line.partition(" ")
            out.append((word.upper(), rest.strip()))
    return out


def exec_form(rest: str) -> list[str]:
    value = json.loads(rest)
    assert isinstance(value, list), rest
    return [str(v) for v in value]


def test_slim_python_base_matching_the_package() -> None:
    froms = [rest for word, rest in instructions() if word == "FROM"]
    assert froms and all(re.match(r"python:3\.1[1-9][\w.-]*-slim", f) for f in froms), froms


def test_copy_sources_exist_and_dockerignore_does_not_hide_them() -> None:
    ignored = {
        line.strip()
        for line in (ROOT / ".dockerignore").read_text().splitlines()
        if line.strip() and not line.startswith("#")
    }
    assert {".git", ".venv"} <= ignored
    copies = [rest for word, rest in instructions() if word == "COPY"]
    assert copies
    for rest in copies:
        *sources, _dest = shlex.split(rest)
        for src in sources:
            assert (ROOT / src).exists(), f"COPY source {src} does not exist"
            assert src.rstrip("/") not in ignored, f"{src} is excluded by .dockerignore"
    # every package the project installs is copied
    copied = {s.rstrip("/") for rest in copies for s in shlex.split(rest)[:-1]}
    assert {"pyproject.toml", "planner_core", "service"} <= copied
    readme = re.search(r'readme\s*=\s*"([^"]+)"', (ROOT / "pyproject.toml").read_text())
    assert readme is None or readme.group(1) in copied  # pip install . needs it


def test_runs_as_non_root_user() -> None:
    users = [rest for word, rest in instructions() if word == "USER"]
    assert users and users[-1] not in ("root", "0")
    # USER comes after the install step
    words = [w for w, _ in instructions()]
    assert words.index("USER") > max(i for i, w in enumerate(words) if w == "RUN")


def test_command_is_the_make_run_entry_point_on_all_interfaces() -> None:
    (cmd,) = [exec_form(rest) for word, rest in instructions() if word == "CMD"]
    assert cmd[:3] == ["python", "-m", "service"]
    assert cmd[cmd.index("--host") + 1] == "0.0.0.0"
    port = cmd[cmd.index("--port") + 1]
    assert [rest for word, rest in instructions() if word == "EXPOSE"] == [port]
    makefile = (ROOT / "Makefile").read_text()
    assert "-m service --host" in makefile  # make run uses the same entry point
    # the module it runs serves the real app
    main_src = (ROOT / "service" / "__main__.py").read_text()
    target = re.search(r'"(service(?:\.\w+)+):(\w+)"', main_src)
    assert target is not None
    module = importlib.import_module(target.group(1))
    assert hasattr(getattr(module, target.group(2)), "openapi")


def test_healthcheck_probes_healthz_with_stdlib_only() -> None:
    (check,) = [rest for word, rest in instructions() if word == "HEALTHCHECK"]
    assert "curl" not in check and "wget" not in check
    cmd = exec_form(check.split("CMD", 1)[1].strip())
    assert cmd[:2] == ["python", "-c"]
    ast.parse(cmd[2])  # valid Python
    assert "urllib.request" in cmd[2]
    port = next(rest for word, rest in instructions() if word == "EXPOSE")
    assert f"127.0.0.1:{port}/healthz" in cmd[2]


def test_user_is_numeric_uid_and_gid_10001() -> None:
    users = [rest for word, rest in instructions() if word == "USER"]
    assert users[-1] == "10001:10001"
    assert "--uid 10001" in TEXT and "--gid 10001" in TEXT


def test_tini_from_debian_is_pid_1() -> None:
    runs = " ".join(rest for word, rest in instructions() if word == "RUN")
    assert "apt-get install -y --no-install-recommends tini" in runs
    assert "rm -rf /var/lib/apt/lists/*" in runs
    (entry,) = [exec_form(rest) for word, rest in instructions() if word == "ENTRYPOINT"]
    assert entry == ["/usr/bin/tini", "--"]  # no -g: only the server gets SIGTERM, it drains
    assert [rest for word, rest in instructions() if word == "STOPSIGNAL"] == ["SIGTERM"]


def _drain_s() -> float:
    from service.settings import Settings

    # the defaults (no UAV_PLANNER_* from the environment), as the image runs them
    return float(Settings.model_construct().shutdown_timeout_s)


def test_stop_timeout_and_grace_period_exceed_the_drain_time() -> None:
    main_src = (ROOT / "service" / "__main__.py").read_text()
    assert "timeout_graceful_shutdown=settings.shutdown_timeout_s" in main_src
    stop = re.search(r"--stop-timeout (\d+)", TEXT)
    grace = re.search(r"terminationGracePeriodSeconds: (\d+)", TEXT)
    assert stop is not None and grace is not None
    assert int(stop.group(1)) > _drain_s() and int(grace.group(1)) > _drain_s()
    docs = (ROOT / "docs" / "security.md").read_text()
    for pattern in (r"--stop-timeout (\d+)", r"terminationGracePeriodSeconds: (\d+)"):
        values = [int(v) for v in re.findall(pattern, docs)]
        assert values and all(v > _drain_s() for v in values), pattern
    assert "--init" in docs and "tini" in docs
