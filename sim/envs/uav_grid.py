"""``mjpath/UavGrid-D1-v0`` .. ``UavGrid-D4-v0``: the gymnasium adapter of the UAV waypoint task.

The spec is the docstring of :class:`UavGridEnv` (``help(env.unwrapped)``). The rules
are :class:`sim.uav.task.UavGridTask`, the configuration
:mod:`sim.uav.config`, the observations :mod:`sim.uav.obs`; the
dm_control twin is ``sim.suite.load("uav", "d4")``.
"""

from __future__ import annotations

from dataclasses import fields, replace
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np

from sim.envs._common import RenderHook
from sim.uav.config import PRESETS, ObsMode, RewardMode, StepMode, UavGridConfig
from sim.uav.obs import observation_for
from sim.uav.task import UavGridTask

__all__ = ["PRESETS", "ObsMode", "RewardMode", "StepMode", "UavGridConfig", "UavGridEnv"]


class UavGridEnv(gym.Env):
    """The thesis' UAV waypoint task (experiment D): ``mjpath/UavGrid-D1-v0`` .. ``D4-v0``.

    A point-mass UAV (a sphere of radius ``robot_radius``) moves on a waypoint lattice
    of step ``delta`` inside the cube ``[0, lambda]^3`` among obstacles, one lattice
    step per action, from a start on the face x = 0 to a goal on the face x = lambda
    (thesis section 3.4, figure 3.5). Every collision question is answered by MuJoCo
    through :class:`sim.core.world.World`; layouts come from :mod:`sim.core.layouts`.

    =========  ==========================  ======  ======  ============================  =====
    preset     id                          lambda  delta   obstacles                     steps
    =========  ==========================  ======  ======  ============================  =====
    D1         mjpath/UavGrid-D1-v0        0.5     0.125   none                          100
    D2         mjpath/UavGrid-D2-v0        2.0     0.1     none                          300
    D3         mjpath/UavGrid-D3-v0        3.0     0.1     one 1.5 m cube                300
    D4         mjpath/UavGrid-D4-v0        3.0     0.5     two cylinders, height lambda  300
    D4T1       mjpath/UavGrid-D4T1-v0      3.0     0.1     two cylinders (training T1)   300
    =========  ==========================  ======  ======  ============================  =====

    D4's default is the thesis' training T2 (delta 0.5, table 3.12); T1 (delta 0.1) is
    its own id, or ``gymnasium.make("mjpath/UavGrid-D4-v0", delta=0.1)``.

    Action Space
    ------------
    ``Discrete(6)``, thesis table 3.7 (:data:`sim.core.lattice.THESIS_MOVES`); every entry
    moves the waypoint by ``delta`` (m):

    ==  ========  ==================
    id  name      waypoint change
    ==  ========  ==================
    0   up        z + delta
    1   down      z - delta
    2   left      y + delta
    3   right     y - delta
    4   forward   x + delta
    5   backward  x - delta
    ==  ========  ==================

    Observation Space
    -----------------
    ``obs_mode="thesis"`` (default; ``Box``, float32, metres): thesis tables 3.7 (D1,
    D2), 3.10 (D3) and 3.11 (D4), in their order:

    =====  ====================  ============================================  ================
    index  D1 / D2 (6)           D3 (12)                                       D4 (12)
    =====  ====================  ============================================  ================
    0-2    agent a_x, a_y, a_z   same                                          same
    3-5    goal g_x, g_y, g_z    same                                          same
    6-8                          cube low corner O_i (x, y, z), [0, lambda-e]  O_1x, O_1y, d_O1
    9-11                         cube high corner O_f (x, y, z), [e, lambda]   O_2x, O_2y, d_O2
    =====  ====================  ============================================  ================

    Positions lie in [0, lambda] m (table 3.7 pins g_x = lambda, which the drawn goals
    keep; the space says [0, lambda] because gymnasium rejects zero-width bounds and
    ``options["scene"]`` may put the goal elsewhere); cylinder centres in
    [Theta, lambda - Theta]; the edge distance
    d_O = sqrt((a_x - O_x)^2 + (a_y - O_y)^2) - Theta (m). Table 3.11 bounds d_O by
    [Theta, sqrt(2) (lambda - Theta)], which its own formula contradicts; the space
    uses the reachable range [0, sqrt(2) (lambda - Theta) - Theta]. With
    ``n_cylinders`` other than 2, D4 has 6 + 3 n entries.

    ``obs_mode="relative"``: the same entries from the agent's point of view, divided
    by lambda (unitless): ``a / lambda`` (3), ``(g - a) / lambda`` (3), then D3
    ``(O_i - a) / lambda``, ``(O_f - a) / lambda``, or per cylinder
    ``(O_xy - a_xy) / lambda`` (2) and ``d_O / lambda`` (1). ``obs_mode="sensor"``:
    :class:`sim.envs.uav_sensor.UavSensorEnv`.

    ``observe_blocked=True`` (thesis and relative modes) appends a bump sensor: six
    entries in action order, 1.0 where that action's move would be refused right now
    (the swept segment hits an obstacle or leaves the workspace), else 0.0 -- the same
    edge-table lookup the step rule makes (in ``mode="dynamic"`` too, where it is the
    kinematic prediction of the flight). The dm_control twin (:mod:`sim.suite`) names
    the parts ``agent``, ``goal``, ``obstacles``, ``blocked``.

    Step rule: ``mode="kinematic"`` (default) jumps to the next waypoint if it is inside
    the lattice and the sphere swept along the segment is free
    (``World.segment_free``; the lattice's edge table ``World.edges_free`` caches the
    same MuJoCo answers, and its undirected edge set is the one :mod:`sim.core.layouts`
    uses to guarantee solvability). Otherwise the move is refused: the UAV stays, the
    step is charged, ``info["collision"]`` is True for an obstacle (counted in
    ``info["collisions"]``) and ``info["out_of_bounds"]`` for the workspace wall.
    ``mode="dynamic"``: :class:`sim.uav.control.UavController` drives the ``fx, fy, fz``
    motors (PD with gravity feed-forward, stiffness ``kp``, critical damping) towards
    the waypoint for ``flight_time`` s of ``mj_step``; any contact of the UAV geom is
    a collision, and then the UAV is put back at rest at the waypoint it left. The
    observation keeps the waypoint; ``info["position"]`` is the flown one (m).

    Rewards
    -------
    ``reward_mode="thesis"`` (eq. 3.4), with d the distance (m) to the goal after the
    action: ``goal_reward`` (10) if d <= sigma, else ``-step_penalty - distance_weight
    * d`` (``-1 - d / 10``). ``reward_mode="progress"`` (potential-based, Phi = -d /
    delta): ``(d_prev - d) / delta`` (in [-1, 1] per move) ``- progress_step_cost``
    ``- collision_penalty`` on an obstacle collision, plus ``goal_reward`` at the goal.
    The terms are in ``info`` as ``reward_step``, ``reward_distance``,
    ``reward_progress``, ``reward_collision``, ``reward_goal`` (zero where unused) and
    sum to the reward.

    Starting State
    --------------
    ``reset(options={"scene": Scene})`` uses that scene (same lambda, delta and robot
    radius; start and goal free waypoints; obstacles that fit the observation);
    otherwise each ``reset`` draws a new solvable layout from ``self.np_random``:
    obstacles uniform (D3 cube corner in [0, lambda - e]^3, D4 centres in
    [Theta, lambda - Theta]^2), start uniform over the free waypoints of x = 0, goal
    uniform over the waypoints of x = lambda joined to the start.

    Layout reuse, ``layout_episodes=k`` (default 1: the above on every reset), a
    training-speed option: with k > 1, a reset without ``seed`` (and without
    ``options["scene"]``) keeps the current obstacles while they have served fewer
    than k episodes in a row and draws only a new start and goal by the same rule
    (:func:`sim.core.layouts.draw_endpoints`; a new layout if the drawn start reaches no
    goal). A reset with ``seed`` always draws a new layout, so seeded episodes are the
    same for every k; a scene given in ``options`` counts as an episode of its
    obstacles. Evaluation (:mod:`learning.evaluation.harness`) seeds every trial, so k does not
    change it.

    Episode End
    -----------
    Terminated when d <= sigma (``info["is_success"]``); truncated after ``max_steps``
    actions. ``info`` on every step: ``distance`` (m), ``collision``,
    ``out_of_bounds``, ``collisions``, ``path_length`` (m moved so far),
    ``is_success`` and the reward terms; on the last step of an episode also
    ``optimal_steps`` and ``optimal_length`` (m): the shortest path on the same
    lattice under the same step rule (breadth-first search, exact), computed once per
    episode and also available as :meth:`optimal_steps`.

    Arguments
    ---------
    ``preset`` (``"D4"``; the ids set it), ``render_mode`` (None or ``"rgb_array"``),
    ``config`` (a whole :class:`~sim.uav.config.UavGridConfig`), and every
    field of ``UavGridConfig`` as a keyword overriding the preset: ``side`` (lambda,
    m), ``delta`` (m), ``layout``, ``cube_edge`` (m), ``cylinder_radius`` (Theta, m;
    0.3, the thesis gives none), ``n_cylinders``, ``density``, ``robot_radius`` (m;
    0.05), ``sigma`` (m; None = delta / 2, the goal waypoint itself), ``max_steps``,
    ``goal_reward``, ``step_penalty``, ``distance_weight``, ``obs_mode``,
    ``reward_mode``, ``progress_step_cost``, ``collision_penalty``, ``mode``,
    ``flight_time`` (s), ``kp`` (N/m), ``ray_range`` (m), ``observe_blocked``,
    ``max_tries``, ``layout_episodes`` (an integer >= 1).

    Version History
    ---------------
    * v0 (the env-spec clean-up): the spec moved onto this class; the rules moved to
      :mod:`sim.uav.task` and the dynamic mode flies through
      :class:`sim.uav.control.UavController` with the same PD law and gains. Observations,
      rewards and episodes are unchanged (tests/test_uav_grid.py).
    * v0: initial release (thesis D1-D4, D4T1). Added since, all off by default, so
      the defaults never changed: ``obs_mode="relative"``, ``reward_mode="progress"``,
      ``observe_blocked``, ``layout_episodes``, ``info["optimal_steps"]``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        preset: str = "D4",
        render_mode: str | None = None,
        config: UavGridConfig | None = None,
        **overrides: Any,
    ) -> None:
        if config is None:
            if preset not in PRESETS:
                raise ValueError(f"preset: expected one of {sorted(PRESETS)}, got {preset!r}")
            config = PRESETS[preset]
        known = {f.name for f in fields(UavGridConfig)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise TypeError(f"unknown UavGrid argument(s) {unknown}; see UavGridConfig")
        self.config = replace(config, **overrides)
        self.task = UavGridTask(self.config)
        self.observe = observation_for(self.config)
        self._render = RenderHook(render_mode, camera="three_quarter")
        self.render_mode = render_mode
        self.action_space = gym.spaces.Discrete(6)
        low, high = self.observe.bounds()
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        scene = (options or {}).get("scene")
        # a seeded reset is a fresh layout whatever layout_episodes says
        self.task.reset(self.np_random, scene, new_layout=seed is not None)
        self.observe.start_episode(self.task)
        obs = self.observe(self.task)
        if scene is not None and not self.observation_space.contains(obs):
            raise ValueError(
                "options['scene']: its obstacles do not fit this env's observation "
                f"({self.config.layout.value} layout, obs_mode {self.config.obs_mode.value})"
            )
        return obs, {"distance": self.task.distance, "collisions": 0}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        task = self.task
        out = task.step(int(action))  # refuses actions outside 0..5
        step, distance, progress, collision, goal = out.terms
        info = {
            "distance": out.distance,
            "collision": out.collision,
            "out_of_bounds": out.out_of_bounds,
            "collisions": task.collisions,
            "path_length": task.moves * self.config.delta,
            "is_success": out.success,
            "reward_step": step,
            "reward_distance": distance,
            "reward_progress": progress,
            "reward_collision": collision,
            "reward_goal": goal,
        }
        if self.config.mode is StepMode.DYNAMIC:
            info["position"] = task.flown_position()
        if out.success or out.truncated:
            info["optimal_steps"] = task.optimal_steps()
            info["optimal_length"] = info["optimal_steps"] * self.config.delta
        return self.observe(task), out.reward, out.success, out.truncated, info

    def optimal_steps(self) -> int:
        """Shortest path (moves) from this episode's start to its goal; -1 if none."""
        return self.task.optimal_steps()

    def render(self) -> np.ndarray | None:
        world = self.task.world
        if self.config.mode is StepMode.KINEMATIC and self.render_mode is not None:
            world.data.qpos[:3] = self.task.position
            mujoco.mj_forward(world.model, world.data)
        return self._render.frame(world.model, world.data)

    def close(self) -> None:
        self._render.close()
        super().close()
