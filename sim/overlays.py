"""Overlays of off-screen frames: the planned path, the flown trail, start and goal.

Overlays are user geoms appended to an ``MjvScene`` after ``mjv_updateScene``
(never baked into the model): the planned path as connectors with waypoint
markers, the flown trail, start and goal spheres and the workspace's edges with a
floor grid. Positions are metres in the world frame.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim.control import simplify_polyline
from sim.gl import RenderError

RGBA = tuple[float, float, float, float]


@dataclass(frozen=True)
class OverlayStyle:
    """Colours (RGBA in [0, 1]) and sizes of the drawn path, trail and markers.

    Radii are metres. In ``fast`` quality the path and trail are GL lines whose
    width is in pixels (``*_line_px``): a capsule costs ~1000 triangles, which on
    software GL made a 200-segment trail cost 30 ms a frame.
    """

    path_rgba: RGBA = (1.0, 0.82, 0.0, 1.0)
    path_radius: float = 0.012
    path_line_px: float = 4.0
    waypoint_rgba: RGBA = (0.95, 0.45, 0.0, 1.0)
    waypoint_radius: float = 0.03
    trail_rgba: RGBA = (0.0, 0.75, 0.95, 1.0)
    trail_radius: float = 0.008
    trail_line_px: float = 3.0
    start_rgba: RGBA = (0.15, 0.35, 1.0, 1.0)
    goal_rgba: RGBA = (0.1, 0.85, 0.2, 1.0)
    endpoint_radius: float = 0.08
    grid_rgba: RGBA = (0.45, 0.47, 0.52, 1.0)
    grid_step: float = 0.5
    max_trail_segments: int = 120


@dataclass
class Overlay:
    """What to draw on top of the model: any field may be empty.

    Attributes:
        path: ``(N, 3)`` planned waypoints (m).
        trail: ``(M, 3)`` flown positions so far (m).
        start, goal: marker positions (m).
        workspace: sides (m) of the box ``[0, w]``: its edges and a floor grid.
        style: colours and sizes.
    """

    path: np.ndarray | None = None
    trail: np.ndarray | None = None
    start: Sequence[float] | None = None
    goal: Sequence[float] | None = None
    workspace: Sequence[float] | None = None
    style: OverlayStyle = field(default_factory=OverlayStyle)


_EYE = np.eye(3).reshape(9)
_ZERO3 = np.zeros(3)


def _add_geom(scene: mujoco.MjvScene, gtype: int, size, pos, rgba) -> mujoco.MjvGeom:
    if scene.ngeom >= scene.maxgeom:
        raise RenderError(f"too many overlay geoms for the scene (maxgeom {scene.maxgeom})")
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        geom, gtype, np.asarray(size, float), np.asarray(pos, float), _EYE, np.asarray(rgba, "f4")
    )
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1
    return geom


def _add_polyline(
    scene: mujoco.MjvScene, points: np.ndarray, width: float, rgba, gtype: int
) -> None:
    """Connectors along ``points``; ``width`` is a radius (m) or, for lines, pixels."""
    for a, b in itertools.pairwise(np.asarray(points, dtype=np.float64)):
        if float(np.linalg.norm(b - a)) < 1e-9:
            continue
        geom = _add_geom(scene, gtype, _ZERO3, _ZERO3, rgba)
        mujoco.mjv_connector(geom, gtype, width, a, b)


def _workspace_lines(workspace: Sequence[float], step: float) -> list[np.ndarray]:
    wx, wy, wz = (float(v) for v in workspace)
    lines = []
    z = 0.002  # just above the floor plane
    for x in np.arange(0.0, wx + 1e-9, step):
        lines.append(np.array([[x, 0, z], [x, wy, z]]))
    for y in np.arange(0.0, wy + 1e-9, step):
        lines.append(np.array([[0, y, z], [wx, y, z]]))
    for x, y in ((0, 0), (wx, 0), (0, wy), (wx, wy)):
        lines.append(np.array([[x, y, 0], [x, y, wz]]))
    lines.append(np.array([[0, 0, wz], [wx, 0, wz], [wx, wy, wz], [0, wy, wz], [0, 0, wz]]))
    return lines


def add_overlay(scene: mujoco.MjvScene, overlay: Overlay, *, lines: bool = True) -> None:
    """Append ``overlay``'s user geoms to ``scene`` (after ``mjv_updateScene``).

    ``lines``: draw the path and trail as pixel-wide GL lines (fast) instead of
    capsules (high quality).
    """
    st = overlay.style
    sphere = mujoco.mjtGeom.mjGEOM_SPHERE
    line, capsule = mujoco.mjtGeom.mjGEOM_LINE, mujoco.mjtGeom.mjGEOM_CAPSULE
    if overlay.workspace is not None:
        for poly in _workspace_lines(overlay.workspace, st.grid_step):
            _add_polyline(scene, poly, 1.0, st.grid_rgba, line)
    if overlay.path is not None and len(overlay.path):
        path = np.asarray(overlay.path, dtype=np.float64)
        # one connector per straight run: a lattice path's collinear steps look the
        # same and every connector costs GL time (the markers still show each waypoint)
        corners = simplify_polyline(path)
        if lines:
            _add_polyline(scene, corners, st.path_line_px, st.path_rgba, line)
        else:
            _add_polyline(scene, corners, st.path_radius, st.path_rgba, capsule)
        # fast: cubes (12 triangles) instead of spheres (~250) mark the waypoints
        marker = mujoco.mjtGeom.mjGEOM_BOX if lines else sphere
        half = st.waypoint_radius * (0.8 if lines else 1.0)
        for p in path[1:-1]:
            _add_geom(scene, marker, (half,) * 3, p, st.waypoint_rgba)
    if overlay.trail is not None and len(overlay.trail) > 1:
        trail = np.asarray(overlay.trail, dtype=np.float64)
        if len(trail) > st.max_trail_segments + 1:
            keep = np.linspace(0, len(trail) - 1, st.max_trail_segments + 1).round().astype(int)
            trail = trail[keep]
        if lines:
            _add_polyline(scene, trail, st.trail_line_px, st.trail_rgba, line)
        else:
            _add_polyline(scene, trail, st.trail_radius, st.trail_rgba, capsule)
    for point, rgba in ((overlay.start, st.start_rgba), (overlay.goal, st.goal_rgba)):
        if point is not None:
            _add_geom(scene, sphere, (st.endpoint_radius,) * 3, point, rgba)
