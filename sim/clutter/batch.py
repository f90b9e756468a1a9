"""The clutter task batched: N worlds, no Python per physics substep.

:class:`ClutterBatch` keeps N :class:`sim.clutter.task.ClutterTask` (one model and data
per world: the mass and thrust errors are per-world model values) and N generators.
A step moves each setpoint (NumPy-cheap, per env), runs every world's ``substeps``
physics steps, then reads each world's rays (one ``mj_multiRay`` per world) and
applies the rules. The physics runs one of two ways, with the same numbers:

* one compiled call per world (``Vehicle.fly``: ``mj_step`` and, for the quadrotor,
  its SE(3) law in one numba loop, :mod:`sim.clutter.kernels`): the default, and the
  quadrotor's only way;
* for the point mass with ``threads > 1`` (or where MuJoCo's library is not found for
  the compiled call), one :func:`mujoco.rollout.rollout` over the list of models on
  that many threads -- its PD, drag and contact sensor are MuJoCo's own.

Seeds: world i's generator is ``np.random.default_rng(seed + i)``, as
``gymnasium.vector.SyncVectorEnv`` seeds env i of :class:`sim.envs.uav_clutter.UavClutterEnv`.
Autoreset is same-step: a world whose episode ends is reset in that step; its last
observation is in :attr:`final_obs` (rows where :attr:`ended`).
"""

from __future__ import annotations

import time

import mujoco
import numpy as np
from mujoco import rollout

from sim.clutter.config import ClutterConfig
from sim.clutter.task import ClutterTask
from sim.clutter.vehicles import CONTROL_SPEC, PointMass
from sim.core.mjnative import MJ_STEP
from sim.core.mjutil import raise_on_warnings


class ClutterBatch:
    """N clutter worlds with batched physics (module docstring).

    Args:
        config: the task's options (every world the same).
        n: number of worlds.
        threads: MuJoCo rollout threads for the point mass (1: the calling thread only,
            one compiled call per world).
    """

    def __init__(self, config: ClutterConfig, n: int, threads: int = 1) -> None:
        if n < 1:
            raise ValueError(f"num_envs: must be >= 1, got {n}")
        if threads < 1:
            raise ValueError(f"threads: must be >= 1, got {threads}")
        self.cfg = config
        self.n = n
        self.tasks = [ClutterTask(config) for _ in range(n)]
        self.rngs = [np.random.default_rng(i) for i in range(n)]
        point = isinstance(self.tasks[0].vehicle, PointMass)
        self.batched = point and (threads > 1 or MJ_STEP is None)  #: one rollout for all
        self.obs_size = self.tasks[0].obs_size
        self.obs = np.zeros((n, self.obs_size), np.float32)
        self.final_obs = np.zeros((n, self.obs_size), np.float32)
        self.reward = np.zeros(n)
        self.terminated = np.zeros(n, bool)
        self.truncated = np.zeros(n, bool)
        self.collided = np.zeros(n, bool)
        self.success = np.zeros(n, bool)
        self.progress = np.zeros(n)  # the reward terms, as the single env's info
        self.step_cost = np.zeros(n)
        self.collision = np.zeros(n)
        self.goal = np.zeros(n)
        self.reset_seconds = 0.0  # CPU seconds spent in autoresets (benchmarks)
        # the arrays in StepResult's field order
        self._columns = (
            self.reward, self.terminated, self.truncated, self.collided, self.success,
            self.progress, self.step_cost, self.collision, self.goal,
        )  # fmt: skip
        if self.batched:
            vehicles = [t.vehicle for t in self.tasks]
            self._models = [v.model for v in vehicles]
            self._datas = [mujoco.MjData(self._models[0]) for _ in range(threads)]
            nstate = vehicles[0].state.shape[1]
            ncontrol = vehicles[0].control.shape[2]
            s = config.substeps
            self._state0 = np.zeros((n, nstate))
            self._control = np.zeros((n, s, ncontrol))
            self._states = np.zeros((n, s, nstate))
            self._sensordata = np.zeros((n, s, self._models[0].nsensordata))
            self._hit_adr = int(self._models[0].sensor("hit").adr[0])

    @property
    def ended(self) -> np.ndarray:
        """``(N,)`` bool: the worlds whose episode ended in the last step."""
        return self.terminated | self.truncated

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Reset every world (``seed + i`` each when given); returns ``(N, obs)`` float32."""
        if seed is not None:
            self.rngs = [np.random.default_rng(seed + i) for i in range(self.n)]
        for i, task in enumerate(self.tasks):
            self.obs[i] = task.reset(self.rngs[i])
        return self.obs.copy()

    def step(self, actions: np.ndarray) -> np.ndarray:
        """One interval in every world; returns the ``(N, obs)`` observations (after autoreset).

        Rewards and flags are in :attr:`reward`, :attr:`terminated`, :attr:`truncated`,
        :attr:`collided`, :attr:`success`.
        """
        actions = np.asarray(actions).reshape(self.n)
        if self.batched:
            hits = self._fly_batched(actions)
        else:
            hits = None
        results = []
        for i, task in enumerate(self.tasks):
            if hits is None:
                obs, r = task.step(int(actions[i]))
                self.obs[i] = obs
            else:
                r = task.observation_after(hits[i], out=self.obs[i])[1]
            results.append(r)
        # one column at a time: N numpy scalar writes per field would cost more
        columns = list(zip(*results, strict=True))
        for array, column in zip(self._columns, columns, strict=True):
            array[:] = column
        for i in np.flatnonzero(self.terminated | self.truncated):
            self.final_obs[i] = self.obs[i]
            t0 = time.process_time()
            self.obs[i] = self.tasks[i].reset(self.rngs[i])
            self.reset_seconds += time.process_time() - t0
        return self.obs.copy()

    def _fly_batched(self, actions: np.ndarray) -> list[bool]:
        control0 = self._control[:, 0]
        for i, task in enumerate(self.tasks):
            setpoint = task.move_setpoint(int(actions[i]))
            task.vehicle.prepare_into(setpoint, task.wrench(), self._state0[i], control0[i])
        self._control[:, 1:] = control0[:, None]  # held over the interval
        rollout.rollout(
            self._models,
            self._datas,
            self._state0,
            self._control,
            control_spec=CONTROL_SPEC,
            nstep=self.cfg.substeps,
            state=self._states,
            sensordata=self._sensordata,
            skip_checks=True,
        )
        final = self._states[:, -1]
        for data in self._datas:  # the threads' scratch data: a warning is some world's
            if data.warning.number.any():
                raise_on_warnings(data, "clutter point mass, a batched world")
        hit_adr = self._hit_adr
        touched = self._sensordata[:, :, hit_adr].max(axis=1) > 0
        hits = [False] * self.n
        for i, task in enumerate(self.tasks):
            task.vehicle.settle(final[i])
            if touched[i]:
                hits[i] = task.vehicle.contact_in(self._sensordata[i])
        return hits
