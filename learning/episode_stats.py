"""The running statistics of N envs' current episodes, as the learners log them.

Every collector (:mod:`learning.dqn.collector`'s list and vector ones, PQN's
:class:`learning.pqn.envs.VecSource`) keeps, per env, the return, length, whether the
goal was reached and the colliding steps of the episode under way, and hands each
finished episode on as ``(env, return, length, success, collisions)``, the tuple the
training loops turn into ``metrics.csv`` rows and TensorBoard points. The return adds
float64 per step, the list's ``+= r`` and the vector's array add alike, so both
collectors give the same floats.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: one finished episode: (env, return, length, success, collisions)
Finished = tuple[int, float, int, int, int]


def step_info(info: dict[str, Any], key: str, ended: np.ndarray, dtype: type) -> np.ndarray:
    """A step ``info`` key of every env of a same-step-autoreset vector step, as ``dtype``.

    An ended env's value is in ``final_info`` (the top level holds its reset info, or lacks
    the key when every env ended); zeros where no env reports the key (envs without it,
    e.g. CartPole's ``is_success`` under PQN's ``SyncVectorEnv``).
    """
    n = len(ended)
    now = info.get(key)
    now = np.zeros(n, dtype) if now is None else np.where(info.get(f"_{key}", True), now, 0)
    if not ended.any() or "final_info" not in info:
        return now.astype(dtype)
    final = info["final_info"].get(key)
    if final is None:
        return now.astype(dtype)
    return np.where(ended, final, now).astype(dtype)


class EpisodeStats:
    """Return, length, success and collisions of ``num_envs`` episodes under way."""

    def __init__(self, num_envs: int) -> None:
        self.ret, self.length = np.zeros(num_envs), np.zeros(num_envs, np.int64)
        self.success, self.collisions = np.zeros(num_envs, bool), np.zeros(num_envs, np.int64)

    def clear(self, envs: Any = slice(None)) -> None:
        """Start the episodes of ``envs`` (indices, a mask or a slice; default all) afresh."""
        self.ret[envs], self.length[envs] = 0, 0
        self.success[envs], self.collisions[envs] = False, 0

    def add_one(self, e: int, reward: float, success: bool, collision: bool) -> None:
        """One step of env ``e`` (a list collector's env.step)."""
        self.ret[e] += reward
        self.length[e] += 1
        self.success[e] |= success
        self.collisions[e] += collision

    def finish(self, e: int) -> Finished:
        """Env ``e``'s episode ended: its row, and its statistics cleared."""
        row = (int(e), float(self.ret[e]), int(self.length[e]), int(self.success[e]),
               int(self.collisions[e]))  # fmt: skip
        self.clear(e)
        return row

    def add_vector(
        self, reward: np.ndarray, info: dict[str, Any], done: np.ndarray
    ) -> list[Finished]:
        """One same-step-autoreset vector step (``done``: bool ``(N,)``, terminated or
        truncated); the rows of the episodes that ended in it, which start afresh."""
        self.ret += reward
        self.length += 1
        self.success |= step_info(info, "is_success", done, bool)
        self.collisions += step_info(info, "collision", done, np.int64)
        return [self.finish(e) for e in np.flatnonzero(done).tolist()]
