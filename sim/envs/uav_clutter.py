"""``mjpath/UavClutter-v0``: fly through random unseen clutter by MuJoCo range sensing.

The spec is the docstring of :class:`UavClutterEnv`; the rules are
:class:`sim.clutter.task.ClutterTask` (configuration :mod:`sim.clutter.config`); the
dm_control twin is ``sim.suite.load("uav", "clutter")``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from sim.clutter.config import ClutterConfig, config_from
from sim.clutter.task import ClutterTask
from sim.envs._common import RenderHook

__all__ = ["ClutterConfig", "UavClutterEnv"]


class UavClutterEnv(gym.Env):
    """Closed-loop navigation through unseen clutter in MuJoCo dynamics (``mjpath/UavClutter-v0``).

    A vehicle -- the 0.5 kg point mass of ``models/uav`` (``vehicle="point"``, default)
    or the Crazyflie-class quadrotor of ``models/quadrotor`` (``vehicle="quadrotor"``)
    -- flies from a start near the face x = 0 to a goal near the far face of a
    6 m x 6 m x 2 m workspace among random trees (vertical cylinders of the full height,
    radius 0.1-0.25 m) and boxes standing on the floor (footprint edges 0.3-0.8 m,
    height 0.5-2 m), a fresh layout every reset. It sees only its range rays, the goal
    and its own velocity. Every geometric answer is MuJoCo's: rays by
    ``mj_multiRay`` on the physics model, contacts by MuJoCo's contact sensor.

    Lattice: step ``cell`` = 0.25 m over ``[0, 6] x [0, 6] x [0, 2]``, faces included:
    25 x 25 x 9 cells (``task.lattice_shape``), cell (0, 0, 0) at the origin. Start is
    cell ``(1, j, k)``, goal ``(nx - 2, j', k')``, j, k uniform over interior indices;
    no obstacle is within 0.6 m (horizontally) of either. Every layout is solvable: start
    and goal are joined by lattice moves whose swept sphere of radius vehicle radius +
    ``edge_margin`` (0.05 m) is free (MuJoCo collision, :mod:`sim.clutter.layouts`).

    Density (``density``): obstacles per m^2 of floor, ``"none"`` 0, ``"low"`` 0.1
    (4 obstacles), ``"medium"`` 0.25 (9, default), ``"high"`` 0.5 (18), or a number
    in [0, 1.5]; each obstacle is a tree or a box with probability 1/2.

    Action Space
    ------------
    ``Discrete(6)``, moves of the commanded setpoint by one cell, the thesis' order:
    0 up (z+), 1 down (z-), 2 left (y+), 3 right (y-), 4 forward (x+), 5 backward (x-).
    A move that would leave the lattice keeps the setpoint. The vehicle then flies
    toward the setpoint for one control interval (``control_dt`` = 0.1 s, 50 ``mj_step``
    of 2 ms): the point mass through its PD (``kp`` 40 N/m, ``kd`` 6 N s/m, +-10 N per
    axis, gravity feed-forward: :class:`sim.uav.control.UavControlConfig`, as MuJoCo
    actuators whose ctrl is the setpoint), the quadrotor through the SE(3) controller
    of :mod:`sim.quadrotor.se3` (tracking the setpoint at rest, yaw 0, 500 Hz).

    Observation Space
    -----------------
    ``Box``, float32, ``9 + R`` entries, R = 16 x 3 + 2 = 50 rays by default (58):

    ======  ===============  =============================================  ==============
    index   name             meaning                                        range
    ======  ===============  =============================================  ==============
    0-2     goal             goal - position, yaw frame (m)                 [-10, 10]
    3-5     velocity         vehicle velocity, yaw frame (m/s)              [-5, 5] clipped
    6-8     setpoint error   setpoint - position, yaw frame (m)             [-2, 2] clipped
    9-      ranges           distance along each ray to the first           [0, 1]
                             obstacle surface / ``max_range`` (2 m);
                             1 = no return within range
    ======  ===============  =============================================  ==============

    Rays (:func:`sim.sensing.rays.fan_directions`), fixed in the yaw frame, from the
    vehicle centre: ``n_azimuth`` = 16 azimuths (0 = +x, counter-clockwise) in each
    elevation cone of ``elevations_deg`` = (-30, 0, 30) deg, cone by cone, then up and
    down. They see obstacles only (the floor is visual and below the workspace; the
    workspace's faces are not walls). The yaw frame is the world frame for the point
    mass and nearly so for the quadrotor (its heading is held at 0). Never an obstacle's
    coordinates. ``env.unwrapped.task.last_scan`` holds the same reading in metres
    with world-frame directions.

    Rewards
    -------
    ``progress - step_penalty + collision + goal`` (``info`` holds each term):
    progress = ``progress_weight`` (1) x (distance to goal before - after) / ``cell``,
    i.e. +1 per cell gained; step_penalty 0.01; collision ``-collision_penalty`` (-10)
    on the contact that ends the episode; goal ``+goal_bonus`` (+10) on arrival.

    Starting State
    --------------
    The vehicle at rest (the quadrotor hovering level) at the start cell's centre,
    setpoint there; a new layout and new disturbances every reset.

    Episode End
    -----------
    Terminated on a real contact of the vehicle with an obstacle (``info["collided"]``;
    MuJoCo contact deeper than 1 um at any substep) or at the goal (vehicle centre within
    ``goal_tolerance`` = 0.25 m of the goal cell's centre, ``info["is_success"]``).
    Truncated after ``max_steps`` = 400 actions (40 s).

    Disturbances (seeded, all off by default)
    -----------------------------------------
    * ``wind`` (m/s): gust intensity sigma; steady part sigma / 2 horizontal, random
      heading; Ornstein-Uhlenbeck gusts, tau 1 s, std sigma (x, y), sigma / 2 (z); linear
      drag ``F = k (w - v)``, k = 0.5 N s/m (point) or 0.01 N s/m (quadrotor)
      (:mod:`sim.sensing.wind`).
    * ``mass_error``, ``thrust_error``: relative, uniform in [-e, e] per episode (thrust:
      the point mass's three actuators together, each quadrotor rotor apart); the
      controllers keep the nominal values.
    * ``range_noise`` (m, Gaussian std on each return), ``dropout`` (probability a ray
      gives no return).
    * ``latency``: 0 or 1 control interval of actuation delay (the setpoint commanded at
      step k is flown during step k + 1).

    The layouts of a seed do not depend on these options (separate random streams).

    Arguments
    ---------
    Every field of :class:`sim.clutter.config.ClutterConfig` as a keyword (``density``,
    ``vehicle``, ``wind``, ``max_steps``, ...), ``config`` (a ClutterConfig to start from)
    and ``render_mode`` (None or ``"rgb_array"``). A bad value raises one
    :class:`~sim.clutter.config.ClutterConfigError` naming the field.

    For baselines: ``env.unwrapped.task`` (:class:`sim.clutter.task.ClutterTask`) exposes
    ``lattice_shape``, ``cell``, ``origin``, ``setpoint_index``, ``goal_index``,
    ``position``, ``edge_free()`` (privileged truth, ``(nx, ny, nz, 6)``), ``last_scan``,
    ``max_range``.

    Version History
    ---------------
    * v0: initial release: point mass and quadrotor, rays, wind, mass, thrust, sensor and latency disturbances.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        render_mode: str | None = None,
        config: ClutterConfig | None = None,
        **overrides: Any,
    ) -> None:
        self.config = config_from(config, **overrides)
        self._render = RenderHook(render_mode, camera="overview")
        self.render_mode = render_mode
        self.task = ClutterTask(self.config)
        low, high = self.task.observation_bounds()
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self.action_space = gym.spaces.Discrete(6)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        obs = self.task.reset(self.np_random)
        return obs, {
            "distance": float(np.linalg.norm(self.task.goal_position - self.task.position))
        }

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, r = self.task.step(int(action))
        info = {
            "is_success": r.success,
            "collided": r.collided,
            "progress": r.progress,
            "step_cost": r.step_cost,
            "collision": r.collision,
            "goal": r.goal,
        }
        return obs, float(r.reward), r.terminated, r.truncated, info

    def render(self) -> np.ndarray | None:
        v = self.task.vehicle
        return self._render.frame(v.model, v.data)

    def close(self) -> None:
        self._render.close()
