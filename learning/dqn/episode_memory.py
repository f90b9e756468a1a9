"""An acting rule for the arm's Q-policy: remember, per configuration, the moves already tried.

A greedy Q-policy is a function of its observation, so where two states look alike to it
it can loop for the rest of the episode: a move and its reverse next to a box, a move the
step rule refuses over and over (the arm stays, the observation barely changes), or a
longer cycle. The arm's step rule is deterministic in the joint configuration, so taking
the same move again from a configuration already left by it repeats a loop.

:class:`EpisodeMemoryPolicy` keeps, for every trial, how often each move was taken from
each joint configuration it visited (the lattice point, read from the observation's
``joints`` section). It steps in only where the greedy policy would repeat itself:

* the greedy move (highest Q-value), unless it was already taken from this configuration;
* else the best of the moves tried least often from here, among those the observation's
  bump flags (``observe_blocked``) do not mark as refused (all eight when none is free or
  the env has no flags).

So the network's own choices are kept, refused moves included (they count as collisions
as before), and the memory never overrides it with a move the sensor says is refused. It
never looks ahead and knows nothing of the boxes but what the network sees. It needs the
arm's ``observe_joints`` (the configuration is what it remembers), so it is the arm's rule
only.

A DQN checkpoint whose config has ``episode_memory=True`` acts with it by default
(:func:`learning.evaluation.policies.load_policy`); ``mjpath evaluate --acting greedy`` scores the
same weights without it.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from learning.dqn.networks import ObsNormaliser, QNetwork
from learning.evaluation.harness import QPolicy


class EpisodeMemoryPolicy(QPolicy):
    """Greedy on Q, except where that repeats a move from the same configuration this trial.

    Args:
        q_network, normaliser: the trained network and its observation normaliser.
    """

    def __init__(self, q_network: QNetwork, normaliser: ObsNormaliser, name: str = "dqn+memory"):
        super().__init__(q_network, normaliser, name)
        self._joints: slice | None = None
        self._blocked: slice | None = None  # the bump flags, when the env observes them
        self._delta = 0.0
        self._origin: dict[int, np.ndarray] = {}  # slot -> joint angles at the trial's start
        self._tried: dict[int, dict[tuple[int, ...], np.ndarray]] = {}  # slot -> point -> counts

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray, info: dict[str, Any]) -> None:
        if self._joints is None:
            self._joints, self._delta = joints_section(env)
            self._blocked = _section(env, "blocked")
        self._origin[slot] = np.asarray(obs[self._joints], np.float64)
        self._tried[slot] = {}

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        if self._joints is None:
            raise RuntimeError("EpisodeMemoryPolicy.act before reset: the memory needs a trial")
        q = self.q_values(obs)
        out = np.empty(len(slots), dtype=np.int64)
        for i, slot in enumerate(slots):
            steps = (obs[i, self._joints] - self._origin[slot]) / self._delta
            point = tuple(int(k) for k in np.rint(steps))
            counts = self._tried[slot].setdefault(point, np.zeros(q.shape[1], np.int64))
            action = int(np.argmax(q[i]))
            if counts[action]:  # greedy would repeat itself: the best least-tried free move
                pool = np.ones(len(counts), bool)
                if self._blocked is not None and (obs[i, self._blocked] < 0.5).any():
                    pool = obs[i, self._blocked] < 0.5
                least = pool & (counts == counts[pool].min())
                action = int(np.argmax(np.where(least, q[i], -np.inf)))
            counts[action] += 1
            out[i] = action
        return out


def joints_section(env: gym.Env) -> tuple[slice, float]:
    """The observation slice of an ArmReach env's joint angles and its lattice step (rad).

    Raises:
        ValueError: not an ArmReach env, or one without ``observe_joints``.
    """
    task = getattr(env.unwrapped, "task", None)
    if getattr(task, "sections", None) is None or not hasattr(task.config, "delta"):
        raise ValueError(
            "episode_memory: the memory remembers arm configurations; "
            f"{env.spec.id if env.spec else env} is not an ArmReach env"
        )
    joints = _section(env, "joints")
    if joints is None:
        raise ValueError(
            "episode_memory: needs observe_joints=True (the memory keys on the joints)"
        )
    return joints, float(task.config.delta)


def _section(env: gym.Env, name: str) -> slice | None:
    """Where the ArmReach observation section ``name`` lies, or None if it has none."""
    start = 0
    for section, size in env.unwrapped.task.sections:
        if section == name:
            return slice(start, start + size)
        start += size
    return None
