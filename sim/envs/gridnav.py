"""``mjpath/GridNav-v0``: the gymnasium adapter of the seed's 2-D grid navigator.

The spec is the docstring of :class:`GridNavEnv` (``help(env.unwrapped)``); maps,
moves, features and the step rule live in :mod:`sim.gridnav.maps`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from sim.gridnav.maps import GridMap, GridNavSim, MapConfig, ObsSpec, random_gridmap


def observation_bounds(spec: ObsSpec, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-feature ``(low, high)`` float32 bounds of ``spec`` on a ``size`` grid."""
    low = np.zeros(spec.size, np.float32)
    high = np.ones(spec.size, np.float32)
    if spec.goal_delta:
        i = spec.view * spec.view
        low[i : i + 2], high[i : i + 2] = -(size - 1), size - 1
    return low, high


class GridNavEnv(gym.Env):
    """The seed's 2-D point-robot navigator on random 10x10 grids: ``mjpath/GridNav-v0``.

    A robot on a grid of free and blocked cells sees only a small window around
    itself plus the vector to its goal, and moves one cell per step. Maps, moves,
    features and the step rule live in :mod:`sim.gridnav.maps`; this class is the
    gymnasium adapter.

    Action Space
    ------------
    ``Discrete(4)``:

    ====  =======  ============
    id    name     move
    ====  =======  ============
    0     UP       row - 1
    1     DOWN     row + 1
    2     LEFT     col - 1
    3     RIGHT    col + 1
    ====  =======  ============

    Observation Space
    -----------------
    ``Box``, float32 (unitless), default ``view=3, goal_delta=True``: 11 features,
    the layout of ``tests/data/robot_navigation/large_training_dataset.npz``:

    =====  ==================  =====================================  ==========
    index  name                meaning                                range
    =====  ==================  =====================================  ==========
    0-2    view[-1,-1..1]      row above the robot, left to right     {0, 1}
    3-5    view[0,-1..1]       robot's row (index 4 = robot, 0)       {0, 1}
    6-8    view[1,-1..1]       row below the robot                    {0, 1}
    9      goal_drow           goal row - robot row (cells)           [-9, 9]
    10     goal_dcol           goal col - robot col (cells)           [-9, 9]
    =====  ==================  =====================================  ==========

    1 = obstacle or outside the grid. Options append blocks in this order: ``history=k``
    (the last k actions one-hot, oldest first, ``4k``), ``visits=True`` (visit counts of
    the view cells, ``min(n, 3)/3``, ``v*v``), ``memory=m`` (egocentric ``m x m`` crop of
    the cells seen this episode: known obstacle, seen, visits; ``3 m*m``); ``view=5``
    with ``goal_delta=False, history=3`` is the 37-feature layout of
    ``small_training_dataset.npz``. ``ObsSpec.names()`` lists every index.

    Rewards
    -------
    ``step_penalty`` (-0.01) every step, plus ``collision_penalty`` (-0.1) when
    the move is refused (into an obstacle or off the grid: the robot stays and
    ``info["collision"]`` is True), plus ``goal_reward`` (+1) on reaching the goal. The
    terms are returned in ``info["reward_terms"]`` and sum to the reward.

    Starting State
    --------------
    A fresh map per ``reset`` from ``self.np_random`` (obstacle
    count uniform in density 0.1-0.4 of the cells, start/goal free and at Manhattan
    distance >= 3, goal reachable), unless ``options={"map": GridMap}`` fixes one.

    Episode End
    -----------
    Terminated on reaching the goal; truncated after ``max_steps`` steps
    (100). ``info``: ``collision``, ``success`` (= ``is_success``, the key of
    ``learning.evaluation.harness``), ``optimal_steps`` (A* moves start -> goal), ``collisions``,
    ``steps``, ``pos``, ``goal``, ``reward_terms``.

    Arguments
    ---------
    ``size``, ``density``, ``min_manhattan`` (map distribution,
    :class:`sim.gridnav.maps.MapConfig`), ``max_steps``, ``view``, ``goal_delta``,
    ``history``, ``visits``, ``memory`` (:class:`sim.gridnav.maps.ObsSpec`), the three
    reward terms.

    Version History
    ---------------
    * v0 (the env-spec clean-up): the spec moved onto this class; no change in behaviour.
    * v0: initial release; ``info["is_success"]`` and ``info["optimal_steps"]`` added since.
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}  # noqa: RUF012 -- gymnasium API

    def __init__(
        self,
        *,
        size: int = 10,
        density: tuple[float, float] = (0.1, 0.4),
        min_manhattan: int = 3,
        max_steps: int = 100,
        view: int = 3,
        goal_delta: bool = True,
        history: int = 0,
        visits: bool = False,
        memory: int = 0,
        step_penalty: float = -0.01,
        collision_penalty: float = -0.1,
        goal_reward: float = 1.0,
        render_mode: str | None = None,
    ) -> None:
        if max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        if render_mode not in (None, "ansi"):
            raise ValueError(f"render_mode must be None or 'ansi', got {render_mode!r}")
        self.map_config = MapConfig(size, tuple(density), min_manhattan)
        self.spec_obs = ObsSpec(view, goal_delta, history, visits, memory)
        self.max_steps = max_steps
        self.rewards = (step_penalty, collision_penalty, goal_reward)
        self.render_mode = render_mode
        low, high = observation_bounds(self.spec_obs, size)
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self.action_space = gym.spaces.Discrete(4)
        self.map: GridMap | None = None
        self._sim: GridNavSim | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        fixed = (options or {}).get("map")
        if fixed is not None and fixed.occupancy.shape != (self.map_config.size,) * 2:
            raise ValueError(
                f"options['map'] must be {self.map_config.size}x{self.map_config.size}"
            )
        self.map = fixed if fixed is not None else random_gridmap(self.np_random, self.map_config)
        self._sim = GridNavSim([self.map], self.spec_obs)
        self._optimal_steps = int(self.map.distance()[self.map.start])
        return self._sim.observe()[0], self._info(False, (0.0, 0.0, 0.0))

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._sim is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(int(action)):
            raise ValueError(f"action must be in 0..3, got {action!r}")
        collided, reached = self._sim.step(np.array([int(action)]))
        step_pen, coll_pen, goal_rew = self.rewards
        terms = (step_pen, coll_pen * bool(collided[0]), goal_rew * bool(reached[0]))
        terminated = bool(self._sim.success[0])
        truncated = not terminated and int(self._sim.steps[0]) >= self.max_steps
        obs = self._sim.observe()[0]
        return obs, float(sum(terms)), terminated, truncated, self._info(collided[0], terms)

    def _info(self, collided: bool, terms: tuple[float, float, float]) -> dict[str, Any]:
        sim = self._sim
        return {
            "collision": bool(collided),
            "success": bool(sim.success[0]),
            "is_success": bool(sim.success[0]),
            "optimal_steps": self._optimal_steps,
            "collisions": int(sim.collisions[0]),
            "steps": int(sim.steps[0]),
            "pos": tuple(int(x) for x in sim.pos[0]),
            "goal": self.map.goal,
            "reward_terms": dict(zip(("step", "collision", "goal"), terms, strict=True)),
        }

    def render(self) -> str | None:
        """ASCII map: ``#`` obstacle, ``R`` robot, ``G`` goal, ``.`` free."""
        if self.render_mode != "ansi" or self._sim is None:
            return None
        rows = [["#" if o else "." for o in row] for row in self.map.occupancy]
        rows[self.map.goal[0]][self.map.goal[1]] = "G"
        r, c = self._sim.pos[0]
        rows[r][c] = "R"
        return "\n".join("".join(row) for row in rows)
