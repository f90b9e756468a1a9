"""What the UAV sees: the observation vectors of the UAV waypoint task and their bounds.

One class per ``obs_mode`` of :class:`sim.uav.config.UavGridConfig`
(:func:`observation_for` picks it): the thesis tables, the same entries relative to
the agent, and the sensor view of :class:`sim.envs.uav_sensor.UavSensorEnv`. Each
gives a flat float32 vector (what the gymnasium env returns) and names its
consecutive sections (what the dm_control task in :mod:`sim.suite` returns as a
dict), so both adapters show the same numbers. The tables with index, meaning and
unit are in the env class docstrings (``help(env)``).
"""

from __future__ import annotations

import math

import numpy as np

from sim.core.layouts import Layout
from sim.uav.config import ObsMode, UavGridConfig
from sim.uav.task import UavGridTask

#: The 14 rangefinder directions (unit vectors): the 6 axes, then the 8 diagonals.
RAY_DIRECTIONS = np.array(
    [
        (1, 0, 0),
        (-1, 0, 0),
        (0, 1, 0),
        (0, -1, 0),
        (0, 0, 1),
        (0, 0, -1),
        *[(sx, sy, sz) for sx in (1, -1) for sy in (1, -1) for sz in (1, -1)],
    ],
    dtype=np.float64,
)
RAY_DIRECTIONS /= np.linalg.norm(RAY_DIRECTIONS, axis=1, keepdims=True)

#: Length of the sensor observation: goal vector, 3x3x3 occupancy patch, rays.
SENSOR_OBS_SIZE = 3 + 27 + len(RAY_DIRECTIONS)


class UavObservation:
    """The observation of ``obs_mode="thesis"`` (the base of the other modes).

    Args:
        config: the task parameters.

    Attributes:
        sections: ``(name, size)`` of each consecutive part of the vector, in order.
    """

    def __init__(self, config: UavGridConfig) -> None:
        self.config = config
        n_obstacle = {Layout.D3: 6, Layout.D4: 3 * config.n_cylinders}.get(config.layout, 0)
        sections = [("agent", 3), ("goal", 3)]
        if n_obstacle:
            sections.append(("obstacles", n_obstacle))
        if config.observe_blocked:
            sections.append(("blocked", 6))
        self.sections: tuple[tuple[str, int], ...] = tuple(sections)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` float32 bounds of the vector (m, or m / lambda when relative)."""
        cfg = self.config
        lam = cfg.side
        lo, hi = [0.0] * 6, [lam] * 6
        rel = cfg.obs_mode is ObsMode.RELATIVE
        if rel:
            lo, hi = [0.0, 0.0, 0.0, -lam, -lam, -lam], [lam] * 6
        if cfg.layout is Layout.D3:
            e = cfg.cube_edge
            if rel:
                lo += [-lam] * 3 + [e - lam] * 3
                hi += [lam - e] * 3 + [lam] * 3
            else:
                lo += [0.0] * 3 + [e] * 3
                hi += [lam - e] * 3 + [lam] * 3
        elif cfg.layout is Layout.D4:
            t = cfg.cylinder_radius
            dmax = math.sqrt(2.0) * (lam - t) - t
            for _ in range(cfg.n_cylinders):
                lo += [t - lam, t - lam, 0.0] if rel else [t, t, 0.0]
                hi += [lam - t, lam - t, dmax]
        low, high = np.array(lo), np.array(hi)
        if rel:
            low, high = low / lam, high / lam
        if cfg.observe_blocked:
            low, high = np.concatenate([low, np.zeros(6)]), np.concatenate([high, np.ones(6)])
        return low.astype(np.float32), high.astype(np.float32)

    def start_episode(self, task: UavGridTask) -> None:
        """Cache the per-episode parts: goal and obstacle parameters."""
        scene = task.scene
        self._goal = scene.goal
        self._boxes = [(b.center, b.half_extents) for b in scene.boxes]
        self._cyls = [(c.center[0], c.center[1], c.radius) for c in scene.cylinders]

    def __call__(self, task: UavGridTask) -> np.ndarray:
        """The observation now, float32 ``(sum of section sizes,)``."""
        ax, ay, az = task.position
        out = [ax, ay, az, *self._goal]
        for (cx, cy, cz), (hx, hy, hz) in self._boxes:
            out += [cx - hx, cy - hy, cz - hz, cx + hx, cy + hy, cz + hz]
        for ox, oy, r in self._cyls:
            out += [ox, oy, math.hypot(ax - ox, ay - oy) - r]
        if self.config.observe_blocked:
            out += task.blocked().tolist()
        return np.array(out, dtype=np.float32)


class RelativeObservation(UavObservation):
    """``obs_mode="relative"``: the thesis entries seen from the agent, divided by lambda."""

    def __call__(self, task: UavGridTask) -> np.ndarray:
        ax, ay, az = a = task.position
        gx, gy, gz = self._goal
        out = [ax, ay, az, gx - ax, gy - ay, gz - az]
        for (cx, cy, cz), (hx, hy, hz) in self._boxes:
            low, high = (cx - hx, cy - hy, cz - hz), (cx + hx, cy + hy, cz + hz)
            out += [p - q for p, q in zip(low, a, strict=True)]
            out += [p - q for p, q in zip(high, a, strict=True)]
        for ox, oy, r in self._cyls:
            out += [ox - ax, oy - ay, math.hypot(ax - ox, ay - oy) - r]
        # divide in float64, then round once: the bounds are rounded the same way
        obs = np.array(out) / self.config.side
        if self.config.observe_blocked:
            obs = np.concatenate([obs, task.blocked()])
        return obs.astype(np.float32)


class SensorObservation(UavObservation):
    """``obs_mode="sensor"``: goal vector, occupancy patch and rangefinders (44 entries)."""

    def __init__(self, config: UavGridConfig) -> None:
        super().__init__(config)
        self.sections = (("goal", 3), ("occupancy", 27), ("rays", len(RAY_DIRECTIONS)))
        self._rays = [np.ascontiguousarray(d) for d in RAY_DIRECTIONS]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        low = np.zeros(SENSOR_OBS_SIZE, dtype=np.float32)
        high = np.ones(SENSOR_OBS_SIZE, dtype=np.float32)
        low[1:3] = -1.0
        return low, high

    def start_episode(self, task: UavGridTask) -> None:
        super().start_episode(task)
        # occupancy padded with one layer of "occupied" (outside the workspace)
        occ = task.world.occupancy()
        self._padded = np.pad(occ, 1, constant_values=True).astype(np.float32)

    def __call__(self, task: UavGridTask) -> np.ndarray:
        lam = self.config.side
        a = task.position
        out = np.empty(SENSOR_OBS_SIZE, dtype=np.float32)
        out[:3] = [(g - p) / lam for g, p in zip(self._goal, a, strict=True)]
        i, j, k = task.index  # padded index of a's neighbour -1 is i
        out[3:30] = self._padded[i : i + 3, j : j + 3, k : k + 3].reshape(-1)
        world, limit = task.world, self.config.ray_range
        origin = np.asarray(a, dtype=np.float64)
        out[30:] = [world.ray(origin, d, limit) / limit for d in self._rays]
        return out


def observation_for(config: UavGridConfig) -> UavObservation:
    """The observation of ``config.obs_mode``."""
    kind = {
        ObsMode.THESIS: UavObservation,
        ObsMode.RELATIVE: RelativeObservation,
        ObsMode.SENSOR: SensorObservation,
    }[config.obs_mode]
    return kind(config)
