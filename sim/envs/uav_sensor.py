"""``mjpath/UavSensor-v0``: the UAV waypoint task among random clutter, seen through sensors.

Beyond the thesis: the same task, step rule, reward and episode end as
:mod:`sim.envs.uav_grid` (read its docstring), but among a random number of boxes
and cylinders (:data:`sim.layouts.Layout.CLUTTER`, drawn until their summed volume
reaches ``density`` of the workspace), and an observation of fixed size whatever
the obstacle count: the goal vector plus what on-board sensors would see.

Defaults: lambda = 3 m, delta = 0.2 m, density 0.1, robot radius 0.05 m,
sigma = delta / 2, 300 steps, ``ray_range`` 1 m.

Actions: ``Discrete(6)``, the thesis moves (up, down, left, right, forward,
backward), as in :mod:`sim.envs.uav_grid`.

Observation (``Box``, float32, 44 entries):

=====  ===========================================  =================================  =======
index  name                                         meaning                            range
=====  ===========================================  =================================  =======
0-2    goal vector                                  (g - a) / lambda                   x [0, 1], y, z [-1, 1]
3-29   occupancy patch                              robot sphere collides at waypoint  {0, 1}
                                                    ``a + delta (i, j, k)``, i, j, k
                                                    in -1..1, C order (i slowest);
                                                    outside the workspace = 1; the
                                                    centre (index 16) is always 0
30-43  rangefinders                                 distance to the first obstacle     [0, 1]
                                                    surface along each direction of
                                                    :data:`RAY_DIRECTIONS` from the
                                                    UAV centre, / ``ray_range``
                                                    (1 = nothing within range)
=====  ===========================================  =================================  =======

The patch is read from ``World.occupancy()`` (MuJoCo collision of the robot sphere
on the lattice, computed once per layout); the rays are ``World.ray`` (``mj_ray`` on
the obstacle geoms). Walls are not obstacles for the rays; the patch shows them.

Start distribution and episode end: as :mod:`sim.envs.uav_grid` (start on x = 0,
goal on x = lambda in the start's component, a fresh layout every reset unless
``layout_episodes`` > 1).

Arguments: every field of :class:`sim.envs.uav_grid.UavGridConfig` (``density``,
``ray_range``, ``delta``, ... ) and ``render_mode``. ``obs_mode`` is always
``sensor``; any layout is allowed (``layout="d4"`` gives the thesis' D4 seen through
sensors).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.envs.uav_grid import PRESETS, ObsMode, UavGridConfig, UavGridEnv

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

OBS_SIZE = 3 + 27 + len(RAY_DIRECTIONS)


class UavSensorEnv(UavGridEnv):
    """See the module docstring (the spec)."""

    def __init__(
        self,
        render_mode: str | None = None,
        config: UavGridConfig | None = None,
        **overrides: Any,
    ) -> None:
        overrides["obs_mode"] = ObsMode.SENSOR
        super().__init__(
            "SENSOR", render_mode=render_mode, config=config or PRESETS["SENSOR"], **overrides
        )
        self._rays = [np.ascontiguousarray(d) for d in RAY_DIRECTIONS]

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        low = np.zeros(OBS_SIZE, dtype=np.float32)
        high = np.ones(OBS_SIZE, dtype=np.float32)
        low[1:3] = -1.0
        return low, high

    def _static_obs(self) -> None:
        super()._static_obs()
        # occupancy padded with one layer of "occupied" (outside the workspace)
        occ = self.task.world.occupancy()
        self._padded = np.pad(occ, 1, constant_values=True).astype(np.float32)

    def _obs(self) -> np.ndarray:
        task, lam = self.task, self.config.side
        a = task.position
        out = np.empty(OBS_SIZE, dtype=np.float32)
        out[:3] = [(g - p) / lam for g, p in zip(self._goal, a, strict=True)]
        i, j, k = task.index  # padded index of a's neighbour -1 is i
        out[3:30] = self._padded[i : i + 3, j : j + 3, k : k + 3].reshape(-1)
        world, limit = task.world, self.config.ray_range
        origin = np.asarray(a, dtype=np.float64)
        out[30:] = [world.ray(origin, d, limit) / limit for d in self._rays]
        return out
