"""Rollouts and the thesis' reliability harness (found-path and collision rates).

The test of thesis section 3.4.4 (table 3.13): ``repeats`` x ``trials`` episodes,
each on a fresh random layout with random start and goal, drawn from the env's
``reset(seed=...)``. Trial ``i`` of repeat ``r`` always uses the env seed
``seeds(seed, r, trials)[i]``, so every policy -- a trained Q-network, a scripted
policy, the A* planner -- is scored on the very same pairs and layouts, and the
numbers do not depend on how many envs run side by side.

Per trial:

* *found* -- the episode ended with ``info["is_success"]`` (for the UAV tasks:
  the goal was reached within the step limit; for other tasks the env's own
  success flag, e.g. ArmReach reaching sigma);
* *collided* -- at least one move was refused for collision (``info["collision"]``);
* *path ratio* (found trials) -- accepted moves / the lattice-optimal number of moves
  (``info["optimal_steps"]`` on the episode's last step, from the env's
  breadth-first search on the same edge graph the step rule uses), i.e. path
  length / A*-optimal length; for ArmReach, ``optimal_steps()``, the same search
  on its joint lattice (:mod:`sim.arm.lattice`).

The report (:class:`EvalReport`, written as JSON) has per-repeat rates and their
means. Policies act on batches: :class:`QPolicy` (greedy on a checkpoint),
:class:`ScriptedPolicy` (a function of the observation) and
:class:`LatticePlannerPolicy` (``"astar"``: the project's grid A* on the occupancy
lattice; ``"optimal"``: the exact shortest path on the step rule's own edges, the
yardstick of the path ratio, so its ratio is 1 by construction).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
import torch

from learning.dqn.networks import ObsNormaliser, QNetwork
from learning.env_ids import make_env
from learning.evaluation.planner_policies import ContinuousPlanner
from learning.evaluation.trial import TrialResult
from learning.experiments import runs
from sim.arm.reliability import evaluate_arm_paths
from sim.arm.scene import ArmScene
from sim.arm.task import ArmReachTask
from sim.flight.reliability import evaluate_paths
from sim.flight.wind import check_wind


class Policy(Protocol):
    """A batched policy; ``slot`` identifies one of the envs run side by side."""

    name: str

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray, info: dict[str, Any]) -> None:
        """A new trial starts in ``slot`` (``env`` is that slot's env)."""

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        """Actions ``(k,)`` for observations ``(k, obs_dim)`` of the envs in ``slots``."""


class QPolicy:
    """Greedy policy of a Q-network: ``argmax_a Q(normalise(obs), a)``."""

    def __init__(self, q_network: QNetwork, normaliser: ObsNormaliser, name: str = "dqn") -> None:
        self.q, self.normalise, self.name = q_network.eval(), normaliser, name

    @classmethod
    def from_checkpoint(cls, path: str) -> tuple[QPolicy, dict[str, Any]]:
        q, normaliser, payload = runs.load_policy_checkpoint(path)
        return cls(q, normaliser), payload

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray, info: dict[str, Any]) -> None:
        pass

    def q_values(self, obs: np.ndarray) -> np.ndarray:
        """``(B, n_actions)`` Q-values of a batch of raw observations."""
        with torch.no_grad():
            return self.q(torch.from_numpy(self.normalise(obs))).numpy()

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        return self.q_values(obs).argmax(axis=1)


class ScriptedPolicy:
    """``fn(obs) -> action`` applied to each observation (tests, baselines)."""

    def __init__(self, fn: Callable[[np.ndarray], int], name: str = "scripted") -> None:
        self.fn, self.name = fn, name

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray, info: dict[str, Any]) -> None:
        pass

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        return np.array([self.fn(o) for o in obs], dtype=np.int64)


@dataclass
class EvalReport:
    """The JSON written by ``mjpath evaluate`` (see the module docstring)."""

    env_id: str
    env_kwargs: dict[str, Any]
    policy: str
    trials: int
    seed: int
    mode: str
    repeats: list[dict[str, float]]
    found_path_rate: float
    collision_rate: float
    found_path_rate_std: float
    collision_rate_std: float
    mean_return: float
    mean_path_ratio: float
    mean_steps: float
    seconds: float
    physics: dict[str, Any] | None = None
    path_ratio_trials: int | None = None  #: the path ratio's trials per repeat (None: all)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def trial_seeds(seed: int, repeat: int, trials: int) -> np.ndarray:
    """The env seeds of repeat ``repeat``: identical for every policy."""
    return np.random.default_rng([seed, repeat]).integers(0, 2**31 - 1, size=trials)


def _position(env: gym.Env, info: Mapping[str, Any]) -> list[float] | None:
    pos = info.get("position", info.get("pos"))
    if pos is None:
        task = getattr(env.unwrapped, "task", None)
        pos = getattr(task, "position", getattr(task, "q", None))  # the arm: joint angles, rad
    return None if pos is None else [float(x) for x in np.asarray(pos).reshape(-1)]


def run_trials(
    env_id: str,
    policy: Policy,
    seeds: np.ndarray,
    *,
    env_kwargs: Mapping[str, Any] | None = None,
    batch: int = 32,
    record_waypoints: bool = False,
    optimal_trials: int | None = None,
) -> list[TrialResult]:
    """Run one greedy episode per seed, ``batch`` envs side by side; results in seed order.

    ``optimal_trials``: only the first that many trials get their lattice optimum (the path
    ratio's yardstick; the others keep nan), for envs where it costs seconds a trial
    (the arm among boxes); None: every trial."""
    if isinstance(policy, ContinuousPlanner):
        env = make_env(env_id, env_kwargs)
        out = [policy.trial(env, int(s)) for s in seeds]
        env.close()
        return out
    envs = [make_env(env_id, env_kwargs) for _ in range(min(batch, len(seeds)))]
    results: list[TrialResult | None] = [None] * len(seeds)
    obs = np.zeros((len(envs), *envs[0].observation_space.shape), np.float32)
    current = np.full(len(envs), -1)  # trial index per slot, -1 idle
    acc: list[TrialResult | None] = [None] * len(envs)
    next_trial = 0

    def start(slot: int) -> None:
        nonlocal next_trial
        if next_trial >= len(seeds):
            current[slot] = -1
            return
        i, next_trial = next_trial, next_trial + 1
        o, info = envs[slot].reset(seed=int(seeds[i]))
        obs[slot], current[slot] = o, i
        acc[slot] = TrialResult(int(seeds[i]), False, False, 0.0, 0, 0, math.nan)
        if record_waypoints:
            acc[slot].waypoints.append(_position(envs[slot], info) or [])
        policy.reset(slot, envs[slot], obs[slot], info)

    for slot in range(len(envs)):
        start(slot)
    while (current >= 0).any():
        slots = np.flatnonzero(current >= 0)
        actions = policy.act(obs[slots], slots)
        for slot, action in zip(slots, actions, strict=True):
            o, r, term, trunc, info = envs[slot].step(int(action))
            t = acc[slot]
            t.ret += float(r)
            t.steps += 1
            refused = bool(info.get("collision", False))
            stayed = refused or bool(info.get("out_of_bounds", False))  # a wall bump is no move
            t.collided |= refused
            t.moves += not stayed
            if record_waypoints and not stayed:
                t.waypoints.append(_position(envs[slot], info) or [])
            obs[slot] = o
            if term or trunc:
                t.found = bool(info.get("is_success", info.get("success", False)))
                if optimal_trials is None or current[slot] < optimal_trials:
                    t.optimal_steps = _optimal(info, envs[slot])
                results[current[slot]] = t
                start(slot)
    for env in envs:
        env.close()
    return results  # type: ignore[return-value]


def _optimal(info: Mapping[str, Any], env: gym.Env) -> float:
    """The lattice-optimal moves of the trial: the UAV envs put them in ``info``, ArmReach
    computes them on demand (``optimal_steps()``)."""
    value = info.get("optimal_steps")
    if value is None and hasattr(env.unwrapped, "optimal_steps"):
        value = env.unwrapped.optimal_steps()
    return float(value) if value is not None and value >= 0 else math.nan


def evaluate(
    env_id: str,
    policy: Policy,
    *,
    trials: int = 1000,
    repeats: int = 3,
    seed: int = 0,
    env_kwargs: Mapping[str, Any] | None = None,
    mode: str = "kinematic",
    batch: int = 32,
    runner: Callable[..., list[TrialResult]] | None = None,
    vehicle: str = "point",
    path_ratio_trials: int | None = None,
    wind: float = 0.0,
) -> EvalReport:
    """The reliability test: ``repeats`` x ``trials`` greedy episodes.

    ``mode="dynamic"`` also flies every found path in MuJoCo dynamics through
    :func:`sim.flight.reliability.evaluate_paths` and adds its figures under ``physics``.
    ``runner`` runs one repeat's trials (default :func:`run_trials`; the batched
    vector-env rollout is :func:`learning.evaluation.batched.run_trials_batched`).
    ``vehicle`` (``"point"`` or ``"quadrotor"``) says what flies them, ``wind`` (m/s) the
    gust intensity they fly in (:mod:`sim.flight.wind`; trial ``i``'s wind seed is ``i``),
    recorded under ``physics``.
    ``path_ratio_trials``: the path ratio over the first that many trials of each repeat
    only (None: all; see :func:`run_trials`), recorded in the report.

    Raises:
        ValueError: bad counts or mode; RuntimeError: dynamic mode on a non-UAV env.
    """
    if trials < 1 or repeats < 1:
        raise ValueError(f"trials and repeats must be >= 1, got {trials}, {repeats}")
    if mode not in ("kinematic", "dynamic"):
        raise ValueError(f"mode must be 'kinematic' or 'dynamic', got {mode!r}")
    if vehicle not in ("point", "quadrotor"):
        raise ValueError(f"vehicle must be 'point' or 'quadrotor', got {vehicle!r}")
    check_wind(wind)
    if wind > 0 and mode != "dynamic":
        raise ValueError("wind: only --mode dynamic flies the paths in the wind")
    if path_ratio_trials is not None and path_ratio_trials < 0:
        raise ValueError(f"path_ratio_trials must be >= 0, got {path_ratio_trials}")
    if vehicle != "point" and mode != "dynamic":
        raise ValueError("vehicle: only --mode dynamic flies a vehicle")
    t0 = time.perf_counter()
    per_repeat, all_trials = [], []
    extra = {} if path_ratio_trials is None else {"optimal_trials": path_ratio_trials}
    for r in range(repeats):
        results = (runner or run_trials)(
            env_id, policy, trial_seeds(seed, r, trials), env_kwargs=env_kwargs, batch=batch,
            record_waypoints=mode == "dynamic", **extra,
        )  # fmt: skip
        all_trials.extend(results)
        per_repeat.append(_summary(results))
    found = [p["found_path_rate"] for p in per_repeat]
    collided = [p["collision_rate"] for p in per_repeat]
    overall = _summary(all_trials)
    physics = None
    if mode == "dynamic":
        physics = _physics(env_id, env_kwargs, all_trials, vehicle, wind)
    return EvalReport(
        env_id=env_id,
        env_kwargs=dict(env_kwargs or {}),
        policy=policy.name,
        trials=trials,
        seed=seed,
        mode=mode,
        repeats=per_repeat,
        found_path_rate=float(np.mean(found)),
        collision_rate=float(np.mean(collided)),
        found_path_rate_std=float(np.std(found)),
        collision_rate_std=float(np.std(collided)),
        mean_return=overall["mean_return"],
        mean_path_ratio=overall["mean_path_ratio"],
        mean_steps=overall["mean_steps"],
        seconds=time.perf_counter() - t0,
        physics=physics,
        path_ratio_trials=path_ratio_trials,
    )


def _summary(results: list[TrialResult]) -> dict[str, float]:
    ratios = [t.moves / t.optimal_steps for t in results if t.found and t.optimal_steps > 0]
    return {
        "found_path_rate": float(np.mean([t.found for t in results])),
        "collision_rate": float(np.mean([t.collided for t in results])),
        "mean_return": float(np.mean([t.ret for t in results])) if results else math.nan,
        "mean_path_ratio": float(np.mean(ratios)) if ratios else math.nan,
        "mean_steps": float(np.mean([t.steps for t in results])),
    }


def _physics(
    env_id: str,
    env_kwargs: Mapping[str, Any] | None,
    results: list[TrialResult],
    vehicle: str = "point",
    wind: float = 0.0,
) -> dict[str, Any]:
    """Fly the found paths: rebuild each trial's scene from its seed (same layout).

    Besides :class:`sim.flight.reliability.PhysicsReliability`'s figures: the vehicle, the mean
    time to goal of the physics-found trials, and for the quadrotor the mean and
    largest max tilt (deg) and the mean fraction of time at thrust saturation.
    """
    env = make_env(env_id, env_kwargs)
    task = getattr(env.unwrapped, "task", None)
    if isinstance(task, ArmReachTask):
        return _arm_physics(env, task, results)
    if not hasattr(task, "scene"):
        raise RuntimeError(
            f"--mode dynamic needs a UavGrid env (with task.scene); {env_id} is not one"
        )
    pairs = []
    for t in results:
        env.reset(seed=t.seed)
        path = np.asarray(t.waypoints, np.float64) if t.found and len(t.waypoints) > 1 else None
        pairs.append((task.scene, path))
    env.close()
    report = evaluate_paths(pairs, vehicle=vehicle, wind=wind)
    out, flown = _flown_figures(report.to_dict(), vehicle)
    out["wind"] = float(wind)
    if flown and "max_tilt_deg" in flown[0]:
        tilt = [s["max_tilt_deg"] for s in flown]
        out["mean_max_tilt_deg"] = float(np.mean(tilt))
        out["max_max_tilt_deg"] = float(np.max(tilt))
        out["mean_saturation_fraction"] = float(np.mean([s["saturation_fraction"] for s in flown]))
        out["max_position_error"] = float(np.max([s["max_position_error"] for s in flown]))
    return out


def _arm_physics(env: gym.Env, task: ArmReachTask, results: list[TrialResult]) -> dict[str, Any]:
    """The arm's physics figures among boxes: each found joint path (the accepted lattice
    moves) executed by the servos among the trial's boxes (:mod:`sim.arm.reliability`)."""
    pairs = []
    for t in results:
        env.reset(seed=t.seed)
        scene = ArmScene(
            task.arm.boxes, tuple(float(v) for v in task.goal), tuple(float(v) for v in task.home),
            sigma=task.config.sigma, delta=task.config.delta,
        )  # fmt: skip
        path = np.asarray(t.waypoints, np.float64) if t.found and len(t.waypoints) > 1 else None
        pairs.append((scene, path))
    env.close()
    return _flown_figures(evaluate_arm_paths(pairs).to_dict(), "arm servos")[0]


def _flown_figures(out: dict[str, Any], vehicle: str) -> tuple[dict[str, Any], list[dict]]:
    """A physics report's dict without its per-flight summaries, plus the vehicle and the mean
    time to goal of the clean flights; and the summaries of the flights flown."""
    flown = [s for s in out.pop("summaries", []) if s is not None]
    clean = [s for s in flown if s["reached_goal"] and not s["collided"]]
    out["vehicle"] = vehicle
    out["mean_time_to_goal"] = (
        float(np.mean([s["time_to_goal"] for s in clean])) if clean else math.nan
    )
    return out, flown
