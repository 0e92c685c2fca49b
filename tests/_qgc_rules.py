"""The rules QGroundControl applies when it loads a ``.plan`` file, as a test-side checker.

Written from QGroundControl's source (github.com/mavlink/qgroundcontrol, master of late 2026,
``src/MissionManager`` and ``src/Utilities``), independently of our writer. Each check names
the QGroundControl function it follows:

- ``PlanMasterController::loadFromFile``: ``JsonHelper::validateExternalQGCJsonFile``
  (``groundStation`` a string), ``validateInternalQGCJsonFile`` (``fileType`` == ``"Plan"``
  (``kPlanFileType``), ``version`` a number within ``kPlanFileVersion`` 1..1), then
  ``mission``, ``geoFence``, ``rallyPoints`` objects, each loaded by its controller.
- ``MissionController::_loadJsonMissionFileV2``: ``plannedHomePosition`` (array), ``items``
  (array), ``firmwareType`` (number) required; ``vehicleType``, ``cruiseSpeed``,
  ``hoverSpeed``, ``globalPlanAltitudeMode`` numbers when present; the home position through
  ``JsonHelper::loadGeoCoordinate`` with altitude (3 numbers or nulls); every item an object
  with a string ``type``: ``SimpleItem`` or ``ComplexItem`` (else "Unknown item type"); a
  complex item's ``complexItemType`` one QGroundControl knows (an unknown one is dropped with
  an error message); every ``MAV_CMD_DO_JUMP`` finds its ``doJumpId``. The mission
  ``version`` is 2, the ``_missionFileVersion`` ``MissionController::save`` writes.
  ``firmwareType`` and ``vehicleType`` are cast to MAV_AUTOPILOT / MAV_TYPE
  (``static_cast``): they must be integers of those enums (MAVLink ``minimal.xml``), and
  ``QGCMAVLink::firmwareClass`` / ``QGCMAVLink::vehicleClass`` give the classes compared by
  :func:`firmware_class` and :func:`vehicle_class`.
- ``MissionItem::load`` (through ``SimpleMissionItem::load``): ``type`` == ``SimpleItem``,
  ``frame`` and ``command`` numbers, ``params`` an array of exactly 7, ``autoContinue`` a
  bool, ``doJumpId`` a number when present; params 1-4 numbers or null (``null`` is NaN,
  ``JsonHelper::possibleNaNJsonValue``; QGroundControl writes NaN as null, so 5-7 are
  checked the same way). ``SimpleMissionItem::load``: for a command that specifies an
  altitude, ``AltitudeMode``, ``Altitude`` (numbers) and ``AMSLAltAboveTerrain`` (number or
  null) all three once any of them is present.
- ``FixedWingLandingComplexItem::load`` and ``LandingComplexItem::_load``: ``version`` 1 or
  2; version 2 needs ``valueSetIsDistance`` (bool) and ``altitudesAreRelative`` (bool),
  version 1 ``loiterAltitudeRelative`` and ``landAltitudeRelative``; ``loiterRadius``
  (number), ``loiterClockwise`` (bool), ``landCoordinate`` (array) required,
  ``landingApproachCoordinate`` or the older ``loiterCoordinate`` (array) required; optional
  ``useDoChangeSpeed``, ``stopTakingPhotos``, ``stopVideoPhotos``, ``useLoiterToAlt``
  (bools), ``finalApproachSpeed`` (number); both coordinates with altitude.
- ``GeoFenceController::load``: version 1 (or none) is ignored; else ``version`` == 2,
  ``circles`` and ``polygons`` arrays, optional ``breachReturn``; polygons through
  ``QGCFencePolygon::loadFromJson`` (``version`` 1, ``inclusion`` bool) and
  ``QGCMapPolygon::loadFromJson`` (``polygon``: coordinates without altitude), circles
  through ``QGCFenceCircle::loadFromJson`` (``version`` 1, ``inclusion``) and
  ``QGCMapCircle::loadFromJson`` (``circle`` object with ``center`` and numeric ``radius``).
- ``RallyPointController::load``: version 1 ignored; else ``version`` == 2 and ``points``
  an array of coordinates with altitude.

QGroundControl's ``validateKeyTypes`` rejects ``null`` where it expects a number (only a
key whose expected type is Null accepts both); JSON booleans are not numbers.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "FIRMWARE_CLASS",
    "MAV_CMD_DO_JUMP",
    "check_plan",
    "firmware_class",
    "vehicle_class",
]

MAV_CMD_DO_JUMP = 177
#: Largest MAV_AUTOPILOT (MAV_AUTOPILOT_REFLEX) and MAV_TYPE (MAV_TYPE_SPACECRAFT_ORBITER).
_MAX_AUTOPILOT, _MAX_MAV_TYPE = 20, 44
#: QGCMAVLink::firmwareClass: PX4 (12), ArduPilot (3), everything else generic.
FIRMWARE_CLASS = {12: "px4", 3: "ardupilot"}
#: QGCMAVLink::vehicleClass (multirotor, VTOL and fixed-wing cases).
_VEHICLE_CLASS = {
    **dict.fromkeys((2, 3, 4, 13, 14, 15), "multirotor"),
    **dict.fromkeys((19, 20, 21, 22, 23, 24, 25), "vtol"),
    1: "fixed_wing",
}
#: Commands whose MissionCommandTree entry specifies a coordinate or an altitude (the ones
#: a plan of ours can hold, plus the common navigation ones).
_ALTITUDE_COMMANDS = frozenset({16, 17, 18, 19, 21, 22, 31, 82, 84, 85, 189})
_COMPLEX_TYPES = frozenset(
    {"survey", "fwLandingPattern", "vtolLandingPattern", "StructureScan", "CorridorScan"}
)


def firmware_class(firmware_type: int) -> str:
    """QGCMAVLink::firmwareClass of a ``firmwareType``."""
    return FIRMWARE_CLASS.get(firmware_type, "generic")


def vehicle_class(vehicle_type: int) -> str:
    """QGCMAVLink::vehicleClass of a ``vehicleType`` (``"generic"`` for the others)."""
    return _VEHICLE_CLASS.get(vehicle_type, "generic")


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


_TYPES: dict[str, Any] = {
    "number": _is_number,
    "number-or-null": lambda v: v is None or _is_number(v),
    "string": lambda v: isinstance(v, str),
    "bool": lambda v: isinstance(v, bool),
    "array": lambda v: isinstance(v, list),
    "object": lambda v: isinstance(v, dict),
}


def _keys(
    obj: dict[str, Any],
    where: str,
    required: dict[str, str],
    optional: dict[str, str] | None = None,
) -> list[str]:
    """JsonHelper::validateKeys: required keys present, every listed key of its type."""
    out = [f"{where}: missing {k!r}" for k in required if k not in obj]
    for key, kind in {**required, **(optional or {})}.items():
        if key in obj and not _TYPES[kind](obj[key]):
            out.append(f"{where}.{key}: {obj[key]!r} is not {kind}")
    return out


def _coordinate(value: Any, where: str, *, altitude: bool) -> list[str]:
    """JsonHelper::loadGeoCoordinate: an array of 2 (3 with altitude) numbers or nulls."""
    n = 3 if altitude else 2
    if not isinstance(value, list) or len(value) != n:
        return [f"{where}: not an array of {n} values"]
    return [f"{where}[{i}]: {v!r}" for i, v in enumerate(value) if not _TYPES["number-or-null"](v)]


def _simple_item(item: dict[str, Any], where: str) -> list[str]:
    """MissionItem::load and SimpleMissionItem::load."""
    out = _keys(
        item,
        where,
        {
            "type": "string",
            "frame": "number",
            "command": "number",
            "params": "array",
            "autoContinue": "bool",
        },
        {"doJumpId": "number"},
    )
    params = item.get("params")
    if isinstance(params, list):
        if len(params) != 7:
            out.append(f"{where}.params: {len(params)} values, must be 7")
        out += [
            f"{where}.params[{i}]: {p!r}"
            for i, p in enumerate(params)
            if not _TYPES["number-or-null"](p)
        ]
    altitude_keys = ("AltitudeMode", "Altitude", "AMSLAltAboveTerrain")
    if item.get("command") in _ALTITUDE_COMMANDS and any(k in item for k in altitude_keys):
        out += _keys(
            item,
            where,
            {
                "AltitudeMode": "number",
                "Altitude": "number",
                "AMSLAltAboveTerrain": "number-or-null",
            },
        )
    return out


def _fw_landing(item: dict[str, Any], where: str) -> list[str]:
    """FixedWingLandingComplexItem::load and LandingComplexItem::_load."""
    out = _keys(item, where, {"version": "number"})
    version = item.get("version")
    if version not in (1, 2):
        return [*out, f"{where}.version: {version!r} not supported (1 or 2)"]
    by_version = (
        {"valueSetIsDistance": "bool", "altitudesAreRelative": "bool"}
        if version == 2
        else {"loiterAltitudeRelative": "bool", "landAltitudeRelative": "bool"}
    )
    out += _keys(
        item,
        where,
        {
            "type": "string",
            "complexItemType": "string",
            "loiterRadius": "number",
            "loiterClockwise": "bool",
            "landCoordinate": "array",
            **by_version,
        },
        {
            "loiterCoordinate": "array",
            "landingApproachCoordinate": "array",
            "useDoChangeSpeed": "bool",
            "finalApproachSpeed": "number",
            "stopTakingPhotos": "bool",
            "stopVideoPhotos": "bool",
            "useLoiterToAlt": "bool",
        },
    )
    approach_key = (
        "landingApproachCoordinate" if "landingApproachCoordinate" in item else "loiterCoordinate"
    )
    if approach_key not in item:
        return [*out, f"{where}: missing 'landingApproachCoordinate'"]
    out += _coordinate(item[approach_key], f"{where}.{approach_key}", altitude=True)
    out += _coordinate(item.get("landCoordinate"), f"{where}.landCoordinate", altitude=True)
    return out


def _items(items: list[Any]) -> list[str]:
    """The item loop of MissionController::_loadJsonMissionFileV2 and its DO_JUMP fix-up."""
    out: list[str] = []
    for i, item in enumerate(items):
        where = f"mission.items[{i}]"
        if not isinstance(item, dict):
            out.append(f"{where}: not an object")
            continue
        out += _keys(item, where, {"type": "string"})
        if item.get("type") == "SimpleItem":
            out += _simple_item(item, where)
        elif item.get("type") == "ComplexItem":
            out += _keys(item, where, {"complexItemType": "string"})
            kind = item.get("complexItemType")
            if kind not in _COMPLEX_TYPES:
                out.append(f"{where}: unsupported complex item type {kind!r}")
            elif kind == "fwLandingPattern":
                out += _fw_landing(item, where)
        else:
            out.append(f"{where}: unknown item type {item.get('type')!r}")
    simple = [it for it in items if isinstance(it, dict) and it.get("type") == "SimpleItem"]
    ids = [it["doJumpId"] for it in simple if "doJumpId" in it]
    if len(ids) != len(set(ids)):
        out.append("mission.items: doJumpId values are not unique")
    for it in simple:
        if it.get("command") == MAV_CMD_DO_JUMP and (it.get("params") or [None])[0] not in ids:
            out.append(f"mission.items: DO_JUMP target {it['params'][0]!r} not found")
    return out


def _mission(mission: dict[str, Any]) -> list[str]:
    out = _keys(
        mission,
        "mission",
        {"plannedHomePosition": "array", "items": "array", "firmwareType": "number"},
        {
            "vehicleType": "number",
            "cruiseSpeed": "number",
            "hoverSpeed": "number",
            "globalPlanAltitudeMode": "number",
            "version": "number",
        },
    )
    if mission.get("version") != 2:
        out.append(f"mission.version: {mission.get('version')!r}, QGroundControl writes 2")
    firmware = mission.get("firmwareType")
    if not (isinstance(firmware, int) and 0 <= firmware <= _MAX_AUTOPILOT):
        out.append(f"mission.firmwareType: {firmware!r} is not a MAV_AUTOPILOT")
    vehicle = mission.get("vehicleType")
    if "vehicleType" in mission and not (
        isinstance(vehicle, int) and 0 <= vehicle <= _MAX_MAV_TYPE
    ):
        out.append(f"mission.vehicleType: {vehicle!r} is not a MAV_TYPE")
    out += _coordinate(mission.get("plannedHomePosition"), "plannedHomePosition", altitude=True)
    items = mission.get("items")
    return out + (_items(items) if isinstance(items, list) else [])


def _geofence(fence: dict[str, Any]) -> list[str]:
    if fence.get("version", 1) == 1:
        return []
    out = _keys(
        fence,
        "geoFence",
        {"version": "number", "circles": "array", "polygons": "array"},
        {"breachReturn": "array"},
    )
    if fence.get("version") != 2:
        out.append("geoFence.version: must be 2")
    for i, poly in enumerate(fence.get("polygons") or []):
        where = f"geoFence.polygons[{i}]"
        if not isinstance(poly, dict):
            out.append(f"{where}: not an object")
            continue
        out += _keys(poly, where, {"version": "number", "inclusion": "bool", "polygon": "array"})
        if poly.get("version") != 1:
            out.append(f"{where}.version: must be 1")
        for k, point in enumerate(poly.get("polygon") or []):
            out += _coordinate(point, f"{where}.polygon[{k}]", altitude=False)
    for i, circle in enumerate(fence.get("circles") or []):
        where = f"geoFence.circles[{i}]"
        if not isinstance(circle, dict):
            out.append(f"{where}: not an object")
            continue
        out += _keys(circle, where, {"version": "number", "inclusion": "bool", "circle": "object"})
        if circle.get("version") != 1:
            out.append(f"{where}.version: must be 1")
        body = circle.get("circle")
        if isinstance(body, dict):
            out += _keys(body, f"{where}.circle", {"center": "array", "radius": "number"})
            out += _coordinate(body.get("center"), f"{where}.circle.center", altitude=False)
    return out


def _rally(rally: dict[str, Any]) -> list[str]:
    if rally.get("version") == 1:
        return []
    out = _keys(rally, "rallyPoints", {"version": "number", "points": "array"})
    if rally.get("version") != 2:
        out.append("rallyPoints.version: must be 2")
    for i, point in enumerate(rally.get("points") or []):
        out += _coordinate(point, f"rallyPoints.points[{i}]", altitude=True)
    return out


def check_plan(plan: Any) -> list[str]:
    """Every rule QGroundControl's plan loading would break on, as messages ([] = loads)."""
    if not isinstance(plan, dict):
        return ["the plan is not a JSON object"]
    out = _keys(
        plan, "plan", {"groundStation": "string", "fileType": "string", "version": "number"}
    )
    if plan.get("fileType") != "Plan":
        out.append(f"fileType {plan.get('fileType')!r}, expected 'Plan'")
    if plan.get("version") != 1:
        out.append(f"plan version {plan.get('version')!r}, supported: 1")
    out += _keys(plan, "plan", {"mission": "object", "geoFence": "object", "rallyPoints": "object"})
    if out:
        return out
    return _mission(plan["mission"]) + _geofence(plan["geoFence"]) + _rally(plan["rallyPoints"])
