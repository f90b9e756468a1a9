"""``mjpath/UavSensor-v0``: the UAV waypoint task among random clutter, seen through sensors.

The spec is the docstring of :class:`UavSensorEnv`; the observation is
:class:`sim.uav.obs.SensorObservation`.
"""

from __future__ import annotations

from typing import Any

from sim.envs.uav_grid import UavGridEnv
from sim.uav.config import PRESETS, ObsMode, UavGridConfig
from sim.uav.obs import RAY_DIRECTIONS, SENSOR_OBS_SIZE

OBS_SIZE = SENSOR_OBS_SIZE  # the observation's length (44)

__all__ = ["OBS_SIZE", "RAY_DIRECTIONS", "UavSensorEnv"]


class UavSensorEnv(UavGridEnv):
    """The UAV waypoint task in random clutter, observed through sensors (``mjpath/UavSensor-v0``).

    Beyond the thesis: the same task, step rule, reward and episode end as
    :class:`sim.envs.uav_grid.UavGridEnv`, but among a random number of boxes and
    cylinders (:data:`sim.core.layouts.Layout.CLUTTER`, drawn until their summed volume
    reaches ``density`` of the workspace), and an observation of fixed size whatever
    the obstacle count: the goal vector plus what on-board sensors would see.

    Defaults: lambda = 3 m, delta = 0.2 m, density 0.1, robot radius 0.05 m,
    sigma = delta / 2, 300 steps, ``ray_range`` 1 m.

    Action Space
    ------------
    ``Discrete(6)``, the thesis moves by ``delta`` (m): 0 up (z+), 1 down (z-), 2 left
    (y+), 3 right (y-), 4 forward (x+), 5 backward (x-), as in ``UavGridEnv``.

    Observation Space
    -----------------
    ``Box``, float32, 44 entries (unitless):

    =====  ===============  ========================================  ===================
    index  name             meaning                                   range
    =====  ===============  ========================================  ===================
    0-2    goal vector      (g - a) / lambda                          x [0, 1], y, z [-1, 1]
    3-29   occupancy patch  robot sphere collides at waypoint         {0, 1}
                            ``a + delta (i, j, k)``, i, j, k in
                            -1..1, C order (i slowest); outside the
                            workspace = 1; the centre (16) is 0
    30-43  rangefinders     distance (m) to the first obstacle        [0, 1]
                            surface along each direction of
                            ``RAY_DIRECTIONS`` from the UAV centre,
                            / ``ray_range`` (1 = nothing in range)
    =====  ===============  ========================================  ===================

    The patch is read from ``World.occupancy()`` (MuJoCo collision of the robot sphere
    on the lattice, computed once per layout); the rays are ``World.ray`` (``mj_ray``
    on the obstacle geoms). Walls are not obstacles for the rays; the patch shows
    them. The dm_control twin names the parts ``goal``, ``occupancy``, ``rays``.

    Rewards
    -------
    As ``UavGridEnv``: eq. 3.4, ``10`` if d <= sigma else ``-1 - d / 10`` (d in m),
    or ``reward_mode="progress"``; the terms are in ``info`` and sum to the reward.

    Starting State
    --------------
    A fresh clutter layout every reset (unless ``layout_episodes`` > 1), start uniform
    over the free waypoints of x = 0, goal on x = lambda in the start's component.

    Episode End
    -----------
    Terminated at d <= sigma (``info["is_success"]``); truncated after ``max_steps``.

    Arguments
    ---------
    Every field of :class:`sim.uav.config.UavGridConfig` (``density``,
    ``ray_range`` (m), ``delta`` (m), ...), ``config`` and ``render_mode``.
    ``obs_mode`` is always ``sensor``; any layout is allowed (``layout="d4"`` gives the
    thesis' D4 seen through sensors); ``observe_blocked`` is refused.

    Version History
    ---------------
    * v0 (the env-spec clean-up): the spec moved onto this class; the sensor observation moved to
      :mod:`sim.uav.obs` unchanged.
    * v0: initial release.
    """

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
