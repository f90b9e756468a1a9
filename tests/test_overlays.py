"""Overlay geoms built in numpy are the geoms MuJoCo's own per-geom calls make.

No GL needed: an ``MjvScene`` is plain memory. The reference is ``mjv_initGeom`` +
``mjv_connector`` one geom at a time (what the overlays did before they were
vectorised); every field the renderer reads is compared.
"""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest

from sim.render.gl import RenderError
from sim.render.overlays import (
    GeomBatch,
    Overlay,
    OverlayStyle,
    _fixed_geoms,
    _workspace_lines,
    add_overlay,
    connectors,
    overlay_geoms,
    simplify_within,
    z_to,
)
from sim.uav.control import simplify_polyline

_MODEL = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/></worldbody></mujoco>")
_FIELDS = ("size", "pos", "mat", "rgba", "emission", "specular", "shininess", "reflectance")
_LINE, _CAPSULE = mujoco.mjtGeom.mjGEOM_LINE, mujoco.mjtGeom.mjGEOM_CAPSULE


def _reference(points: np.ndarray, width: float, rgba, gtype) -> mujoco.MjvScene:
    scene = mujoco.MjvScene(_MODEL, maxgeom=len(points))
    for a, b in itertools.pairwise(np.asarray(points, float)):
        if np.linalg.norm(b - a) < 1e-9:
            continue
        geom = scene.geoms[scene.ngeom]
        z = np.zeros(3)
        mujoco.mjv_initGeom(geom, gtype, z, z, np.eye(3).ravel(), np.asarray(rgba, "f4"))
        mujoco.mjv_connector(geom, gtype, width, a, b)
        geom.category = mujoco.mjtCatBit.mjCAT_DECOR
        scene.ngeom += 1
    return scene


def _worst(a: mujoco.MjvScene, b: mujoco.MjvScene) -> float:
    assert a.ngeom == b.ngeom
    worst = 0.0
    for ga, gb in zip(a.geoms[: a.ngeom], b.geoms[: b.ngeom], strict=True):
        assert (ga.type, ga.category, ga.matid, ga.texid) == (
            gb.type,
            gb.category,
            gb.matid,
            gb.texid,
        )
        for f in _FIELDS:
            diff = np.abs(np.asarray(getattr(ga, f), float) - np.asarray(getattr(gb, f), float))
            worst = max(worst, float(diff.max()))
    return worst


def _points() -> np.ndarray:
    rng = np.random.default_rng(3)
    p = np.cumsum(rng.normal(size=(30, 3)), axis=0)
    p[5] = p[4]  # a zero-length step: skipped
    p[9], p[10], p[11] = p[8] + (0, 0, 1), p[8] + (0, 0, 2), p[8]  # straight up, straight down
    return p


@pytest.mark.parametrize("gtype, width", [(_LINE, 3.0), (_CAPSULE, 0.01)])
def test_connectors_match_mjv_connector(gtype, width):
    ref = _reference(_points(), width, (1, 0.5, 0, 1), gtype)
    scene = mujoco.MjvScene(_MODEL, maxgeom=40)
    connectors(_points(), width, (1, 0.5, 0, 1), gtype).write(scene)
    assert scene.ngeom == len(_points()) - 2  # one step of 29 is zero-length
    assert _worst(ref, scene) < 1e-6


def test_the_comparison_catches_a_wrong_rotation():
    """The sibling: the same comparison fails for the inverse (transposed) rotations."""
    ref = _reference(_points(), 3.0, (1, 1, 1, 1), _LINE)
    good = connectors(_points(), 3.0, (1, 1, 1, 1), _LINE)
    wrong = GeomBatch(good.types, good.size, good.pos,
                      good.mat.reshape(-1, 3, 3).transpose(0, 2, 1).reshape(-1, 9), good.rgba)  # fmt: skip
    scene = mujoco.MjvScene(_MODEL, maxgeom=40)
    wrong.write(scene)
    assert _worst(ref, scene) > 0.1


def test_z_to_takes_z_onto_each_direction_minimally():
    u = np.array([[0, 0, 1.0], [0, 0, -1.0], [1, 0, 0], [0.6, 0, -0.8], [0, 0.6, 0.8]])
    mats = z_to(u).reshape(-1, 3, 3)
    assert np.allclose(mats[:, :, 2], u)  # R e_z = u
    assert np.allclose(mats @ mats.transpose(0, 2, 1), np.eye(3))  # rotations
    assert np.allclose(np.linalg.det(mats), 1.0)
    assert np.allclose(mats[0], np.eye(3)) and np.allclose(mats[1], np.diag([1.0, -1, -1]))


def _add(scene, gtype, size, pos, rgba):
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, gtype, np.asarray(size, float), np.asarray(pos, float),
                        np.eye(3).ravel(), np.asarray(rgba, "f4"))  # fmt: skip
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1
    return geom


def _reference_overlay(scene, ov: Overlay, lines: bool) -> None:
    """The overlays as they were drawn before numpy: one MuJoCo call per geom."""
    st, sphere = ov.style, mujoco.mjtGeom.mjGEOM_SPHERE

    def polyline(points, width, rgba, gtype):
        for a, b in itertools.pairwise(np.asarray(points, float)):
            if np.linalg.norm(b - a) >= 1e-9:
                mujoco.mjv_connector(_add(scene, gtype, np.zeros(3), np.zeros(3), rgba),
                                     gtype, width, a, b)  # fmt: skip

    gtype = _LINE if lines else _CAPSULE
    for poly in _workspace_lines(ov.workspace, st.grid_step):
        polyline(poly, 1.0, st.grid_rgba, _LINE)
    polyline(simplify_polyline(ov.path), st.path_line_px if lines else st.path_radius,
             st.path_rgba, gtype)  # fmt: skip
    marker = mujoco.mjtGeom.mjGEOM_BOX if lines else sphere
    for p in ov.path[1:-1]:
        _add(
            scene, marker, (st.waypoint_radius * (0.8 if lines else 1.0),) * 3, p, st.waypoint_rgba
        )
    keep = np.linspace(0, len(ov.trail) - 1, st.max_trail_segments + 1).round().astype(int)
    polyline(ov.trail[keep], st.trail_line_px if lines else st.trail_radius, st.trail_rgba, gtype)
    for point, rgba in ((ov.start, st.start_rgba), (ov.goal, st.goal_rgba)):
        _add(scene, sphere, (st.endpoint_radius,) * 3, point, rgba)


@pytest.mark.parametrize("lines", [True, False])
def test_a_whole_overlay_matches_the_per_geom_calls(lines):
    """Workspace grid, path corners, waypoint markers, decimated trail, endpoints, in order."""
    path = np.array([[0, 0, 1.0], [1, 0, 1], [2, 0, 1], [2, 1, 1], [2, 1, 2]])  # (1,0,1) collinear
    trail = np.cumsum(np.random.default_rng(0).normal(0, 0.01, (300, 3)), axis=0)
    ov = Overlay(path, trail, (0, 0, 1), (2, 1, 2), (3, 3, 2), OverlayStyle())
    scene, ref = mujoco.MjvScene(_MODEL, maxgeom=400), mujoco.MjvScene(_MODEL, maxgeom=400)
    add_overlay(scene, ov, lines=lines)
    _reference_overlay(ref, ov, lines)
    assert ref.ngeom == 22 + 3 + 3 + OverlayStyle().max_trail_segments + 2
    assert _worst(ref, scene) < 1e-6


def test_too_many_geoms_is_one_clear_error():
    scene = mujoco.MjvScene(_MODEL, maxgeom=10)
    with pytest.raises(RenderError, match="maxgeom 10"):
        connectors(np.cumsum(np.ones((20, 3)), axis=0), 3.0, (1, 1, 1, 1), _LINE).write(scene)
    assert scene.ngeom == 0  # nothing half-written


def _distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance (m) of each of ``points`` to the nearest segment of ``line``."""
    a, ab = line[:-1], np.diff(line, axis=0)
    rel = points[:, None, :] - a[None]
    t = np.clip((rel * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-18), 0, 1)
    return np.linalg.norm(rel - t[..., None] * ab, axis=-1).min(axis=1)


def _rdp_recursive(p: np.ndarray, tol: float) -> np.ndarray:
    """Textbook Ramer-Douglas-Peucker, one span at a time."""
    keep = np.zeros(len(p), bool)
    keep[[0, -1]] = True
    spans = [(0, len(p) - 1)]
    while spans:
        i, j = spans.pop()
        if j - i < 2:
            continue
        ab, rel = p[j] - p[i], p[i + 1 : j] - p[i]
        t = np.clip(rel @ ab / max(float(ab @ ab), 1e-18), 0, 1)
        d = np.linalg.norm(rel - t[:, None] * ab, axis=1)
        k = int(np.argmax(d))
        if d[k] > tol:
            keep[i + 1 + k] = True
            spans += [(i, i + 1 + k), (i + 1 + k, j)]
    return p[keep]


def test_simplify_within_keeps_every_point_within_tolerance_and_is_rdp():
    rng = np.random.default_rng(7)
    for trial in range(60):
        n = int(rng.integers(3, 150))
        p = np.cumsum(rng.normal(size=(n, 3)) * rng.uniform(0.001, 0.05), axis=0)
        if trial % 3 == 0:
            p = np.round(p, 2)  # repeats and ties
        tol = float(rng.uniform(0.0005, 0.02))
        drawn = simplify_within(p, tol)
        assert np.array_equal(drawn[[0, -1]], p[[0, -1]])
        assert _distance_to_polyline(p, drawn).max() <= tol + 1e-12
        assert np.array_equal(drawn, _rdp_recursive(p, tol))
    arc = np.column_stack([np.cos(np.linspace(0, 3, 121)), np.sin(np.linspace(0, 3, 121)),
                           np.zeros(121)])  # fmt: skip
    assert 5 < len(simplify_within(arc, 1e-3)) < 60  # it does simplify a smooth curve
    assert len(simplify_within(arc, 0.0)) == 121  # 0 keeps all


def test_the_tolerance_check_catches_an_over_simplified_line():
    """The sibling: a line through the ends alone misses a curve's middle by far more."""
    arc = np.column_stack([np.cos(np.linspace(0, 3, 121)), np.sin(np.linspace(0, 3, 121)),
                           np.zeros(121)])  # fmt: skip
    assert _distance_to_polyline(arc, arc[[0, -1]]).max() > 0.5


def test_the_fixed_geoms_are_cached_by_content_and_read_only():
    path = np.array([[0, 0, 1.0], [1, 0, 1], [1, 1, 1], [1, 1, 2]])
    st = OverlayStyle()
    first = overlay_geoms(Overlay(path=path, goal=(1, 1, 2), style=st))
    again = overlay_geoms(Overlay(path=path.copy(), goal=(1, 1, 2), style=st))
    assert all(np.array_equal(a, b) for a, b in zip(first.fields(), again.fields(), strict=True))
    moved = path.copy()
    moved[2, 0] += 0.5  # same shape, one waypoint moved: new geoms, not a stale cache
    other = overlay_geoms(Overlay(path=moved, goal=(1, 1, 2), style=st))
    assert not np.allclose(other.pos, first.pos)
    before, _ = _fixed_geoms(path.tobytes(), None, (1.0, 1.0, 2.0), None, st, True)
    with pytest.raises(ValueError):
        before.pos[0] = 9.0  # shared by every frame: must not be written to


def test_a_growing_trail_is_drawn_whole_and_within_tolerance():
    """A film's trail, frame by frame: the drawn line starts at the first point, ends at
    the newest, is connected, and misses no flown point by more than the tolerance."""
    st = OverlayStyle(trail_tolerance=1e-3)
    s = np.linspace(0, 2.5, 100)
    flown = np.column_stack([0.4 * np.cos(s), 0.4 * np.sin(s), 0.3 + 0.05 * np.sin(3 * s)])
    for n in range(2, 101):
        batch = overlay_geoms(Overlay(trail=flown[:n], style=st))
        starts = batch.pos
        ends = starts + batch.mat.reshape(-1, 3, 3)[:, :, 2] * batch.size[:, 2:3]
        assert np.allclose(starts[0], flown[0]) and np.allclose(ends[-1], flown[n - 1])
        assert np.allclose(starts[1:], ends[:-1])  # connected
        line = np.vstack([starts, ends[-1:]])
        assert _distance_to_polyline(flown[:n], line).max() <= 1e-3 + 1e-9
    assert len(batch) < 40  # 99 steps of a smooth curve drawn with far fewer lines
