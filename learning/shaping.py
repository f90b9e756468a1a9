"""Training-side aids for the UAV lattice tasks: geodesic progress, exploring starts.

The env's ``reward_mode="progress"`` pays the drop in *Euclidean* goal distance,
``(d_prev - d) / delta``. Behind an obstacle that potential points the wrong way: the
right move (back out of a pocket, round a cylinder) is paid -1 and the trap is paid
+1, so the greedy policy has to learn, through many bootstrapped steps, that the
paid direction is a dead end; its remaining failures on D4 are exactly such loops.
:class:`GeodesicProgress` swaps that one term for the drop in *geodesic* distance
(fewest lattice moves to the goal on the episode's own edge graph, the breadth-first
distance field of :func:`sim.planning.lattice_distance_field`):
``reward - info["reward_progress"] + (D(s) - D(s'))``, i.e. +1 for a move one step
closer, -1 for one step farther, 0 for a refused move; a move refused by the
workspace wall also pays ``collision_penalty`` (see :meth:`GeodesicProgress.reward`). It is the PointNav reward
of Habitat (Savva et al. 2019, "Habitat: A Platform for Embodied AI Research": the
change in geodesic distance to the goal) on our lattice, and potential-based
(Ng et al. 1999) with the potential ``-D``.

Only *training* sees it: the policy still acts on the env's observation alone, and
the reliability test (found / collided) does not depend on the reward at all. The
distance field is computed once per episode from ``task.plus`` (the very edges the
step rule accepts), about a millisecond on the 7^3 lattice of D4 T2.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from sim.planning import lattice_distance_field


class GeodesicProgress:
    """Per-env geodesic progress term (see the module docstring).

    Call :meth:`reset` after every ``env.reset`` and :meth:`reward` after every
    ``env.step`` of the same env.
    """

    def __init__(self) -> None:
        self._field: Any = None
        self._task: Any = None
        self._previous = 0
        self._penalty = 0.0

    @staticmethod
    def check(env: gym.Env, need_progress: bool = True) -> None:
        """ValueError unless ``env`` is a UavGrid env (in ``reward_mode="progress"``)."""
        base = env.unwrapped
        task = getattr(base, "task", None)
        mode = getattr(getattr(base, "config", None), "reward_mode", None)
        if not hasattr(task, "world"):
            raise ValueError(
                "progress_potential='geodesic' and random_start_fraction need a UavGrid/UavSensor env"
            )
        if need_progress and str(mode) != "progress":
            raise ValueError(
                "progress_potential='geodesic' needs a UavGrid/UavSensor env with "
                "reward_mode='progress' (it replaces that mode's Euclidean progress term)"
            )

    def reset(self, env: gym.Env) -> None:
        task = env.unwrapped.task
        self._task = task
        self._field = lattice_distance_field(task.plus, tuple(task.goal_index))
        self._penalty = float(env.unwrapped.config.collision_penalty)
        self._previous = int(self._field[tuple(task.index)])

    def reward(self, reward: float, info: dict[str, Any]) -> float:
        """``reward`` with its Euclidean progress term replaced by the geodesic one.

        A move refused by the workspace wall also pays the env's collision penalty: both
        are refused moves, and unpenalised wall bumps were the greedy policy's most common
        dead end (a zero-cost self-loop at the start face).
        """
        now = int(self._field[tuple(self._task.index)])
        progress, self._previous = self._previous - now, now
        wall = self._penalty if info["out_of_bounds"] else 0.0
        return reward - info["reward_progress"] + progress - wall


def exploring_start(env: gym.Env, rng: np.random.Generator) -> tuple[np.ndarray, dict[str, Any]]:
    """Restart the episode ``env`` was just reset into from a random waypoint.

    Same layout and goal; the start is uniform over the waypoints joined to the goal
    (other than the goal itself). The thesis' starts all lie on the face x = 0, so
    greedy paths that detour onto waypoints that face-starting episodes rarely
    visit (the goal face x = lambda, the far side of a cylinder) meet Q-values
    learnt from few samples; exploring starts (Sutton & Barto 2018, section 5.3) cover
    every waypoint. Returns ``env.reset``'s ``(obs, info)``.
    """
    base = env.unwrapped
    task = base.task
    field = lattice_distance_field(task.plus, tuple(task.goal_index))
    candidates = np.flatnonzero(field.reshape(-1) > 0)
    index = np.unravel_index(candidates[rng.integers(len(candidates))], field.shape)
    start = tuple(float(base.config.delta * i) for i in index)
    return env.reset(options={"scene": task.scene.with_endpoints(start, task.scene.goal)})
