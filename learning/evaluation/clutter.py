"""The sensing task's scorecard: any policy on held-out clutter layouts, in dynamics.

:func:`evaluate_clutter` runs a policy of :class:`learning.evaluation.harness.Policy`'s
protocol (``reset(slot, env, obs, info)``, ``act(obs, slots)``: a greedy Q-network of
any checkpoint, a baseline of :mod:`learning.evaluation.clutter_baselines`, an imitation
policy) on ``mjpath/UavClutter-v0`` episodes with the env options of one cell of the
table (vehicle, density, wind, ...). Trial ``i`` uses the env seed
``trial_seeds(seed, 0, trials)[i]``, the reliability harness' seeds, so every policy
meets the very same layouts, starts, goals, gusts and sensor noise.

Per trial (:class:`ClutterTrial`):

* *success*: the episode ended at the goal (``info["is_success"]``); *collided*: it
  ended on a real MuJoCo contact; otherwise it timed out;
* *time to goal* (successes): control intervals x ``control_dt`` (s);
* *path ratio* (successes): the flown length (the vehicle centre's polyline sampled at
  every control interval, to the first point within the goal tolerance) over the
  optimum: the shortest 26-connected path (octile costs, no corner cutting:
  :func:`planners.astar.astar`) from the start cell to the goal cell through the cells
  where the vehicle's sphere (radius + ``edge_margin``) is free (``World.occupancy``,
  MuJoCo collision), times the cell. The action set moves along axes only, so the
  setpoint's own lattice optimum is Manhattan and a flying vehicle, lagging its
  setpoint, cuts its corners: the octile path is the fairer yardstick. A ratio may
  still dip below 1, by at most the goal tolerance over the optimum (the flight ends
  within it) plus what a diagonal between cells saves;
* *min clearance*: the least distance from the vehicle's surface (radius
  ``task.vehicle.radius``) to an obstacle, sampled at the start and after every
  control interval by ``mj_geomDistance`` (:meth:`sim.core.world.World.clearance`);
  negative on penetration, 10 m with nothing within 10 m.

:class:`ClutterReport` aggregates them; its ``to_dict`` is the JSON of one table cell.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from learning.env_ids import make_env
from learning.evaluation.harness import Policy, trial_seeds
from planners.astar import astar

ENV_ID = "mjpath/UavClutter-v0"


@dataclass(frozen=True)
class ClutterTrial:
    """One episode's record (lengths in m, times in s)."""

    seed: int
    success: bool
    collided: bool
    steps: int
    time_to_goal: float | None
    flown_length: float
    optimal_length: float
    min_clearance: float

    @property
    def path_ratio(self) -> float | None:
        if not self.success or self.optimal_length <= 0:
            return None
        return self.flown_length / self.optimal_length


@dataclass
class ClutterReport:
    """A policy on one cell's ``trials`` layouts."""

    policy: str
    env_kwargs: dict[str, Any]
    trials: list[ClutterTrial] = field(default_factory=list)
    seconds: float = 0.0

    def _mean(self, values: list[float]) -> float:
        return float(np.mean(values)) if values else math.nan

    @property
    def success_rate(self) -> float:
        return self._mean([float(t.success) for t in self.trials])

    @property
    def collision_rate(self) -> float:
        return self._mean([float(t.collided) for t in self.trials])

    @property
    def timeout_rate(self) -> float:
        return self._mean([float(not (t.success or t.collided)) for t in self.trials])

    @property
    def mean_time_to_goal(self) -> float:
        return self._mean([t.time_to_goal for t in self.trials if t.time_to_goal is not None])

    @property
    def mean_path_ratio(self) -> float:
        return self._mean([t.path_ratio for t in self.trials if t.path_ratio is not None])

    @property
    def mean_min_clearance(self) -> float:
        return self._mean([t.min_clearance for t in self.trials])

    def summary(self) -> dict[str, Any]:
        """The cell's figures (rates in [0, 1]); NaN where no trial qualifies."""
        return {
            "policy": self.policy, "trials": len(self.trials),
            "success_rate": self.success_rate, "collision_rate": self.collision_rate,
            "timeout_rate": self.timeout_rate, "mean_time_to_goal_s": self.mean_time_to_goal,
            "mean_path_ratio": self.mean_path_ratio,
            "mean_min_clearance_m": self.mean_min_clearance, "seconds": self.seconds,
        }  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        return {**self.summary(), "env_kwargs": dict(self.env_kwargs),
                "per_trial": [asdict(t) for t in self.trials]}  # fmt: skip


def optimal_length(task: Any) -> float:
    """The path ratio's yardstick (m, see the module docstring) from the setpoint's cell
    to the goal's; NaN when unreachable (never, by the layout rules)."""
    plan = astar(task.world.occupancy(), task.setpoint_index, task.goal_index, connectivity=26)
    return float(plan.cost) * task.cell if plan.success else math.nan


def surface_clearance(task: Any) -> float:
    """Distance (m) from the vehicle's surface to the nearest obstacle, by MuJoCo.

    The task's World probes with the vehicle radius plus ``edge_margin``, so the margin
    is added back."""
    return task.world.clearance(task.position) + task.cfg.edge_margin


def run_trial(env: Any, policy: Policy, seed: int) -> ClutterTrial:
    """One episode of ``policy`` (slot 0) on the layout of env seed ``seed``."""
    obs, info = env.reset(seed=int(seed))
    task = env.unwrapped.task
    policy.reset(0, env, obs, info)
    optimum = optimal_length(task)
    last = np.array(task.position, dtype=float)
    flown, clearance, steps, slot = 0.0, surface_clearance(task), 0, np.zeros(1, np.int64)
    while True:
        action = int(policy.act(obs[None, :], slot)[0])
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        here = np.array(task.position, dtype=float)
        flown += float(np.linalg.norm(here - last))
        last = here
        clearance = min(clearance, surface_clearance(task))
        if terminated or truncated:
            break
    success = bool(info.get("is_success", False))
    return ClutterTrial(
        seed=int(seed), success=success, collided=bool(info.get("collided", False)),
        steps=steps, time_to_goal=steps * task.cfg.control_dt if success else None,
        flown_length=flown, optimal_length=optimum, min_clearance=float(clearance),
    )  # fmt: skip


def evaluate_clutter(
    policy: Policy,
    env_kwargs: Mapping[str, Any] | None = None,
    trials: int = 1000,
    seed: int = 2024,
) -> ClutterReport:
    """``policy`` on ``trials`` held-out layouts of the cell ``env_kwargs`` (see the module)."""
    kwargs = dict(env_kwargs or {})
    env = make_env(ENV_ID, kwargs)
    report = ClutterReport(getattr(policy, "name", type(policy).__name__), kwargs)
    t0 = time.perf_counter()
    try:
        for s in trial_seeds(seed, 0, trials):
            report.trials.append(run_trial(env, policy, int(s)))
    finally:
        env.close()
    report.seconds = time.perf_counter() - t0
    return report


class StraightToGoal:
    """The blind baseline: each interval, the setpoint move that most reduces the goal
    offset (obs 0-2, the yaw frame, which is the world frame at yaw 0), rays ignored.
    It shows the task needs sensing: it crashes in clutter and succeeds without it."""

    name = "straight"
    #: action of the largest positive / negative offset along x, y, z (thesis order)
    _PLUS, _MINUS = np.array([4, 2, 0]), np.array([5, 3, 1])

    def reset(self, slot: int, env: Any, obs: np.ndarray, info: dict[str, Any]) -> None:
        pass

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        offset = obs[:, 0:3] - obs[:, 6:9]  # the goal seen from the setpoint
        axis = np.abs(offset).argmax(axis=1)
        sign = offset[np.arange(len(obs)), axis] > 0
        return np.where(sign, self._PLUS[axis], self._MINUS[axis])
