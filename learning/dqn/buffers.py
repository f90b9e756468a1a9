"""Replay memory: a preallocated ring buffer and an n-step return accumulator.

Transitions are stored with their *discount* already folded in:
``discount = gamma**k * (1 - terminated)`` for a ``k``-step transition, so the
TD target is always ``reward + discount * max_a Q(next_obs, a)`` whether the
transition is 1-step or n-step, ends in a terminal state or was truncated
(truncation bootstraps, termination does not). References: Lin 1992 (experience
replay); Sutton & Barto 2018 ch. 7 (n-step returns); SB3 ``common/buffers.py``.

Optionally (``expert_actions=n_actions``) every transition also carries an expert label:
a bool ``(n_actions,)`` row, True for the actions an expert would take in its first
state (for the large-margin loss of :mod:`learning.dqn.td_step`); without it nothing about
the buffer changes.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch

#: ``(obs, actions, rewards, next_obs, discounts)`` arrays with a common leading axis.
Transitions = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


class ReplaySamples(NamedTuple):
    """A training batch of ``B`` transitions (torch tensors), with their expert labels
    when the buffer keeps them (``expert_actions``)."""

    obs: torch.Tensor  #: (B, obs_dim) float32
    actions: torch.Tensor  #: (B,) int64
    rewards: torch.Tensor  #: (B,) float32, the (n-step) discounted reward sum
    next_obs: torch.Tensor  #: (B, obs_dim) float32
    discounts: torch.Tensor  #: (B,) float32, gamma**k * (1 - terminated)
    #: (B, n_actions) bool: the expert's actions in ``obs``; None without labels
    expert: torch.Tensor | None = None


class ReplayBuffer:
    """Fixed-capacity FIFO of transitions in preallocated NumPy arrays.

    Args:
        capacity: transitions kept; the oldest are overwritten.
        obs_dim: observation features.
        expert_actions: > 0: also keep a bool expert label of this many actions per
            transition (0: none).
    """

    def __init__(self, capacity: int, obs_dim: int, expert_actions: int = 0) -> None:
        if capacity < 1:
            raise ValueError(f"buffer capacity must be >= 1, got {capacity}")
        self.capacity, self.obs_dim = capacity, obs_dim
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), np.float32)
        self.actions = np.zeros(capacity, np.int64)
        self.rewards = np.zeros(capacity, np.float32)
        self.discounts = np.zeros(capacity, np.float32)
        self.expert = np.zeros((capacity, expert_actions), bool) if expert_actions else None
        self.pos = 0  # next slot to write
        self.full = False

    def __len__(self) -> int:
        return self.capacity if self.full else self.pos

    def add(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        discounts: np.ndarray,
        expert: np.ndarray | None = None,
    ) -> None:
        """Append ``N`` transitions (leading axis ``N`` on every argument); ``expert``
        ``(N, n_actions)`` bool labels exactly when the buffer keeps them."""
        n = len(actions)
        if n > self.capacity:
            raise ValueError(f"cannot add {n} transitions to a buffer of {self.capacity}")
        if (expert is None) != (self.expert is None):
            raise ValueError("expert labels must be given exactly when the buffer keeps them")
        idx = (self.pos + np.arange(n)) % self.capacity
        if self.expert is not None:
            self.expert[idx] = expert
        self.obs[idx] = obs
        self.actions[idx] = actions
        self.rewards[idx] = rewards
        self.next_obs[idx] = next_obs
        self.discounts[idx] = discounts
        self.full = self.full or self.pos + n >= self.capacity
        self.pos = (self.pos + n) % self.capacity

    def sample(self, batch_size: int, rng: np.random.Generator) -> ReplaySamples:
        """``batch_size`` transitions drawn uniformly with replacement by ``rng`` (with their
        expert labels, ``ReplaySamples.expert``, when the buffer keeps them)."""
        if len(self) == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, len(self), size=batch_size)
        arrays = (self.obs, self.actions, self.rewards, self.next_obs, self.discounts)
        if self.expert is not None:
            arrays = (*arrays, self.expert)
        # np.take: the same rows as fancy indexing, about twice as fast on 2-D arrays
        return ReplaySamples(*(torch.from_numpy(np.take(a, idx, axis=0)) for a in arrays))

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to restore the buffer exactly (only the filled part)."""
        n = len(self)
        return {
            "capacity": self.capacity,
            "obs_dim": self.obs_dim,
            "pos": self.pos,
            "full": self.full,
            "obs": self.obs[:n].copy(),
            "next_obs": self.next_obs[:n].copy(),
            "actions": self.actions[:n].copy(),
            "rewards": self.rewards[:n].copy(),
            "discounts": self.discounts[:n].copy(),
            **({"expert": self.expert[:n].copy()} if self.expert is not None else {}),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if (state["capacity"], state["obs_dim"]) != (self.capacity, self.obs_dim):
            raise ValueError(
                f"buffer shape mismatch: saved ({state['capacity']}, {state['obs_dim']}), "
                f"expected ({self.capacity}, {self.obs_dim})"
            )
        if ("expert" in state) != (self.expert is not None):
            raise ValueError("expert labels: the saved buffer and this one disagree")
        n = len(state["actions"])
        names = ("obs", "next_obs", "actions", "rewards", "discounts")
        for name in names + (("expert",) if self.expert is not None else ()):
            getattr(self, name)[:n] = state[name]
        self.pos, self.full = int(state["pos"]), bool(state["full"])


class NStepAccumulator:
    """Turns per-env 1-step transitions into n-step ones (one ring per env).

    Feed every vector step to :meth:`push`; it returns the transitions that became
    complete: the oldest pending one of each env once ``n`` steps are pending, and
    all pending ones of an env whose episode ended (terminated or truncated).
    With ``n == 1`` it passes transitions straight through. With ``expert_actions`` > 0
    every pushed step also carries its expert label row, and every emitted transition
    the label of its first state (one more array at the end of each tuple).

    Args:
        n: steps per return (>= 1).
        gamma: discount factor.
        num_envs: parallel envs.
        obs_dim: observation features.
        expert_actions: > 0: labels of this many actions travel along (0: none).
    """

    def __init__(
        self, n: int, gamma: float, num_envs: int, obs_dim: int, expert_actions: int = 0
    ) -> None:
        if n < 1:
            raise ValueError(f"n_step must be >= 1, got {n}")
        self.n, self.gamma, self.num_envs = n, gamma, num_envs
        self.obs = np.zeros((num_envs, n, obs_dim), np.float32)
        self.actions = np.zeros((num_envs, n), np.int64)
        self.rewards = np.zeros((num_envs, n), np.float64)
        self.expert = np.zeros((num_envs, n, expert_actions), bool) if expert_actions else None
        self.count = np.zeros(num_envs, np.int64)  # pending transitions per env
        self.powers = gamma ** np.arange(n + 1)

    def push(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
        expert: np.ndarray | None = None,
    ) -> Transitions:
        """One vector step in; the completed ``(obs, actions, rewards, next_obs, discounts)`` out
        (``+ (expert,)`` when labels travel along: ``expert`` is then ``(num_envs, n_actions)``).

        ``next_obs`` must be the true successor (the final observation for an env
        whose episode just ended, not the reset one).
        """
        if (expert is None) != (self.expert is None):
            raise ValueError("expert labels must be pushed exactly when they travel along")
        if self.n == 1:
            discounts = self.gamma * (1.0 - terminated.astype(np.float32))
            out1 = (
                obs,
                actions,
                rewards.astype(np.float32),
                next_obs,
                discounts.astype(np.float32),
            )
            return out1 if expert is None else (*out1, expert)
        out: list[tuple] = []
        for e in range(self.num_envs):
            k = self.count[e]
            self.obs[e, k], self.actions[e, k], self.rewards[e, k] = obs[e], actions[e], rewards[e]
            if expert is not None:
                self.expert[e, k] = expert[e]
            self.count[e] = k = k + 1
            if terminated[e] or truncated[e]:
                for start in range(k):
                    out.append(self._emit(e, start, k, next_obs[e], bool(terminated[e])))
                self.count[e] = 0
            elif k == self.n:
                out.append(self._emit(e, 0, k, next_obs[e], False))
                self._drop_oldest(e)
        return _stack(out, obs.shape[1], self.expert)

    def _emit(self, e: int, start: int, stop: int, next_obs: np.ndarray, terminal: bool):
        steps = stop - start
        ret = float(np.dot(self.rewards[e, start:stop], self.powers[:steps]))
        discount = 0.0 if terminal else float(self.powers[steps])
        out = (
            self.obs[e, start].copy(),
            int(self.actions[e, start]),
            ret,
            next_obs.copy(),
            discount,
        )
        return out if self.expert is None else (*out, self.expert[e, start].copy())

    def _drop_oldest(self, e: int) -> None:
        self.obs[e, :-1] = self.obs[e, 1:]
        self.actions[e, :-1] = self.actions[e, 1:]
        self.rewards[e, :-1] = self.rewards[e, 1:]
        if self.expert is not None:
            self.expert[e, :-1] = self.expert[e, 1:]
        self.count[e] -= 1

    def flush(self, next_obs: np.ndarray) -> Transitions:
        """Emit every pending transition as truncated, bootstrapping from ``next_obs``."""
        out = []
        for e in range(self.num_envs):
            k = int(self.count[e])
            out.extend(self._emit(e, start, k, next_obs[e], False) for start in range(k))
            self.count[e] = 0
        return _stack(out, next_obs.shape[1], self.expert)


def _stack(out: list, obs_dim: int, expert: np.ndarray | None) -> Transitions:
    labels = () if expert is None else (np.zeros((0, expert.shape[2]), bool),)
    if not out:
        empty = np.zeros(0, np.float32)
        obs = np.zeros((0, obs_dim), np.float32)
        return obs, np.zeros(0, np.int64), empty, obs, empty, *labels
    columns = list(zip(*out, strict=True))
    if labels:
        labels = (np.stack(columns[5]),)
    o, a, r, no, d = columns[:5]
    return (
        np.stack(o),
        np.asarray(a, np.int64),
        np.asarray(r, np.float32),
        np.stack(no),
        np.asarray(d, np.float32),
        *labels,
    )
