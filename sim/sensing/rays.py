"""A fan of range rays read from the MuJoCo model itself with ``mujoco.mj_multiRay``.

The sensor is a set of unit directions fixed in the vehicle's yaw frame
(:func:`fan_directions`: ``n_azimuth`` rays in each of the ``elevations`` cones, plus
straight up and straight down). One :meth:`RangeSensor.scan` is one ``mj_multiRay``
call from the vehicle centre: the rays see only geoms in :data:`OBSTACLE_GROUP`
(the obstacles; floors and the vehicle's visual geoms live in other groups), the
vehicle's own body is excluded, and anything beyond ``max_range`` is no return.

Noise (:meth:`RangeSensor.corrupt`): a return's distance gets Gaussian noise of
std ``range_noise`` (m), clipped to ``[0, max_range]``; each ray independently gives
no return with probability ``dropout``. A ray with no return reads ``max_range`` and
``hit = False`` (the convention of :class:`Scan`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numba
import numpy as np

#: geom group the rays see: the obstacle slots of sim.core.obstacles live in group 0
OBSTACLE_GROUP = 0


@dataclass(frozen=True)
class Scan:
    """One reading of the fan.

    Attributes:
        origin: ``(3,)`` world position (m) the rays start from.
        directions: ``(R, 3)`` world-frame unit vectors.
        distances: ``(R,)`` metres to the first obstacle surface; ``max_range`` where
            there is no return.
        hit: ``(R,)`` bool, True where the ray returned.
    """

    origin: np.ndarray
    directions: np.ndarray
    distances: np.ndarray
    hit: np.ndarray


@numba.njit(cache=True)
def ray_returns(raw: np.ndarray, max_range: float, ranges: np.ndarray, hits: np.ndarray) -> None:
    """``mj_multiRay`` distances ``raw`` (R,) (-1 = none) -> ``ranges`` (m; ``max_range`` where
    no return within it: MuJoCo's cutoff only culls by bounding sphere, so a longer
    return can come back) and ``hits`` (bool). Compiled: NumPy's per-call overhead on 50
    floats would cost more than the rays."""
    for i in range(raw.shape[0]):
        d = raw[i]
        ok = 0.0 <= d <= max_range
        hits[i] = ok
        ranges[i] = d if ok else max_range


def fan_directions(
    n_azimuth: int = 16, elevations_deg: tuple[float, ...] = (-30.0, 0.0, 30.0)
) -> np.ndarray:
    """Unit directions ``(n_azimuth * len(elevations) + 2, 3)`` in the yaw frame.

    Row order: elevation cone by cone (as given), azimuth from +x counter-clockwise
    (toward +y) in steps of ``360 / n_azimuth`` deg within a cone; then up (+z) and
    down (-z).
    """
    if n_azimuth < 1:
        raise ValueError(f"n_azimuth: must be >= 1, got {n_azimuth}")
    rows = []
    for elevation in elevations_deg:
        if not -90.0 < elevation < 90.0:
            raise ValueError(f"elevations_deg: each must be in (-90, 90), got {elevation}")
        e = math.radians(elevation)
        for k in range(n_azimuth):
            a = 2.0 * math.pi * k / n_azimuth
            rows.append((math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)))
    rows += [(0.0, 0.0, 1.0), (0.0, 0.0, -1.0)]
    return np.array(rows, dtype=np.float64)


def yaw_rotation(yaw: float) -> np.ndarray:
    """``(3, 3)`` rotation about z by ``yaw`` (rad): yaw frame -> world frame."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class RangeSensor:
    """The ray fan on one model: ``scan`` from a point, then ``corrupt`` with noise.

    Args:
        model: the compiled model (the physics model the vehicle flies in).
        body: name of the vehicle's body, excluded from the rays.
        directions: ``(R, 3)`` unit vectors in the yaw frame (:func:`fan_directions`).
        max_range: metres; returns beyond it count as none.
        range_noise: std (m) of the Gaussian noise on a return.
        dropout: probability that a ray gives no return.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        body: str,
        directions: np.ndarray,
        max_range: float,
        range_noise: float = 0.0,
        dropout: float = 0.0,
    ) -> None:
        if not max_range > 0:
            raise ValueError(f"max_range: must be > 0, got {max_range}")
        if not range_noise >= 0:
            raise ValueError(f"range_noise: must be >= 0, got {range_noise}")
        if not 0 <= dropout <= 1:
            raise ValueError(f"dropout: must be in [0, 1], got {dropout}")
        self.model = model
        self.body = int(model.body(body).id)
        self.directions = np.ascontiguousarray(directions, dtype=np.float64)
        norms = np.linalg.norm(self.directions, axis=1)
        if not np.allclose(norms, 1.0, atol=1e-9):
            raise ValueError("directions: every row must be a unit vector")
        self.max_range = float(max_range)
        self.range_noise = float(range_noise)
        self.dropout = float(dropout)
        self.n_rays = len(self.directions)
        self._fixed = self.directions.copy()
        self._fixed.flags.writeable = False
        self._fixed_flat = self._fixed.reshape(-1)
        self._groups = np.zeros(6, dtype=np.uint8)
        self._groups[OBSTACLE_GROUP] = 1
        self._geomid = np.zeros(self.n_rays, dtype=np.int32)
        self._dist = np.zeros(self.n_rays, dtype=np.float64)
        self._rotation = np.eye(3)  # read_into's yaw rotation, rewritten per scan

    def world_directions(self, yaw: float = 0.0) -> np.ndarray:
        """The fan's ``(R, 3)`` directions in the world frame for a vehicle heading ``yaw``."""
        if yaw == 0.0:
            return self._fixed  # read-only: shared by every scan at yaw 0
        return self.directions @ yaw_rotation(yaw).T

    def scan(self, data: mujoco.MjData, origin: np.ndarray, yaw: float = 0.0) -> Scan:
        """Exact ranges (no noise) from ``origin`` (m) on ``data``'s geom poses.

        ``data`` needs current ``geom_xpos``/``geom_xmat`` of the obstacles (one
        ``mj_kinematics`` after they were placed; they are static).
        """
        origin = np.array(origin, dtype=np.float64).reshape(3)
        dist, hit = np.empty(self.n_rays), np.empty(self.n_rays, dtype=bool)
        dirs = self.read_into(data, origin, yaw, dist, hit)
        return Scan(origin, dirs, dist, hit)

    def read_into(
        self,
        data: mujoco.MjData,
        origin: np.ndarray,
        yaw: float,
        distances: np.ndarray,
        hit: np.ndarray,
        directions: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`scan` written into ``distances`` ``(R,)`` and ``hit`` ``(R,)`` (the env's
        hot path); returns the world-frame directions used: ``directions`` ``(R, 3)``
        C-contiguous when given (filled, so nothing is allocated), else a new array (or
        the shared read-only fan at yaw 0)."""
        if yaw == 0.0:
            dirs, flat = self._fixed, self._fixed_flat
        elif directions is not None:
            # world_directions' own matmul into the buffer: the same bits, no allocation
            c, s = math.cos(yaw), math.sin(yaw)
            r = self._rotation
            r[0, 0], r[0, 1], r[1, 0], r[1, 1] = c, -s, s, c
            np.matmul(self.directions, r.T, out=directions)
            dirs, flat = directions, directions.reshape(-1)
        else:
            dirs = self.world_directions(yaw)
            flat = dirs.reshape(-1)
        mujoco.mj_multiRay(
            self.model,
            data,
            origin,
            flat,
            self._groups,
            1,
            self.body,
            self._geomid,
            self._dist,
            None,
            self.n_rays,
            self.max_range,
        )
        ray_returns(self._dist, self.max_range, distances, hit)
        return dirs

    def corrupt_into(
        self, distances: np.ndarray, hit: np.ndarray, rng: np.random.Generator
    ) -> None:
        """:meth:`corrupt` in place on ``distances`` and ``hit`` (same draws)."""
        if self.range_noise > 0.0:
            noise = rng.normal(0.0, self.range_noise, size=self.n_rays)
            distances[hit] = np.clip(distances[hit] + noise[hit], 0.0, self.max_range)
        if self.dropout > 0.0:
            lost = rng.random(self.n_rays) < self.dropout
            hit &= ~lost
            distances[lost] = self.max_range

    def corrupt(self, scan: Scan, rng: np.random.Generator) -> Scan:
        """``scan`` with range noise and dropout drawn from ``rng`` (itself when both are 0).

        The draws are made whatever the hits (R normals, then R uniforms), so the
        random stream does not depend on the layout.
        """
        if self.range_noise == 0.0 and self.dropout == 0.0:
            return scan
        dist, hit = scan.distances.copy(), scan.hit.copy()
        self.corrupt_into(dist, hit, rng)
        return Scan(scan.origin, scan.directions, dist, hit)
