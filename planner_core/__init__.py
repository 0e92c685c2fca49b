"""uav-mission-planner core: a pure planning library (no web framework).

Data flows mission model -> geodesy -> zones -> nodes -> edges -> cost -> search -> routes.
"""

from .errors import (
    ComputeBudgetExceededError,
    Deadline,
    FieldError,
    InfeasibleMissionError,
    MissionValidationError,
    PlannerError,
)
from .graph import Graph, NodeKind, build_graph
from .mission import (
    AreaOfInterest,
    ManualWaypoint,
    Mission,
    NoGoZone,
    Options,
    Vehicle,
    Weights,
)

__all__ = [
    "AreaOfInterest",
    "ComputeBudgetExceededError",
    "Deadline",
    "FieldError",
    "Graph",
    "InfeasibleMissionError",
    "ManualWaypoint",
    "Mission",
    "MissionValidationError",
    "NoGoZone",
    "NodeKind",
    "Options",
    "PlannerError",
    "Vehicle",
    "Weights",
    "build_graph",
]
