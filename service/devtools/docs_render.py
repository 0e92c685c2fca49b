"""Render the README figures: ``python -m service.devtools.docs_render docs`` (``make docs``).

Plans ``examples/paper_scenario.json`` (the paper's section VII scenario: 3 x 3 degrees,
8 no-go zones, 20 AOIs, turn limit 60 deg) with the paper's three weight settings and
writes, into the output directory:

- ``paper-fig2.svg``: the scenario with its graph (regular nodes, expanded-zone vertices)
  and the range ellipse, as the paper's figure 2;
- ``paper-fig3.svg``: W = 0/1/0/0 (AOIs only), figure 3;
- ``paper-fig4.svg``: W = 0/1/0/10 with a 120 deg approach azimuth at the end, figure 4;
- ``paper-fig5.svg``: W = 1/1/20/0 (few waypoints, short), figure 5;
- ``paper-results.md``: the three ranked routes of each setting (cost, length, flown
  track, waypoints, AOIs visited) in fillet mode (the default: every route flyable with
  arcs of the turn radius) and in point mode (the paper's polylines), next to what the
  paper reports;
- ``turn-models.md``: the best route of every example mission in both turn models side by
  side (legs, flown track, flight time, clearance of the flown track, deepest entry of a
  flown arc into an expanded zone).

The figures show fillet mode.

The output is deterministic (no timings, no dates), so regenerated files only change when
the planner's results do.
"""

from __future__ import annotations

import argparse
import copy
import json
import pathlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from planner_core.alternatives import CORRIDOR_FRACTION, MIN_CORRIDOR_M
from planner_core.graph import build_graph
from planner_core.mission import Options
from planner_core.planner import PlanResult, plan

from ..formats.svg import render_scenario_svg, render_svg
from ..request import parse_request

__all__ = ["SETTINGS", "Setting", "main", "render_docs", "update_readme"]

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "examples" / "paper_scenario.json"


@dataclass(frozen=True, slots=True)
class Setting:
    """One of the paper's weight settings and what the paper reports for it."""

    figure: int
    weights: tuple[float, float, float, float]  # W_L, W_D, W_N, W_H
    approach_azimuth_deg: float | None
    paper_says: str


SETTINGS: tuple[Setting, ...] = (
    Setting(
        3,
        (0.0, 1.0, 0.0, 0.0),
        None,
        "each of the three best paths selects four AOIs, the first AOI common to all",
    ),
    Setting(
        4,
        (0.0, 1.0, 0.0, 10.0),
        120.0,
        "all three paths approach F at the specified angle; the optimal path passes three "
        "AOIs, the other two four each",
    ),
    Setting(
        5,
        (1.0, 1.0, 20.0, 0.0),
        None,
        "fewer waypoints: the optimal path has one turning and passes one AOI",
    ),
)


def _request(
    setting: Setting | None, *, include_graph: bool = False, turn_model: str = "fillet"
) -> dict[str, Any]:
    doc: dict[str, Any] = copy.deepcopy(json.loads(SCENARIO.read_text()))
    doc.setdefault("options", {})["turn_model"] = turn_model
    if setting is not None:
        w_l, w_d, w_n, w_h = setting.weights
        doc["weights"] = {"length": w_l, "aoi": w_d, "waypoints": w_n, "heading": w_h}
        if setting.approach_azimuth_deg is not None:
            for feature in doc["mission"]["features"]:
                if feature["properties"].get("role") == "end":
                    feature["properties"]["approach_azimuth_deg"] = setting.approach_azimuth_deg
    if include_graph:
        doc.setdefault("options", {})["include"] = ["graph"]
    return doc


def _w(setting: Setting) -> str:
    return "/".join(f"{w:g}" for w in setting.weights)


def _results_table(setting: Setting, results: dict[str, PlanResult]) -> list[str]:
    """The ranked routes of one setting, fillet mode then point mode."""
    w_l, w_d, w_n, w_h = setting.weights
    head = f"W_L={w_l:g}, W_D={w_d:g}, W_N={w_n:g}, W_H={w_h:g}"
    if setting.approach_azimuth_deg is not None:
        head += f", approach azimuth {setting.approach_azimuth_deg:g} deg"
    lines = [
        f"### Figure {setting.figure}: {head}",
        "",
        f"![Figure {setting.figure}](paper-fig{setting.figure}.svg)",
        "",
        f"The paper: {setting.paper_says}.",
        "",
        "| turns | rank | cost | length (km) | flown track (km) | waypoints | "
        "arrival azimuth (deg) | AOIs visited |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for mode, result in results.items():
        for r in result.routes:
            aois = ", ".join(r.aois_visited) if r.aois_visited else "none"
            flyable = "" if mode == "fillet" or not r.margin_entries else " (arcs cut a zone)"
            lines.append(
                f"| {mode}{flyable} | {r.rank} | {r.cost:.4f} | {r.length_m / 1000:.1f} | "
                f"{r.track_length_m / 1000:.1f} | {r.waypoint_count} | "
                f"{r.approach_azimuth_deg:.1f} | {len(r.aois_visited)}: {aois} |"
            )
        if len(result.routes) < result.mission.options.routes:
            lines.append(
                f"| {mode} | | only {len(result.routes)} of {result.mission.options.routes} "
                "routes exist under the constraints | | | | | |"
            )
    return [*lines, ""]


def render_docs(out_dir: pathlib.Path) -> list[pathlib.Path]:
    """Plan the paper scenario with each setting and write the figures and the table.

    Returns the paths written. Takes a few seconds per plan.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[pathlib.Path] = []

    scenario = parse_request(_request(None, include_graph=True))
    graph = build_graph(scenario)
    fig2 = out_dir / "paper-fig2.svg"
    fig2.write_bytes(
        render_scenario_svg(
            scenario,
            graph,
            title="Paper scenario (fig. 2): 8 no-go zones, 20 AOIs, graph and range ellipse",
        )
    )
    written.append(fig2)

    md = [
        "# The paper's scenario, planned",
        "",
        "Generated by `make docs` (`python -m service.devtools.docs_render docs`) from",
        "`examples/paper_scenario.json`: the 3 x 3 degree scenario of section VII of the paper",
        f"(8 no-go zones, 20 AOIs, turn limit {scenario.vehicle.max_turn_deg:g} deg, "
        f"turn radius {scenario.vehicle.turn_radius_m / 1000:g} km, "
        f"max range {scenario.vehicle.max_range_m / 1000:g} km), with the exact "
        "turn-constrained k-best search and the default options: `options.max_share` "
        f"{Options().max_share:g}",
        f"(each alternative flies at most {Options().max_share:.0%} of its length within "
        f"{CORRIDOR_FRACTION:.0%} of the start-end distance, at least {MIN_CORRIDOR_M:g} m,",
        "of a better one; the paper's figures show three visibly different routes; with",
        "`max_share: 1`, the exact k-best, the alternatives of figures 3 and 4 differ from the",
        "best route only by a corner). Costs are eq. 4 normalised by the weight",
        "sum, so they compare within a setting, not across settings. Waypoints count",
        "intermediate turn points (start and end excluded).",
        "",
        "![Figure 2](paper-fig2.svg)",
        "",
        f"Figure 2: {graph.n_nodes} nodes, {graph.n_edges} forward legs after the no-go test; "
        "removed: " + ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in graph.removed.items()),
        "",
    ]
    tables: list[str] = []
    for setting in SETTINGS:
        results = {
            mode: plan(parse_request(_request(setting, turn_model=mode)))
            for mode in ("fillet", "point")
        }
        result = results["fillet"]
        tables.extend(
            line.replace("](paper-fig", "](docs/paper-fig")
            for line in _results_table(setting, results)
        )
        path = out_dir / f"paper-fig{setting.figure}.svg"
        w_l, w_d, w_n, w_h = setting.weights
        body = render_svg(
            result,
            title=f"Paper fig. {setting.figure}: three best routes, "
            f"W_L={w_l:g} W_D={w_d:g} W_N={w_n:g} W_H={w_h:g}",
        )
        path.write_bytes(body)
        written.append(path)
        md.extend(_results_table(setting, results))
    out = out_dir / "paper-results.md"
    out.write_text("\n".join(md))
    written.append(out)
    out = out_dir / "turn-models.md"
    out.write_text("\n".join(turn_models_table()))
    written.append(out)
    readme = out_dir.resolve().parent / "README.md"
    if readme.exists() and update_readme(readme, tables):
        written.append(readme)
    return written


#: The example missions of ``turn-models.md``: (label, file, weights or None, approach azimuth).
EXAMPLES: tuple[tuple[str, str, tuple[float, float, float, float] | None, float | None], ...] = (
    ("paper, W=0/1/0/0", "paper_scenario.json", (0.0, 1.0, 0.0, 0.0), None),
    ("paper, W=0/1/0/10, approach 120 deg", "paper_scenario.json", (0.0, 1.0, 0.0, 10.0), 120.0),
    ("paper, W=1/1/20/0", "paper_scenario.json", (1.0, 1.0, 20.0, 0.0), None),
    ("dense (2,000 nodes)", "dense_scenario.json", None, None),
    ("drone hop (R = 5 m, 3 km)", "drone_scenario.json", None, None),
)


def _example(name: str, weights: Any, approach: float | None, turn_model: str) -> dict[str, Any]:
    doc: dict[str, Any] = copy.deepcopy(json.loads((ROOT / "examples" / name).read_text()))
    if weights is not None:
        doc["weights"] = dict(zip(("length", "aoi", "waypoints", "heading"), weights, strict=True))
    if approach is not None:
        for feature in doc["mission"]["features"]:
            if feature["properties"].get("role") == "end":
                feature["properties"]["approach_azimuth_deg"] = approach
    doc.setdefault("options", {})["turn_model"] = turn_model
    return doc


def turn_models_table() -> list[str]:
    """``turn-models.md``: the best route of each example in both turn models."""
    lines = [
        "# Fillet mode beside point mode",
        "",
        "Generated by `make docs`. The best route of each example mission planned with",
        '`options.turn_model` `"fillet"` (the default: every intermediate waypoint flown as an',
        "arc of `vehicle.turn_radius_m`, the search keeping the arcs on their legs and out of the",
        'expanded zones) and `"point"` (the paper\'s polylines). Length and cost are on the legs',
        "between waypoints (eq. 4 and the range check use them in both modes); the flown track",
        "trims each leg by the tangents and adds the arcs; clearance is measured on the flown",
        "track to the original zones (a lower bound); the arc entry is the deepest point of a",
        "flown arc inside an expanded zone (drift margin included).",
        "",
        "| mission | turns | cost | legs (km) | flown track (km) | flight time (s) | "
        "clearance (m) | arc entry (m) |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for label, name, weights, approach in EXAMPLES:
        for mode in ("fillet", "point"):
            result = plan(parse_request(_example(name, weights, approach, mode)))
            r = result.routes[0]
            entry = max((e.depth_m for e in r.margin_entries), default=0.0)
            clearance = "-" if r.min_clearance_m is None else f"{r.min_clearance_m:.1f}"
            lines.append(
                f"| {label} | {mode} | {r.cost:.4f} | {r.length_m / 1000:.3f} | "
                f"{r.track_length_m / 1000:.3f} | {r.flight_time_s:.0f} | {clearance} | "
                f"{entry:.1f} |"
            )
    return [*lines, ""]


README_START = "<!-- paper-results:start (make docs writes this block) -->"
README_END = "<!-- paper-results:end -->"


def update_readme(readme: pathlib.Path, tables: list[str]) -> bool:
    """Replace the README block between the paper-results markers; False if it has none."""
    text = readme.read_text()
    start, end = text.find(README_START), text.find(README_END)
    if start < 0 or end < start:
        return False
    block = "\n".join([README_START, "", *tables, README_END])
    readme.write_text(text[:start] + block + text[end + len(README_END) :])
    return True


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m service.devtools.docs_render OUT_DIR``."""
    parser = argparse.ArgumentParser(
        prog="python -m service.devtools.docs_render", description=__doc__
    )
    parser.add_argument("out_dir", nargs="?", default="docs", type=pathlib.Path)
    args = parser.parse_args(argv)
    for path in render_docs(args.out_dir):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
