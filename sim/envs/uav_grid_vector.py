"""``gymnasium.vector.VectorEnv`` of the UavGrid task: N agents stepped in one numba call.

``gymnasium.make_vec("mjpath/UavGrid-D4-v0", num_envs=N, vectorization_mode="vector_entry_point")``
(any UavGrid id, with the single env's keyword arguments) returns a
:class:`UavGridVectorEnv`. It behaves like ``SyncVectorEnv`` over N
:class:`sim.envs.uav_grid.UavGridEnv` (the spec: actions, observations, reward,
``info``, episode end, ``layout_episodes``) reset with the same seeds -- same
observations, rewards, flags and ``info`` keys, bit for bit
(``tests/test_uav_grid_vector.py``) -- but a step is one call of
:func:`sim.uav.batch.step_batch` over N per-env edge tables instead of N
Python steps.

What it keeps per env: its layout's forward edge table and refused-move table,
waypoint, goal, obstacle parameters and counters; each env's seeded stream of episodes
is a :class:`sim.uav.layout_pool.LayoutPool`. Resets follow the single env's own rules
(:func:`sim.core.layouts.draw_obstacles`, :func:`~sim.core.layouts.draw_endpoints`,
:func:`sim.uav.task.keeps_layout`, the same generator per env, seeded exactly as
``UavGridEnv.reset(seed=)`` seeds ``np_random``), but not one env at a time: the pool
draws every env's episodes a few ahead and tables the new layouts together, up to 30
per ``mj_collision`` (:class:`sim.core.lattice_batch.LatticeBatch`, MuJoCo's answers
entry for entry). The seed-to-layout mapping is the single env's, so episodes are
those of ``SyncVectorEnv`` over :class:`UavGridEnv`; ``np_random`` gives each env's
generator as the single env would hold it (not the one running ahead).

Seeds (as ``SyncVectorEnv``): ``reset(seed=s)`` seeds env i with ``s + i``; a list
seeds env by env (None: keep that env's generator); ``options={"reset_mask": m}``
resets only the envs where the bool array ``m`` is True. Autoresets are unseeded.

Autoreset (gymnasium 1.x, https://farama.org/Vector-Autoreset-Mode;
``metadata["autoreset_mode"]``), argument ``autoreset_mode``:

* ``next_step`` (default, as ``SyncVectorEnv``): the step after an episode ends
  resets that env and ignores its action (reward 0, not terminated nor truncated,
  reset ``info`` keys only).
* ``same_step``: an ending env is reset in the same step; its last observation and
  step ``info`` are in ``info["final_obs"]`` / ``info["final_info"]`` (masks
  ``_final_obs`` / ``_final_info``), the returned observation starts the next episode.
* ``disabled``: no autoreset; reset ended envs with ``reset(options={"reset_mask": m})``.

``info`` follows gymnasium's vector convention: a dict of ``(N,)`` arrays with a
bool mask ``_key`` of the envs that reported ``key``; ``optimal_steps`` and
``optimal_length`` only where an episode ended (built by :mod:`sim.envs.uav_grid_vector_info`).

Per-env task state for training-side code (read-only; e.g. a geodesic shaper as in
:mod:`learning.dqn.shaping`): ``edge_tables`` ``(N, nx, ny, nz, 3)`` (``task.plus``),
``waypoint_index``, ``start_index``, ``goal_index`` and ``step_end_index`` (the waypoint
each episode ended on, before a same-step autoreset), int64 ``(N, 3)``;
``reset_seconds`` (time spent in resets, for benchmarks).

Not supported (clear ``ValueError``): ``mode="dynamic"``, ``obs_mode="sensor"``
(``UavSensor-v0``: its rays are per-env MuJoCo calls), ``options["scene"]`` and
rendering. Use :class:`UavGridEnv` for those.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from sim.core.layouts import Layout
from sim.envs.uav_grid import UavGridEnv
from sim.envs.uav_grid_vector_info import add_optimal, merge_reset_info, only, step_info
from sim.uav import batch as kernel
from sim.uav.config import ObsMode, StepMode, UavGridConfig
from sim.uav.layout_pool import LayoutPool


class UavGridVectorEnv(VectorEnv):
    """N UavGrid envs in one (the module docstring above is the spec).

    Args:
        num_envs: N, the agents stepped together.
        preset, config, overrides: as :class:`UavGridEnv` (e.g. ``delta=0.1``,
            ``layout_episodes=4``).
        autoreset_mode: ``next_step``, ``same_step`` or ``disabled`` (or the enum).
        render_mode: must be None.

    Version History:
        v0: first version (the D4 speed work): D1-D4 and T1, kinematic, thesis and relative
        observations; bit-identical to ``SyncVectorEnv`` over :class:`UavGridEnv`.
        v0 (resets at the speed of steps): new layouts from the bulk-built pool; episodes,
        observations and ``info`` unchanged (the same mapping from seeds).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": [], "autoreset_mode": None}

    def __init__(
        self,
        num_envs: int,
        preset: str = "D4",
        config: UavGridConfig | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs: must be an integer >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError(f"render_mode: the vector env does not render, got {render_mode!r}")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            mode = None
        if mode is None:
            names = {m.name.lower(): m for m in AutoresetMode}
            mode = names.get(str(autoreset_mode).lower())
        if mode is None:
            raise ValueError(
                f"autoreset_mode: expected one of {sorted(m.name.lower() for m in AutoresetMode)}, "
                f"got {autoreset_mode!r}"
            )
        # the single env validates every argument and owns the World all resets share
        self._single = UavGridEnv(preset, config=config, **overrides)
        cfg = self.config = self._single.config
        if cfg.mode is not StepMode.KINEMATIC:
            raise ValueError("mode: the vector env steps kinematic moves only; use UavGridEnv")
        if cfg.obs_mode is ObsMode.SENSOR:
            raise ValueError("obs_mode: 'sensor' is not batched; use UavGridEnv / UavSensor-v0")
        self.num_envs = n = int(num_envs)
        self.autoreset_mode = mode
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.render_mode = None
        self.single_observation_space = self._single.observation_space
        self.single_action_space = self._single.action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self._world = self._single.task.world
        shape = self._world.lattice.shape
        n_boxes, n_cylinders = {
            Layout.EMPTY: (0, 0),
            Layout.D3: (1, 0),
            Layout.D4: (0, cfg.n_cylinders),
        }[cfg.layout]
        self._params, self._flags = kernel.kernel_constants(cfg)
        self._plus = np.zeros((n, *shape, 3), bool)
        self._blocked = np.zeros((n, *(shape if cfg.observe_blocked else (1, 1, 1)), 6), bool)
        self._boxes = np.zeros((n, n_boxes, 2, 3))
        self._cylinders = np.zeros((n, n_cylinders, 3))
        self._state = np.zeros((n, kernel.STATE_COLUMNS), np.int64)
        self._state[:, kernel.S_PENDING] = 1  # nothing to step before the first reset
        self._goal = np.zeros((n, 3))
        self._distance = np.zeros(n)
        # each env's episode's fewest moves, searched when the pool drew it
        # (sim.uav.layout_pool.Episode.optimal; UavGridTask.optimal_steps)
        self._optimal = np.zeros(n, np.int64)
        #: every env's seeded stream of episodes; new layouts are built ahead, in bulk
        self._pool = LayoutPool(cfg, self._world.lattice, n)
        self._obs = np.zeros((n, *self.single_observation_space.shape), np.float32)
        self._ready = False  # every env reset at least once
        self._n_pending = 0  # envs whose episode ended in the last step
        self._end_index = np.zeros((n, 3), np.int64)  # waypoints of same-step autoresets
        self._ended_at: np.ndarray | None = None
        #: seconds spent in (auto)resets so far; what mjpath/benchmarks/vector_env.py splits off
        self.reset_seconds = 0.0

    # -- per-env state ---------------------------------------------------------------
    @property
    def np_random(self) -> tuple[np.random.Generator | None, ...]:
        """Each env's generator (None before its first reset), as ``SyncVectorEnv``."""
        return tuple(self._pool.generator(e) for e in range(self.num_envs))

    @property
    def edge_tables(self) -> np.ndarray:
        """Each env's forward edge table, bool ``(N, nx, ny, nz, 3)`` (read-only view): the
        single env's ``task.plus``, e.g. for a training-side geodesic shaper."""
        view = self._plus.view()
        view.flags.writeable = False
        return view

    def _state_view(self, column: int) -> np.ndarray:
        view = self._state[:, column : column + 3].view()
        view.flags.writeable = False
        return view

    @property
    def waypoint_index(self) -> np.ndarray:
        """Each env's current waypoint index, int64 ``(N, 3)`` (the single env's ``task.index``)."""
        return self._state_view(kernel.S_INDEX)

    @property
    def goal_index(self) -> np.ndarray:
        """Each env's goal waypoint index, int64 ``(N, 3)`` (``task.goal_index``)."""
        return self._state_view(kernel.S_GOAL)

    @property
    def start_index(self) -> np.ndarray:
        """Each env's episode start index, int64 ``(N, 3)`` (``task.start_index``)."""
        return self._state_view(kernel.S_START)

    @property
    def step_end_index(self) -> np.ndarray:
        """Each env's waypoint index at the end of the last ``step`` (int64 ``(N, 3)``),
        before any same-step autoreset: for an env reset in that step, the waypoint its
        episode ended on (which ``waypoint_index`` no longer shows)."""
        out = self._state[:, kernel.S_INDEX : kernel.S_INDEX + 3].copy()
        if self._ended_at is not None:
            out[self._ended_at] = self._end_index[self._ended_at]
        return out

    def _reset_envs(self, envs: np.ndarray, seeds: Sequence[int | None] | None = None) -> None:
        """The next episode of each env where ``envs`` is True, by
        :meth:`sim.uav.task.UavGridTask.reset`'s rules (drawn by the pool, in bulk)."""
        t0 = time.perf_counter()
        index = np.flatnonzero(envs)
        if not len(index):
            return
        pool, observe_blocked = self._pool, self.config.observe_blocked
        envs_list = index.tolist()
        if seeds is not None or not self._ready:
            for e in envs_list:
                seed = None if seeds is None else seeds[e]
                if seed is not None or not pool.seeded(e):
                    pool.seed(e, seed)
        episodes = pool.take(envs_list)
        for e, episode in zip(envs_list, episodes, strict=True):
            if episode.obstacles is not None:  # a new layout
                self._plus[e] = episode.plus
                if observe_blocked:
                    self._blocked[e] = episode.blocked
                self._boxes[e] = episode.boxes
                self._cylinders[e] = episode.cylinders
        # the new state rows (start twice: waypoint and start; goal; zero counters), goals,
        # optimal lengths and observations, in one call
        kernel.start_episodes(
            index, np.array([ep.cells for ep in episodes]),
            np.array([ep.goal for ep in episodes]), np.array([ep.optimal for ep in episodes]),
            self._state, self._goal, self._optimal, self._boxes, self._cylinders,
            self._blocked, self._params, self._flags, self._obs, self._distance,
        )  # fmt: skip
        self.reset_seconds += time.perf_counter() - t0

    # -- gymnasium API ---------------------------------------------------------------
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        n = self.num_envs
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise ValueError(
                f"options: only 'reset_mask' is supported, got {sorted(options)} "
                "(a given scene needs UavGridEnv)"
            )
        if mask is None:
            mask = np.ones(n, bool)
        elif (
            not isinstance(mask, np.ndarray)
            or mask.dtype != np.bool_
            or mask.shape != (n,)
            or not mask.any()
        ):
            raise ValueError(f"options['reset_mask']: expected a bool array ({n},) with a True")
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed: a list needs {n} entries (num_envs), got {len(seeds)}")
        self._reset_envs(mask, seeds)
        self._ready = all(self._pool.seeded(e) for e in range(n))
        self._n_pending = int(self._state[:, kernel.S_PENDING].sum())
        info: dict[str, Any] = {}
        merge_reset_info(info, mask, self._distance)
        return self._obs.copy(), info

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        n = self.num_envs
        actions = np.asarray(actions)
        if actions.shape != (n,) or actions.dtype.kind not in "iu":
            raise ValueError(f"actions: expected {n} integers, got {actions!r}")
        if not self._ready:
            raise RuntimeError("step() before reset(): call reset() first")
        # envs whose episode ended last step (next_step: reset due now)
        pending = self._state[:, kernel.S_PENDING] != 0 if self._n_pending else None
        if self.autoreset_mode is AutoresetMode.DISABLED and pending is not None:
            raise RuntimeError(
                f"autoreset_mode disabled: envs {np.flatnonzero(pending).tolist()} ended; "
                "reset them with options={'reset_mask': ...} first"
            )
        out_f = np.empty((8, n))
        out_b = np.empty((5, n), bool)
        collisions = np.empty(n, np.int64)
        n_ended = kernel.step_batch(
            actions.astype(np.int64, copy=False), self._state, self._distance, self._goal,
            self._plus, self._blocked, self._boxes, self._cylinders, self._params, self._flags,
            self._obs, out_f, out_b, collisions,
        )  # fmt: skip
        if n_ended < 0:
            raise ValueError(f"actions: expected 0..5, got {actions!r}")
        self._n_pending = n_ended
        terminated, truncated = out_b[kernel.B_TERMINATED], out_b[kernel.B_TRUNCATED]
        # rows of this step's fresh blocks, and no info key shares a row with them
        reward = out_f[kernel.O_REWARD]
        ended = (terminated | truncated) if n_ended else None
        if self.autoreset_mode is AutoresetMode.SAME_STEP:
            if ended is None:
                info = step_info(out_f, out_b, collisions, None)
            else:
                info = step_info(*only(out_f, out_b, collisions, ~ended), ~ended)
                final_obs = np.full(n, None, dtype=object)
                for e in np.flatnonzero(ended):
                    final_obs[e] = self._obs[e].copy()
                final_info = step_info(*only(out_f, out_b, collisions, ended), ended)
                add_optimal(final_info, ended, self._optimal, self.config.delta)
                info.update(final_obs=final_obs, _final_obs=ended.copy())
                info.update(final_info=final_info, _final_info=ended.copy())
            resetting = ended
        else:
            info = step_info(out_f, out_b, collisions, None if pending is None else ~pending)
            if ended is not None:
                add_optimal(info, ended, self._optimal, self.config.delta)
            resetting = pending
        self._ended_at = resetting if self.autoreset_mode is AutoresetMode.SAME_STEP else None
        if resetting is not None:
            if self._ended_at is not None:
                self._end_index[resetting] = self._state[
                    resetting, kernel.S_INDEX : kernel.S_INDEX + 3
                ]
            self._reset_envs(resetting)
            merge_reset_info(info, resetting, self._distance)
        if self.autoreset_mode is AutoresetMode.SAME_STEP:
            self._n_pending = 0
        return self._obs.copy(), reward, terminated, truncated, info

    def close_extras(self, **kwargs: Any) -> None:
        self._single.close()


# gymnasium's habit: help(env) shows the spec
UavGridVectorEnv.__doc__ = f"{__doc__}\n{UavGridVectorEnv.__doc__}"
