"""The path file (``path.json``): one schema, its writer and its reader.

``scripts/plan.py`` writes it (:func:`path_file`), ``scripts/replay.py`` and
``scripts/render.py`` read it (:func:`load_path_file`). Both sides go through
:data:`FIELDS`, so the writer cannot produce a file the reader refuses: the
payload is checked by the reader's own parser before it is returned.

Schema (version 1; a file without ``version`` is version 1, written before the
field existed)::

    {"version": 1,
     "waypoints": [[x, y, z], ...],   # (N, 3) m, start first; [] when success is false
     "planner": "astar",              # name of the planner (free text)
     "success": true,                 # false: the planner found no path
     "cost": 3.2,                     # path length (m), null when no path
     "time_s": 0.004,                 # planning wall time (s)
     "expanded": 120,                 # nodes expanded / samples drawn
     "settings": {...},               # the planner's settings (free object)
     "scene_sha256": "...",           # Scene.digest() of the scene it was planned on
     "robot": "uav",                  # "uav" or "arm3"; absent = uav (files from before arm scenes)
     "ee_path": null}                 # arm only: (M, 3) end-effector polyline (m)

For ``"robot": "arm3"`` the waypoints are joint angles (rad, base yaw, shoulder,
elbow) and ``ee_path`` the end-effector curve they draw. A path is refused on a
scene of the other robot.

Only ``waypoints`` is required. Unknown fields are refused (a misspelt field
would otherwise be silently ignored). Every error is a :class:`PathFileError`
whose message starts with the file and the field: ``p.json: waypoints: ...``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planners.base import PlanResult
from sim.core.scene import Scene
from sim.io.limits import read_json_file

SCHEMA_VERSION = 1
ROBOTS = ("uav", "arm3")

#: Bytes in a path file (read whole before parsing): ~300k waypoints.
MAX_PATH_FILE_BYTES = 16 * 2**20


class PathFileError(ValueError):
    """A path file (or a path) that does not follow the schema; the message names the field."""


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def as_waypoints(value: Any, where: str = "waypoints", *, allow_empty: bool = False) -> np.ndarray:
    """``value`` as a finite ``(N, 3)`` float64 array of waypoints (m).

    Raises:
        PathFileError: ``"<where>: ..."`` for anything else.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise PathFileError(f"{where}: expected an (N, 3) array of waypoints in metres") from None
    if allow_empty and arr.size == 0:
        return np.empty((0, 3))
    if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) == 0:
        raise PathFileError(
            f"{where}: expected an (N, 3) array of waypoints, got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise PathFileError(f"{where}: waypoints must be finite numbers")
    return arr


def _optional_number(value: Any, where: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise PathFileError(f"{where}: expected a finite number or null, got {_short(value)}")
    return float(value)


def _optional_int(value: Any, where: str) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise PathFileError(f"{where}: expected a count >= 0 or null, got {_short(value)}")
    return value


def _string(value: Any, where: str) -> str:
    if not isinstance(value, str):
        raise PathFileError(f"{where}: expected a string, got {_short(value)}")
    return value


def _optional_string(value: Any, where: str) -> str | None:
    return None if value is None else _string(value, where)


def _bool(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise PathFileError(f"{where}: expected true or false, got {_short(value)}")
    return value


def _object(value: Any, where: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise PathFileError(f"{where}: expected an object, got {_short(value)}")
    return value


def _version(value: Any, where: str) -> int:
    if value != SCHEMA_VERSION or isinstance(value, bool):
        raise PathFileError(
            f"{where}: unsupported path file version {_short(value)} (expected {SCHEMA_VERSION})"
        )
    return SCHEMA_VERSION


def _robot(value: Any, where: str) -> str:
    if value not in ROBOTS:
        raise PathFileError(f"{where}: expected one of {list(ROBOTS)}, got {_short(value)}")
    return value


def _optional_path(value: Any, where: str) -> np.ndarray | None:
    return None if value is None else as_waypoints(value, where)


@dataclass(frozen=True)
class Field:
    """One field of the schema: its parser and its value when the file leaves it out."""

    name: str
    parse: Callable[[Any, str], Any]
    default: Any
    doc: str


#: The schema, in the order the writer writes it. ``waypoints`` is parsed after
#: ``success`` (an unsuccessful plan has no waypoints), see :func:`path_from_dict`.
FIELDS: tuple[Field, ...] = (
    Field("version", _version, SCHEMA_VERSION, "schema version"),
    Field("waypoints", as_waypoints, None, "(N, 3) waypoints (m), start first"),
    Field("planner", _string, "", "planner name"),
    Field("success", _bool, True, "false when the planner found no path"),
    Field("cost", _optional_number, None, "path length (m)"),
    Field("time_s", _optional_number, None, "planning wall time (s)"),
    Field("expanded", _optional_int, None, "nodes expanded / samples drawn"),
    Field("settings", _object, {}, "the planner's settings"),
    Field("scene_sha256", _optional_string, None, "Scene.digest() of the scene planned on"),
    Field("robot", _robot, "uav", "uav or arm3"),
    Field("ee_path", _optional_path, None, "arm: (M, 3) end-effector polyline (m)"),
)


_NAMES = tuple(f.name for f in FIELDS)


@dataclass(frozen=True)
class PathFile:
    """A planned path as stored in ``path.json`` (see the module doc for the schema).

    Attributes:
        waypoints: ``(N, 3)`` waypoints (m), start first (``(0, 3)`` without success).
        planner, success, cost, time_s, expanded, settings, scene_sha256: as the schema.
    """

    waypoints: np.ndarray
    planner: str = ""
    success: bool = True
    cost: float | None = None
    time_s: float | None = None
    expanded: int | None = None
    settings: dict[str, Any] = field(default_factory=dict)
    scene_sha256: str | None = None
    robot: str = "uav"
    ee_path: np.ndarray | None = None

    def to_dict(self) -> dict[str, Any]:
        """The JSON payload, every schema field in :data:`FIELDS` order."""
        values = {"version": SCHEMA_VERSION, **self.__dict__}
        values["waypoints"] = np.asarray(self.waypoints, dtype=np.float64).tolist()
        if self.ee_path is not None:
            values["ee_path"] = np.asarray(self.ee_path, dtype=np.float64).tolist()
        return {name: values[name] for name in _NAMES}


def path_from_dict(raw: Any, where: str = "path file") -> PathFile:
    """Parse a decoded path file through :data:`FIELDS`; raises :class:`PathFileError`.

    ``where`` prefixes every message (the file name when read from disk).
    """
    if not isinstance(raw, dict):
        raise PathFileError(f"{where}: expected a JSON object, got {type(raw).__name__}")
    unknown = sorted(set(raw) - set(_NAMES))
    if unknown:
        raise PathFileError(
            f"{where}: {_short(unknown)[1:-1]}: unknown field(s) (known: {', '.join(_NAMES)})"
        )
    if "waypoints" not in raw:
        raise PathFileError(f"{where}: waypoints: missing (an (N, 3) list of [x, y, z] in metres)")
    values = {}
    for f in FIELDS:
        if f.name != "waypoints":
            values[f.name] = (
                f.parse(raw[f.name], f"{where}: {f.name}") if f.name in raw else f.default
            )
    values["waypoints"] = as_waypoints(
        raw["waypoints"], f"{where}: waypoints", allow_empty=not values["success"]
    )
    del values["version"]
    values["settings"] = dict(values["settings"])  # never the shared default
    return PathFile(**values)


def path_file(scene: Any, result: PlanResult, ee_path: np.ndarray | None = None) -> dict[str, Any]:
    """The ``path.json`` payload of a plan of ``scene`` (the writer's side).

    The payload is parsed back through :func:`path_from_dict` before it is
    returned, so what is written is what :func:`load_path_file` accepts.
    """
    record = PathFile(
        waypoints=np.asarray(result.path, dtype=np.float64).reshape(-1, 3),
        planner=result.planner,
        success=bool(result.success),
        cost=float(result.cost) if np.isfinite(result.cost) else None,
        time_s=float(result.time_s),
        expanded=int(result.expanded),
        settings=dict(result.settings),
        scene_sha256=scene.digest(),
        robot=getattr(scene, "robot", "uav"),
        ee_path=ee_path,
    )
    payload = record.to_dict()
    path_from_dict(payload, "path_file()")
    return payload


def load_path_file(path: str | os.PathLike[str], scene: Scene | None = None) -> PathFile:
    """Read and check a path file that has a path to fly (the reader's side).

    With ``scene``, also checks that the file was planned on that exact scene
    (``scene_sha256``, when present) and that it starts at the scene's start.

    Raises:
        PathFileError: ``"<file>: <field>: <problem>"`` (or ``"<file>: <problem>"``
            when the file itself cannot be read or decoded).
    """
    path = Path(path)
    raw = read_json_file(path, MAX_PATH_FILE_BYTES, "a path file", PathFileError)
    plan = path_from_dict(raw, str(path))
    if not plan.success:
        raise PathFileError(f"{path}: success: false: the planner found no path, no path to fly")
    if scene is not None:
        robot = getattr(scene, "robot", "uav")  # sim.arm.scene.ArmScene says "arm3"
        if plan.robot != robot:
            raise PathFileError(
                f"{path}: robot: a {plan.robot!r} path cannot run on a {robot!r} scene"
            )
        sha = plan.scene_sha256
        if sha is not None and sha != scene.digest():
            raise PathFileError(
                f"{path}: scene_sha256: {sha[:12]}... does not match the scene "
                f"({scene.digest()[:12]}...): this path was planned on another scene"
            )
        start, name = (scene.start_q, "start_q") if robot == "arm3" else (scene.start, "start")
        gap = float(np.linalg.norm(plan.waypoints[0] - np.asarray(start)))
        if gap > 1e-6:
            raise PathFileError(
                f"{path}: waypoints: first waypoint {plan.waypoints[0].tolist()} is not the "
                f"scene's {name} {list(start)}"
            )
    return plan
