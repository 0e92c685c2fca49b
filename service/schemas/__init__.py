"""Pydantic models of the service's documents: the OpenAPI contract.

:mod:`service.schemas.request` holds the request document (``PlanRequest`` and its parts).
The response and problem models live in their own modules.
"""

from .request import (
    FeatureCollection,
    OptionsModel,
    PlanRequest,
    VehicleModel,
    WeightsModel,
    paper_example,
)

__all__ = [
    "FeatureCollection",
    "OptionsModel",
    "PlanRequest",
    "VehicleModel",
    "WeightsModel",
    "paper_example",
]
