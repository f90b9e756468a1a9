"""UAV imitation data: the exact lattice expert, training seeds, datasets and rollouts.

See :mod:`learning.imitation.uav.train` for the pipeline.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from torch import nn

from learning.env_ids import make_env
from learning.evaluation.harness import trial_seeds
from learning.imitation.uav.policy import (
    D4_KWARGS,
    ENV_ID,
    OBS_DIM,
    UavFeatures,
    UavImitationPolicy,
)
from sim.core import lattice_graph
from sim.uav.planning import optimal_thesis_actions as optimal_actions  # the expert's label set
from sim.uav.planning import thesis_action_towards

# ----------------------------------------------------------------------------- expert


class LatticeExpert:
    """The exact lattice expert of one episode (``task``: a ``UavGridTask`` after reset)."""

    def __init__(self, task: Any) -> None:
        self.task = task
        self.dist = lattice_graph.distance_field(task.plus, tuple(task.goal_index))

    def label(self) -> int:
        """The expert's action from the task's current waypoint (not at the goal)."""
        action = thesis_action_towards(self.task.plus, self.dist, tuple(self.task.index))
        if action is None:
            raise RuntimeError("the lattice expert has no move (at the goal or unreachable)")
        return action

    def optimal(self) -> np.ndarray:
        return optimal_actions(self.task.plus, self.dist, tuple(self.task.index))


# ----------------------------------------------------------------------------- data


def training_seeds(n: int, stream: int, eval_seed: int = 0, eval_trials: int = 1000) -> np.ndarray:
    """``n`` env seeds of stream ``stream``, none of them an evaluation trial's seed."""
    held_out = np.concatenate([trial_seeds(eval_seed, r, eval_trials) for r in range(3)])
    rng = np.random.default_rng([7919, stream])
    seeds = rng.integers(0, 2**31 - 1, size=n + len(held_out) + 16)
    seeds = seeds[~np.isin(seeds, held_out)]
    _, first = np.unique(seeds, return_index=True)
    return seeds[np.sort(first)][:n]


@dataclass
class UavDataset:
    """Expert-labelled samples: ``X (N, F)`` float32, ``y (N,)`` int8, ``optimal (N, 6)``
    bool, ``episode (N,)`` int64 index into ``seeds``."""

    X: np.ndarray
    y: np.ndarray
    optimal: np.ndarray
    episode: np.ndarray
    seeds: np.ndarray
    features: UavFeatures

    def __len__(self) -> int:
        return len(self.y)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.X, self.y, self.optimal

    def concat(self, other: UavDataset) -> UavDataset:
        """Both sets, duplicate (scene, features) rows dropped (loops repeat states)."""
        X = np.concatenate([self.X, other.X])
        episode = np.concatenate([self.episode, other.episode + len(self.seeds)])
        key = np.ascontiguousarray(np.concatenate([episode[:, None].astype(np.float32), X], 1))
        _, first = np.unique(key.view(np.void(key.shape[1] * 4)), return_index=True)
        keep = np.sort(first)
        return UavDataset(
            X[keep],
            np.concatenate([self.y, other.y])[keep],
            np.concatenate([self.optimal, other.optimal])[keep],
            episode[keep],
            np.concatenate([self.seeds, other.seeds]),
            self.features,
        )


@dataclass
class EpisodeStats:
    """Per-episode outcomes ``(M,)``: success, steps, accepted moves, refused moves
    (obstacle collisions + out of bounds), obstacle collisions, lattice-optimal moves,
    fraction of the executed actions that were optimal from where they were taken."""

    success: np.ndarray
    steps: np.ndarray
    moves: np.ndarray
    refused: np.ndarray
    collisions: np.ndarray
    optimal_steps: np.ndarray
    on_policy_optimal: np.ndarray
    seconds: float = 0.0
    decision_s: list[float] = field(default_factory=list)

    def summary(self) -> dict[str, float | None]:
        ok = self.success
        eff = self.optimal_steps[ok] / np.maximum(self.moves[ok], 1)
        spl = np.where(ok, self.optimal_steps / np.maximum(self.moves, self.optimal_steps), 0)
        return {
            "episodes": len(ok),
            "success_rate": float(ok.mean()),
            "path_efficiency": float(eff.mean()) if ok.any() else None,
            "spl": float(spl.mean()),
            "refused_per_episode": float(self.refused.mean()),
            "collisions_per_episode": float(self.collisions.mean()),
            "collision_episode_rate": float((self.collisions > 0).mean()),
            "on_policy_optimal_acc": float(
                np.sum(self.on_policy_optimal * self.steps) / max(self.steps.sum(), 1)
            ),
            "mean_steps": float(self.steps.mean()),
            # learning.evaluation.harness's keys, for one table with the DQN and A*
            "found_path_rate": float(ok.mean()),
            "collision_rate": float((self.collisions > 0).mean()),
            "mean_path_ratio": float(np.mean(1.0 / eff)) if ok.any() else None,
        }


def collect(
    seeds: np.ndarray,
    policy: UavImitationPolicy | None,
    features: UavFeatures,
    *,
    beta: float,
    rng: np.random.Generator,
    env_kwargs: dict | None = None,
    env_id: str = ENV_ID,
    batch: int = 32,
    label: bool = True,
    random_ties: bool = True,
) -> tuple[UavDataset | None, EpisodeStats]:
    """One episode per seed, ``batch`` envs side by side; the executed action is the
    expert's with probability ``beta`` (per step), else the learner's.

    The label ``y`` is the expert's first optimal action in action order
    (``thesis_action_towards``); with ``random_ties`` the expert *executes* a random
    optimal action. Why: the first-in-order expert does all its z moves, then y,
    then x, so its own past moves predict its next one ("after forward, never up"),
    a shortcut that a learner with action history copies and that fails as soon
    as its own past differs (measured: 14 % success with history on D4).

    ``policy`` None means pure expert (``beta`` must be 1). With ``label`` every
    visited state is returned with the expert's label and optimal set.
    """
    if policy is None and beta < 1:
        raise ValueError("collect without a learner needs beta = 1")
    kwargs = dict(D4_KWARGS if env_kwargs is None else env_kwargs)
    envs = [make_env(env_id, kwargs) for _ in range(min(batch, len(seeds)))]
    holder = policy or UavImitationPolicy(_NullNet(features), mask_blocked=False)
    n = len(seeds)
    succ, steps, moves = np.zeros(n, bool), np.zeros(n, np.int64), np.zeros(n, np.int64)
    refused, colls = np.zeros(n, np.int64), np.zeros(n, np.int64)
    opt_steps, good = np.zeros(n, np.int64), np.zeros(n, np.int64)
    xs, ys, opts, eps = [], [], [], []
    obs = np.zeros((len(envs), OBS_DIM), np.float32)
    current = np.full(len(envs), -1)
    experts: list[LatticeExpert | None] = [None] * len(envs)
    nxt = 0
    t0 = time.perf_counter()

    def start(slot: int) -> None:
        nonlocal nxt
        if nxt >= n:
            current[slot] = -1
            return
        o, info = envs[slot].reset(seed=int(seeds[nxt]))
        obs[slot], current[slot] = o, nxt
        nxt += 1
        holder.reset(slot, envs[slot], o, info)
        experts[slot] = LatticeExpert(envs[slot].unwrapped.task)

    for slot in range(len(envs)):
        start(slot)
    while (current >= 0).any():
        slots = np.flatnonzero(current >= 0)
        X = holder.observe(obs[slots], slots)
        label_a = np.array([experts[s].label() for s in slots])
        optimal = np.stack([experts[s].optimal() for s in slots])
        expert_a = label_a
        if random_ties:  # the expert's executed move: any optimal one, at random
            pick = rng.random(optimal.shape) * optimal
            expert_a = np.where(optimal.any(axis=1), pick.argmax(axis=1), expert_a)
        if policy is None:
            actions = expert_a
        else:
            learner = policy.greedy(X, obs[slots], slots)
            actions = np.where(rng.random(len(slots)) < beta, expert_a, learner)
        holder.commit(slots, actions)
        if label:
            xs.append(X)
            ys.append(label_a)
            opts.append(optimal)
            eps.append(current[slots].copy())
        for s, a, ok in zip(slots, actions, optimal[np.arange(len(slots)), actions], strict=True):
            o, _, term, trunc, info = envs[s].step(int(a))
            i = current[s]
            steps[i] += 1
            good[i] += ok
            refused[i] += info["collision"] or info["out_of_bounds"]
            obs[s] = o
            if term or trunc:
                task = envs[s].unwrapped.task
                succ[i], moves[i], colls[i] = term, task.moves, task.collisions
                opt_steps[i] = info["optimal_steps"]
                start(s)
    for env in envs:
        env.close()
    stats = EpisodeStats(
        succ, steps, moves, refused, colls, opt_steps, good / np.maximum(steps, 1),
        time.perf_counter() - t0,
    )  # fmt: skip
    if not label:
        return None, stats
    data = UavDataset(
        np.concatenate(xs),
        np.concatenate(ys).astype(np.int8),
        np.concatenate(opts),
        np.concatenate(eps).astype(np.int64),
        np.asarray(seeds),
        features,
    )
    return data, stats


class _NullNet(nn.Module):
    """Stands in for a net when only the expert acts (features, no decisions)."""

    def __init__(self, features: UavFeatures) -> None:
        super().__init__()
        self.features = features
