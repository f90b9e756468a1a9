"""A range scan drawn into a frame: one line per ray, from the sensor to its return.

:func:`ray_geoms` turns a :class:`sim.sensing.rays.Scan` (origin, world-frame unit
directions, distances, hit flags) into a :class:`sim.render.overlays.GeomBatch` of
``mjGEOM_LINE`` connectors: rays that returned end at their hit point, drawn in
``hit_rgba``; rays with no return within range are drawn to ``max_range`` in the
fainter ``miss_rgba``, and small spheres mark the hit points. Write the batch into a
scene after :meth:`sim.render.frames.FrameRenderer.update` and before ``render``.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from sim.render.overlays import GeomBatch, connectors, markers

_LINE = int(mujoco.mjtGeom.mjGEOM_LINE)
_SPHERE = int(mujoco.mjtGeom.mjGEOM_SPHERE)


def ray_geoms(scan: Any, max_range: float, *, width: float = 1.5,
              hit_rgba=(1.0, 0.25, 0.15, 0.9), miss_rgba=(0.55, 0.8, 1.0, 0.25),
              dot: float = 0.03) -> GeomBatch:  # fmt: skip
    """Lines from ``scan.origin`` along each ray to its return (or ``max_range``)."""
    origin = np.asarray(scan.origin, dtype=np.float64)
    dirs = np.asarray(scan.directions, dtype=np.float64)
    hit = np.asarray(scan.hit, dtype=bool)
    length = np.where(hit, np.asarray(scan.distances, dtype=np.float64), float(max_range))
    ends = origin + dirs * length[:, None]
    batches = []
    for mask, rgba in ((hit, hit_rgba), (~hit, miss_rgba)):
        for end in ends[mask]:
            batches.append(connectors(np.stack([origin, end]), width, rgba, _LINE))
    if hit.any():
        batches.append(markers(_SPHERE, dot, ends[hit], hit_rgba))
    return GeomBatch.concat(batches)
