"""An acting rule for the arm's Q-policy: remember, per configuration, the moves already tried.

A greedy Q-policy is a function of its observation, so where two states look alike to it
it can loop for the rest of the episode: a move and its reverse next to a box, a move the
step rule refuses over and over (the arm stays, the observation barely changes), or a
longer cycle. The arm's step rule is deterministic in the joint configuration, so taking
the same move again from a configuration already left by it repeats a loop.

:class:`EpisodeMemoryPolicy` keeps, for every trial, how often each move was taken from
each joint configuration it visited (the lattice point, read from the observation's
``joints`` section). At each step it takes the move with the highest Q-value among the
moves tried least often from where the arm is: the greedy move on the first visit, the
best untried one after a return, the least-tried best once all eight were tried. It never
looks ahead and knows nothing of the boxes but what the Q-network sees; a move it tries
into a box is refused and counted as a collision as before. It needs the arm's
``observe_joints`` (the configuration is what it remembers), so it is the arm's rule only.

A DQN checkpoint whose config has ``episode_memory=True`` acts with it by default
(:func:`learning.policies.load_policy`); ``mjpath evaluate --acting greedy`` scores the
same weights without it.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch

from learning.evaluate import QPolicy
from learning.networks import ObsNormaliser, QNetwork


class EpisodeMemoryPolicy(QPolicy):
    """Greedy on Q among the moves tried least often from the arm's configuration this trial.

    Args:
        q_network, normaliser: the trained network and its observation normaliser.
    """

    def __init__(self, q_network: QNetwork, normaliser: ObsNormaliser, name: str = "dqn+memory"):
        super().__init__(q_network, normaliser, name)
        self._joints: slice | None = None
        self._delta = 0.0
        self._origin: dict[int, np.ndarray] = {}  # slot -> joint angles at the trial's start
        self._tried: dict[int, dict[tuple[int, ...], np.ndarray]] = {}  # slot -> point -> counts

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray, info: dict[str, Any]) -> None:
        if self._joints is None:
            self._joints, self._delta = joints_section(env)
        self._origin[slot] = np.asarray(obs[self._joints], np.float64)
        self._tried[slot] = {}

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        if self._joints is None:
            raise RuntimeError("EpisodeMemoryPolicy.act before reset: the memory needs a trial")
        with torch.no_grad():
            q = self.q(torch.from_numpy(self.normalise(obs))).numpy()
        out = np.empty(len(slots), dtype=np.int64)
        for i, slot in enumerate(slots):
            steps = (obs[i, self._joints] - self._origin[slot]) / self._delta
            point = tuple(int(k) for k in np.rint(steps))
            counts = self._tried[slot].setdefault(point, np.zeros(q.shape[1], np.int64))
            least = counts == counts.min()
            out[i] = int(np.argmax(np.where(least, q[i], -np.inf)))
            counts[out[i]] += 1
        return out


def joints_section(env: gym.Env) -> tuple[slice, float]:
    """The observation slice of an ArmReach env's joint angles and its lattice step (rad).

    Raises:
        ValueError: not an ArmReach env, or one without ``observe_joints``.
    """
    task = getattr(env.unwrapped, "task", None)
    sections = getattr(task, "sections", None)
    if sections is None or not hasattr(task.config, "delta"):
        raise ValueError(
            "episode_memory: the memory remembers arm configurations; "
            f"{env.spec.id if env.spec else env} is not an ArmReach env"
        )
    start = 0
    for name, size in sections:
        if name == "joints":
            return slice(start, start + size), float(task.config.delta)
        start += size
    raise ValueError("episode_memory: needs observe_joints=True (the memory keys on the joints)")
