"""The README's examples work as written."""

from __future__ import annotations

import json
import pathlib
import re

from service.request import parse_request

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_readme_names_the_two_setup_commands() -> None:
    assert "make run" in README and "make test" in README


def test_readme_request_example_is_valid() -> None:
    (block,) = _blocks("json")
    mission = parse_request(json.loads(block))
    assert len(mission.nogo_zones) == 2 and len(mission.aois) == 1
    assert mission.approach_azimuth_deg == 120
    from planner_core import plan

    result = plan(mission)
    assert len(result.routes) == 3
    assert all(abs((r.approach_azimuth_deg - 120 + 180) % 360 - 180) <= 90 for r in result.routes)


def test_readme_library_example_runs(capsys) -> None:
    (block,) = _blocks("python")
    exec(compile(block, "README.md", "exec"), {})
    lines = capsys.readouterr().out.splitlines()
    assert lines and lines[0].startswith("1 ")


def test_readme_lists_every_setting() -> None:
    from service.settings import Settings

    for name in Settings.model_fields:
        assert f"UAV_PLANNER_{name.upper()}" in README, name
