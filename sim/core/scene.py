"""Scenes: the workspace, its obstacles, the robot's size, start and goal.

A :class:`Scene` is plain data. It is compiled into MuJoCo by :mod:`sim.core.world`,
which answers every geometry question; this module only checks what can be
checked without geometry (types, signs, bounds) and reads/writes JSON.

JSON schema (version 1; lengths in metres, the workspace is the box
``[0, wx] x [0, wy] x [0, wz]``)::

    {
      "version": 1,
      "workspace": [wx, wy, wz],             # > 0
      "delta": 0.1,                          # lattice step, divides every side
      "robot_radius": 0.05,                  # UAV sphere radius, > 0
      "start": [x, y, z],                    # inside the workspace, not in collision
      "goal": [x, y, z],                     # inside the workspace, not in collision
      "obstacles": [
        {"type": "box", "center": [x, y, z], "size": [sx, sy, sz]},        # full edges
        {"type": "cylinder", "center": [x, y, z], "radius": r, "height": h}  # vertical axis
      ],
      "name": "optional label"
    }

Every obstacle must lie inside the workspace. Problems raise one
:class:`SceneError` whose message starts with the offending field, e.g.
``obstacles[1].size: every edge must be > 0, got [0.5, 0.0, 0.5]``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
from dataclasses import dataclass, replace
from typing import Any

from sim.io.atomic import write_json_atomic
from sim.io.limits import (
    MAX_LATTICE_POINTS,
    MAX_OBSTACLES,
    MAX_SCENE_BYTES,
    check_count,
    lattice_points,
    read_json_file,
)

SCHEMA_VERSION = 1
_TOL = 1e-9

Vec3 = tuple[float, float, float]


class SceneError(ValueError):
    """A scene is malformed or impossible; the message names the bad field."""


@dataclass(frozen=True)
class Box:
    """Axis-aligned box. ``center`` (m) and full edge lengths ``size`` (m)."""

    center: Vec3
    size: Vec3

    @property
    def half_extents(self) -> Vec3:
        """Half edge lengths (m), the MuJoCo ``size`` of a box geom."""
        return (self.size[0] / 2, self.size[1] / 2, self.size[2] / 2)

    def to_dict(self) -> dict[str, Any]:
        return {"type": "box", "center": list(self.center), "size": list(self.size)}


@dataclass(frozen=True)
class Cylinder:
    """Vertical cylinder: ``center`` of its axis segment (m), ``radius`` and ``height`` (m)."""

    center: Vec3
    radius: float
    height: float

    @property
    def half_extents(self) -> Vec3:
        """Half extents of its bounding box (m)."""
        return (self.radius, self.radius, self.height / 2)

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": "cylinder",
            "center": list(self.center),
            "radius": self.radius,
            "height": self.height,
        }


Obstacle = Box | Cylinder


@dataclass(frozen=True)
class Scene:
    """A UAV planning problem.

    Attributes:
        workspace: sides ``(wx, wy, wz)`` of the box ``[0, w]`` (m).
        delta: waypoint lattice step (m).
        start: start position (m).
        goal: goal position (m).
        obstacles: boxes and cylinders, in a fixed order.
        robot_radius: radius of the UAV's collision sphere (m).
        name: free-form label.
    """

    workspace: Vec3
    delta: float
    start: Vec3
    goal: Vec3
    obstacles: tuple[Obstacle, ...] = ()
    robot_radius: float = 0.05
    name: str = ""

    def __post_init__(self) -> None:
        validate(self)

    @property
    def boxes(self) -> tuple[Box, ...]:
        return tuple(o for o in self.obstacles if isinstance(o, Box))

    @property
    def cylinders(self) -> tuple[Cylinder, ...]:
        return tuple(o for o in self.obstacles if isinstance(o, Cylinder))

    def with_endpoints(self, start: Vec3, goal: Vec3) -> Scene:
        """The same obstacles with another start and goal."""
        return replace(self, start=read_vec3(start, "start"), goal=read_vec3(goal, "goal"))

    def to_dict(self) -> dict[str, Any]:
        return {
            "version": SCHEMA_VERSION,
            "name": self.name,
            "workspace": list(self.workspace),
            "delta": self.delta,
            "robot_radius": self.robot_radius,
            "start": list(self.start),
            "goal": list(self.goal),
            "obstacles": [o.to_dict() for o in self.obstacles],
        }

    def digest(self) -> str:
        """SHA-256 of the canonical JSON: names this exact scene in path files."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def read_number(value: Any, where: str) -> float:
    """A finite JSON number as a float, or a :class:`SceneError` naming the field ``where``."""
    # an int beyond float range (JSON allows 1e400 written as digits) is not finite either;
    # math.isfinite would raise OverflowError on it
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or abs(value) > sys.float_info.max
    ):
        raise SceneError(f"{where}: expected a finite number, got {short_repr(value)}")
    if not math.isfinite(value):
        raise SceneError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def short_repr(value: Any) -> str:
    """``repr`` cut to 60 characters: a message stays one readable line."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def read_vec3(value: Any, where: str) -> Vec3:
    """Three finite JSON numbers as ``(x, y, z)``, or a :class:`SceneError` naming ``where``."""
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise SceneError(f"{where}: expected 3 numbers [x, y, z], got {short_repr(value)}")
    x, y, z = (read_number(v, where) for v in value)
    return (x, y, z)


def _inside(point: Vec3, workspace: Vec3) -> bool:
    return all(-_TOL <= p <= w + _TOL for p, w in zip(point, workspace, strict=True))


def validate(scene: Scene) -> None:
    """Check types, signs and bounds; raise :class:`SceneError` naming the field.

    Collision of start/goal with obstacles needs geometry and is checked by
    :func:`sim.core.world.check_scene`.
    """
    workspace = read_vec3(scene.workspace, "workspace")
    if min(workspace) <= 0:
        raise SceneError(f"workspace: every side must be > 0, got {list(workspace)}")
    delta = read_number(scene.delta, "delta")
    if delta <= 0:
        raise SceneError(f"delta: must be > 0, got {delta}")
    # bound the lattice before dividing it up: round() of an infinite step count raises,
    # and every later table (occupancy, edges) is allocated at this size
    steps = [side / delta for side in workspace]
    check_count(
        "workspace",
        math.prod(s + 1 for s in steps),  # a float: inf at worst, never an OverflowError
        MAX_LATTICE_POINTS,
        f"a lattice of {lattice_points(tuple(s + 1 for s in steps))} (delta {delta} m)",
        SceneError,
    )
    for side, step in zip(workspace, steps, strict=True):
        if abs(step - round(step)) > 1e-6:
            raise SceneError(f"delta: {delta} m does not divide the workspace side {side} m")
    radius = read_number(scene.robot_radius, "robot_radius")
    if radius <= 0:
        raise SceneError(f"robot_radius: must be > 0, got {radius}")
    for name in ("start", "goal"):
        point = read_vec3(getattr(scene, name), name)
        if not _inside(point, workspace):
            raise SceneError(f"{name}: {list(point)} is outside the workspace {list(workspace)}")
    n = len(scene.obstacles)
    check_count("obstacles", n, MAX_OBSTACLES, f"a list of {n} obstacles", SceneError)
    for i, obstacle in enumerate(scene.obstacles):
        where = f"obstacles[{i}]"
        if not isinstance(obstacle, Box | Cylinder):
            raise SceneError(f"{where}: unknown obstacle {obstacle!r}")
        center = read_vec3(obstacle.center, f"{where}.center")
        if isinstance(obstacle, Box):
            size = read_vec3(obstacle.size, f"{where}.size")
            if min(size) <= 0:
                raise SceneError(f"{where}.size: every edge must be > 0, got {list(size)}")
        else:
            for attr in ("radius", "height"):
                if read_number(getattr(obstacle, attr), f"{where}.{attr}") <= 0:
                    raise SceneError(f"{where}.{attr}: must be > 0, got {getattr(obstacle, attr)}")
        half = obstacle.half_extents
        low = tuple(c - h for c, h in zip(center, half, strict=True))
        high = tuple(c + h for c, h in zip(center, half, strict=True))
        if not (_inside(low, workspace) and _inside(high, workspace)):
            raise SceneError(
                f"{where}: extends outside the workspace {list(workspace)} "
                f"(spans {[round(v, 6) for v in low]} to {[round(v, 6) for v in high]})"
            )


def obstacle_from_dict(raw: Any, where: str) -> Obstacle:
    """A box or cylinder from its JSON object, or a :class:`SceneError` naming ``where``."""
    if not isinstance(raw, dict):
        raise SceneError(f"{where}: expected an object, got {short_repr(raw)}")
    kind = raw.get("type")
    if kind == "box":
        _require(raw, ("type", "center", "size"), where)
        return Box(
            read_vec3(raw["center"], f"{where}.center"), read_vec3(raw["size"], f"{where}.size")
        )
    if kind == "cylinder":
        _require(raw, ("type", "center", "radius", "height"), where)
        return Cylinder(
            read_vec3(raw["center"], f"{where}.center"),
            read_number(raw["radius"], f"{where}.radius"),
            read_number(raw["height"], f"{where}.height"),
        )
    raise SceneError(
        f"{where}.type: unknown obstacle type {short_repr(kind)} (expected 'box' or 'cylinder')"
    )


def _require(raw: dict[str, Any], keys: tuple[str, ...], where: str) -> None:
    missing = [k for k in keys if k not in raw]
    if missing:
        raise SceneError(f"{where}: missing field(s) {missing}")
    unknown = sorted(set(raw) - set(keys))
    if unknown:
        raise SceneError(f"{where}: unknown field(s) {short_repr(unknown)}")


_SCENE_KEYS = (
    "version",
    "robot",
    "name",
    "workspace",
    "delta",
    "robot_radius",
    "start",
    "goal",
    "obstacles",
)


def scene_from_dict(raw: Any) -> Scene:
    """Build and validate a Scene from parsed JSON; raises :class:`SceneError`."""
    if not isinstance(raw, dict):
        raise SceneError(f"scene: expected a JSON object, got {type(raw).__name__}")
    robot = raw.get("robot", "uav")
    if robot != "uav":  # "robot" came with arm scenes; a file without it is a UAV scene
        raise SceneError(
            f"robot: {short_repr(robot)} is not a UAV scene (this reads 'uav'; arm scenes are "
            "read by sim.arm.scene)"
        )
    unknown = sorted(set(raw) - set(_SCENE_KEYS))
    if unknown:
        raise SceneError(f"scene: unknown field(s) {short_repr(unknown)}")
    for key in ("workspace", "delta", "start", "goal"):
        if key not in raw:
            raise SceneError(f"{key}: missing")
    version = raw.get("version", SCHEMA_VERSION)
    if version != SCHEMA_VERSION:
        raise SceneError(f"version: unsupported scene version {short_repr(version)} (expected 1)")
    obstacles = raw.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise SceneError(f"obstacles: expected a list, got {short_repr(obstacles)}")
    n = len(obstacles)
    check_count("obstacles", n, MAX_OBSTACLES, f"a list of {n} obstacles", SceneError)
    name = raw.get("name", "")
    if not isinstance(name, str):
        raise SceneError(f"name: expected a string, got {short_repr(name)}")
    return Scene(
        workspace=read_vec3(raw["workspace"], "workspace"),
        delta=read_number(raw["delta"], "delta"),
        start=read_vec3(raw["start"], "start"),
        goal=read_vec3(raw["goal"], "goal"),
        obstacles=tuple(obstacle_from_dict(o, f"obstacles[{i}]") for i, o in enumerate(obstacles)),
        robot_radius=read_number(raw.get("robot_radius", 0.05), "robot_radius"),
        name=name,
    )


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Read a UAV scene JSON file; any problem raises :class:`SceneError` naming it.

    An arm scene (``"robot": "arm3"``) is refused here; :func:`sim.arm.scene.load_any_scene`
    reads both kinds.
    """
    return scene_from_dict(read_scene_json(path))


def read_scene_json(path: str | os.PathLike[str]) -> Any:
    """The decoded JSON of a scene file (any robot); raises :class:`SceneError` naming the file."""
    return read_json_file(path, MAX_SCENE_BYTES, "a scene file", SceneError)


def save_scene(scene: Scene, path: str | os.PathLike[str]) -> None:
    """Write a scene as JSON, atomically."""
    write_json_atomic(path, scene.to_dict(), sort_keys=False)
