"""Overlays of off-screen frames: the planned path, the flown trail, start and goal.

Overlays are user geoms appended to an ``MjvScene`` after ``mjv_updateScene``
(never baked into the model): the planned path as connectors with waypoint
markers, the flown trail, start and goal spheres and the workspace's edges with a
floor grid. Positions are metres in the world frame.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim.render.gl import RenderError
from sim.uav.control import simplify_polyline

RGBA = tuple[float, float, float, float]


@dataclass(frozen=True)
class OverlayStyle:
    """Colours (RGBA in [0, 1]) and sizes of the drawn path, trail and markers.

    Radii are metres. In ``fast`` quality the path and trail are GL lines whose
    width is in pixels (``*_line_px``): a capsule costs ~1000 triangles, which on
    software GL made a 200-segment trail cost 30 ms a frame.

    ``path_tolerance``, ``trail_tolerance`` (m): the path and trail lines may leave
    out points that lie within this of the drawn line (each line geom costs GL
    time, ~6 us on llvmpipe); 0 keeps every point but the collinear ones of the
    path. The waypoint markers are drawn at every point either way. Where the
    trail follows the path the two lines fight for the same pixels; a chord cuts
    inside a curve by up to its tolerance, so the line simplified more sinks
    behind the other.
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
    path_tolerance: float = 0.0
    trail_tolerance: float = 0.0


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
_LINE, _CAPSULE = int(mujoco.mjtGeom.mjGEOM_LINE), int(mujoco.mjtGeom.mjGEOM_CAPSULE)
_CENTRED = (_CAPSULE, int(mujoco.mjtGeom.mjGEOM_CYLINDER))  # connectors placed at their middle


@dataclass(frozen=True)
class GeomBatch:
    """``K`` overlay geoms, their fields as arrays, ready to copy into an ``MjvScene``.

    Built with numpy in one go (the per-geom ``mjv_initGeom``/``mjv_connector``
    calls with their argument conversions cost ~9 us a geom in Python, ~2.5 ms for
    an arm frame's ~280 geoms), so a batch that does not change -- the planned
    path, the markers -- is built once per film and only copied per frame.

    Attributes: ``types`` ``(K,)`` mjtGeom; ``size``, ``pos`` ``(K, 3)`` (m, or
    pixels for a line's width; ``size`` as the scene holds it, x/y/z scaling); ``mat`` ``(K, 9)`` row-major rotations;
    ``rgba`` ``(K, 4)`` float32.
    """

    types: np.ndarray
    size: np.ndarray
    pos: np.ndarray
    mat: np.ndarray
    rgba: np.ndarray

    def __len__(self) -> int:
        return len(self.types)

    @staticmethod
    def concat(batches: Sequence[GeomBatch]) -> GeomBatch:
        if not batches:
            return _EMPTY
        return GeomBatch(
            *(np.concatenate(f) for f in zip(*(b.fields() for b in batches), strict=True))
        )

    def fields(self) -> tuple[np.ndarray, ...]:
        return self.types, self.size, self.pos, self.mat, self.rgba

    def write(self, scene: mujoco.MjvScene) -> None:
        """Append the geoms to ``scene`` (after ``mjv_updateScene``) as decor."""
        start, k = scene.ngeom, len(self)
        if start + k > scene.maxgeom:
            raise RenderError(f"too many overlay geoms for the scene (maxgeom {scene.maxgeom})")
        decor = mujoco.mjtCatBit.mjCAT_DECOR
        # mjv_initGeom reads a capsule's or cylinder's size as (radius, half-length)
        # and writes (r, r, half-length): hand it that convention
        size = self.size.copy()
        centred = np.isin(self.types, _CENTRED)
        size[centred, 1] = self.size[centred, 2]
        rows = zip(scene.geoms[start : start + k], self.types.tolist(), size, self.pos,
                   self.mat, self.rgba, strict=True)  # fmt: skip
        for geom, gtype, size, pos, mat, rgba in rows:
            mujoco.mjv_initGeom(geom, gtype, size, pos, mat, rgba)
            geom.category = decor
        scene.ngeom = start + k


_EMPTY = GeomBatch(np.zeros(0, np.int32), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 9)),
                   np.zeros((0, 4), np.float32))  # fmt: skip


def _rgba(rgba, k: int) -> np.ndarray:
    return np.ascontiguousarray(np.broadcast_to(np.asarray(rgba, np.float32), (k, 4)))


def markers(gtype: int, half: float, points: np.ndarray, rgba) -> GeomBatch:
    """One ``gtype`` geom of half-size ``half`` (m) at each of ``points`` ``(K, 3)``."""
    pos = np.array(points, dtype=np.float64).reshape(-1, 3)
    k = len(pos)
    return GeomBatch(np.full(k, int(gtype), np.int32), np.full((k, 3), float(half)), pos,
                     np.tile(_EYE, (k, 1)), _rgba(rgba, k))  # fmt: skip


def z_to(u: np.ndarray) -> np.ndarray:
    """``(K, 9)`` row-major minimal rotations that take +z onto the unit vectors ``u`` ``(K, 3)``.

    The rotation ``mjv_connector`` gives (``mju_quatZ2Vec``): about ``z x u`` by the
    angle between them, and 180 degrees about x for ``u = -z``.
    """
    x, y, z = u[:, 0], u[:, 1], u[:, 2]
    flip = z < -1.0 + 1e-12
    k = 1.0 / np.where(flip, 1.0, 1.0 + z)  # Rodrigues: R = I + [v]x + [v]x^2 / (1 + c)
    mat = np.empty((len(u), 9))
    mat[:, 0], mat[:, 1], mat[:, 2] = 1.0 - k * x * x, -k * x * y, x
    mat[:, 3], mat[:, 4], mat[:, 5] = -k * x * y, 1.0 - k * y * y, y
    mat[:, 6], mat[:, 7], mat[:, 8] = -x, -y, z
    mat[flip] = (1.0, 0, 0, 0, -1.0, 0, 0, 0, -1.0)
    return mat


def connectors(points: np.ndarray, width: float, rgba, gtype: int) -> GeomBatch:
    """Connectors along ``points`` ``(N, 3)`` (m), as ``mjv_connector`` makes them;
    ``width`` is a radius (m) or, for lines, pixels. Zero-length steps are skipped."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    a, d = p[:-1], np.diff(p, axis=0)
    length = np.linalg.norm(d, axis=1)
    keep = length >= 1e-9
    a, d, length = a[keep], d[keep], length[keep]
    k = len(a)
    size = np.empty((k, 3))
    size[:, :2] = width
    if int(gtype) in _CENTRED:
        pos, size[:, 2] = a + d / 2, length / 2
    else:  # lines and arrows start at ``from``
        pos, size[:, 2] = a, length
    mat = z_to(d / length[:, None]) if k else np.zeros((0, 9))
    return GeomBatch(np.full(k, int(gtype), np.int32), size, pos, mat, _rgba(rgba, k))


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


def simplify_within(points: np.ndarray, tol: float) -> np.ndarray:
    """Ramer-Douglas-Peucker: the points ``(K, 3)`` of ``points`` ``(N, 3)`` (m) to draw
    so that every left-out point lies within ``tol`` (m) of the drawn polyline; the
    first and last are kept, and ``tol <= 0`` keeps all.

    Every span between kept points is split at its farthest point at once, one
    numpy pass per level (RDP's splits are independent, so the result is the
    recursive one): ~10 passes for a trail, not one per kept point.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = len(p)
    if tol <= 0 or n < 3:
        return p
    keep = np.zeros(n, dtype=bool)
    keep[[0, -1]] = True
    every = np.arange(n)
    while True:
        kept = np.flatnonzero(keep)
        span = np.minimum(np.searchsorted(kept, every, side="right") - 1, len(kept) - 2)
        a = p[kept[span]]
        ab, rel = p[kept[span + 1]] - a, p - a
        # distance to the segment (not its line): a curve may fold back past an end
        t = np.clip((rel * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-18), 0.0, 1.0)
        dist = np.linalg.norm(rel - t[:, None] * ab, axis=1)
        dist[keep] = 0.0
        farthest = np.maximum.reduceat(dist, kept[:-1])[span]
        split = np.flatnonzero((dist > tol) & (dist == farthest))
        if len(split) == 0:
            return p[keep]
        _, first = np.unique(span[split], return_index=True)  # one split a span (ties)
        keep[split[first]] = True


def _frozen(batch: GeomBatch) -> GeomBatch:
    for array in batch.fields():
        array.flags.writeable = False  # shared by every frame that draws it
    return batch


@functools.lru_cache(maxsize=32)
def _fixed_geoms(path: bytes | None, start, goal, workspace, style: OverlayStyle,
                 lines: bool) -> tuple[GeomBatch, GeomBatch]:  # fmt: skip
    """The geoms drawn before the trail (grid, path, markers) and after it (start,
    goal): the same every frame of a film, so built once (keyed by the bytes of the
    ``(N, 3)`` float64 path and the other inputs as tuples)."""
    st = style
    sphere, box = int(mujoco.mjtGeom.mjGEOM_SPHERE), int(mujoco.mjtGeom.mjGEOM_BOX)
    before: list[GeomBatch] = []
    if workspace is not None:
        for poly in _workspace_lines(workspace, st.grid_step):
            before.append(connectors(poly, 1.0, st.grid_rgba, _LINE))
    if path is not None:
        waypoints = np.frombuffer(path, dtype=np.float64).reshape(-1, 3)
        # one connector per straight run: a lattice path's collinear steps look the
        # same and every connector costs GL time (the markers still show each waypoint)
        corners = simplify_within(simplify_polyline(waypoints), st.path_tolerance)
        if lines:
            before.append(connectors(corners, st.path_line_px, st.path_rgba, _LINE))
        else:
            before.append(connectors(corners, st.path_radius, st.path_rgba, _CAPSULE))
        # fast: cubes (12 triangles) instead of spheres (~250) mark the waypoints
        half = st.waypoint_radius * (0.8 if lines else 1.0)
        before.append(markers(box if lines else sphere, half, waypoints[1:-1], st.waypoint_rgba))
    after = [markers(sphere, st.endpoint_radius, np.array(point), rgba)
             for point, rgba in ((start, st.start_rgba), (goal, st.goal_rgba)) if point is not None]  # fmt: skip
    return _frozen(GeomBatch.concat(before)), _frozen(GeomBatch.concat(after))


_CHUNK = 16  #: trail points simplified together (see overlay_geoms)


@functools.lru_cache(maxsize=8)
def _simplified_trail(points: bytes, tol: float) -> np.ndarray:
    out = simplify_within(np.frombuffer(points, dtype=np.float64).reshape(-1, 3), tol)
    out.flags.writeable = False
    return out


def _key(point: Sequence[float] | None) -> tuple[float, ...] | None:
    return None if point is None else tuple(float(v) for v in point)


def overlay_geoms(overlay: Overlay, *, lines: bool = True) -> GeomBatch:
    """``overlay``'s user geoms, in drawing order: grid, path, markers, trail, start, goal.

    ``lines``: draw the path and trail as pixel-wide GL lines (fast) instead of
    capsules (high quality). Only the trail is built anew for each frame.
    """
    st = overlay.style
    path = None
    if overlay.path is not None and len(overlay.path):
        path = np.ascontiguousarray(overlay.path, dtype=np.float64).reshape(-1, 3).tobytes()
    before, after = _fixed_geoms(path, _key(overlay.start), _key(overlay.goal),
                                 _key(overlay.workspace), st, lines)  # fmt: skip
    if overlay.trail is None or len(overlay.trail) < 2:
        return GeomBatch.concat([before, after])
    trail = np.asarray(overlay.trail, dtype=np.float64)
    if len(trail) > st.max_trail_segments + 1:
        keep = np.linspace(0, len(trail) - 1, st.max_trail_segments + 1).round().astype(int)
        trail = trail[keep]
    if st.trail_tolerance > 0 and len(trail) > _CHUNK:
        # a film's trail grows a point a frame: simplify it in whole chunks, cached,
        # and draw the newest points (fewer than a chunk) as they are
        m = len(trail) - (len(trail) - 1) % _CHUNK
        head = _simplified_trail(trail[:m].tobytes(), st.trail_tolerance)
        trail = np.concatenate([head, trail[m:]])
    else:
        trail = simplify_within(trail, st.trail_tolerance)
    if lines:
        drawn = connectors(trail, st.trail_line_px, st.trail_rgba, _LINE)
    else:
        drawn = connectors(trail, st.trail_radius, st.trail_rgba, _CAPSULE)
    return GeomBatch.concat([before, drawn, after])


def add_overlay(scene: mujoco.MjvScene, overlay: Overlay, *, lines: bool = True) -> None:
    """Append ``overlay``'s user geoms to ``scene`` (after ``mjv_updateScene``); see
    :func:`overlay_geoms`."""
    overlay_geoms(overlay, lines=lines).write(scene)
