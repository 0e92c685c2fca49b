"""Route colours shared by the SVG and KML outputs (ranks 1-3 as in the paper's figures)."""

from __future__ import annotations

__all__ = ["ROUTE_COLOURS", "route_colour"]

#: Rank 1 red, 2 blue, 3 black (the paper's figures 3-5), then distinguishable extras.
ROUTE_COLOURS: tuple[str, ...] = (
    "#d62728",
    "#1f4fd6",
    "#111111",
    "#ff8c00",
    "#8e24aa",
    "#00897b",
    "#8d6e63",
    "#c2185b",
    "#7cb342",
    "#546e7a",
)


def route_colour(rank: int) -> str:
    """``#rrggbb`` colour of the route of this rank (1 = best); cycles after 10."""
    return ROUTE_COLOURS[(rank - 1) % len(ROUTE_COLOURS)]
