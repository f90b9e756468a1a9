"""Geodesic progress (:class:`learning.dqn.shaping.GeodesicProgress`) for N envs of the UavGrid vector env.

The per-env shaper reads the single env's task (edge table, goal, waypoint) after every
reset and step; :class:`VectorGeodesicProgress` reads the same state from
:class:`sim.envs.uav_grid_vector.UavGridVectorEnv` (``edge_tables``, ``goal_index``,
``waypoint_index``, ``step_end_index``) and shapes all N rewards with array operations,
in the per-env shaper's order of operations, so the shaped rewards are the same floats
(``tests/test_shaping_vector.py``). It is what the DQN collector needs to train with
``progress_potential="geodesic"`` on the vector env.

Use with ``autoreset_mode="same_step"``: call :meth:`reset` after ``env.reset`` (with
the same mask, if any) and :meth:`reward` after every ``env.step``; the same-step
autoresets are handled inside (the ended episode's final waypoint is
``step_end_index``, its step ``info`` is ``info["final_info"]``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from sim.core import lattice_graph


class VectorGeodesicProgress:
    """``reward - info["reward_progress"] + (D(s) - D(s')) - wall`` for every env at once.

    Args:
        env: a ``UavGridVectorEnv`` (or a wrapper of one) in ``reward_mode="progress"``
            and ``same_step`` autoreset.
    """

    def __init__(self, env: gym.vector.VectorEnv) -> None:
        base = env.unwrapped
        cfg = getattr(base, "config", None)
        if not hasattr(base, "edge_tables") or str(getattr(cfg, "reward_mode", "")) != "progress":
            raise ValueError(
                "VectorGeodesicProgress needs a UavGridVectorEnv with reward_mode='progress'"
            )
        if base.autoreset_mode is not AutoresetMode.SAME_STEP:
            raise ValueError("VectorGeodesicProgress needs autoreset_mode='same_step'")
        self._env = base
        shape = base.edge_tables.shape[1:4]
        self._strides = np.array([shape[1] * shape[2], shape[2], 1], np.int64)
        self._fields = np.full((base.num_envs, int(np.prod(shape))), -1, np.int32)
        self._previous = np.zeros(base.num_envs, np.int64)
        self._penalty = float(cfg.collision_penalty)
        self._rows = np.arange(base.num_envs)

    @property
    def fields(self) -> np.ndarray:
        """Each env's episode distance field, int32 ``(N, nx * ny * nz)`` (C order; read-only)."""
        view = self._fields.view()
        view.flags.writeable = False
        return view

    def reset(self, mask: np.ndarray | None = None) -> None:
        """New episodes in the envs of the bool ``mask`` (None: all): their distance fields."""
        env = self._env
        envs = range(env.num_envs) if mask is None else np.flatnonzero(mask)
        for e in envs:
            field = lattice_graph.distance_field(env.edge_tables[e], tuple(env.goal_index[e]))
            self._fields[e] = field.reshape(-1)
        here = env.waypoint_index @ self._strides
        rows = self._rows if mask is None else np.flatnonzero(mask)
        self._previous[rows] = self._fields[rows, here[rows]]

    def reward(self, reward: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The shaped rewards (float64 ``(N,)``) of the step whose ``reward`` and ``info``
        these are; then starts the fields of the envs that step autoreset."""
        n = self._env.num_envs
        ended = info.get("_final_info")
        # absent when every env ended this step (only their reset info is at the top level)
        out_of_bounds = info.get("out_of_bounds", np.zeros(n, bool))
        progress_term = info.get("reward_progress", np.zeros(n))
        if ended is not None:  # their step info is in final_info (top level: the reset's)
            final = info["final_info"]
            out_of_bounds = np.where(ended, final["out_of_bounds"], out_of_bounds)
            progress_term = np.where(ended, final["reward_progress"], progress_term)
        now = self._fields[self._rows, self._env.step_end_index @ self._strides].astype(np.int64)
        progress, self._previous = self._previous - now, now
        wall = np.where(out_of_bounds, self._penalty, 0.0)
        shaped = reward - progress_term + progress - wall
        if ended is not None:
            self.reset(ended)
        return shaped
