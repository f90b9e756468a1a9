"""An acting rule for a lattice Q-policy: remember, per lattice point, the moves already tried.

A greedy Q-policy is a function of its observation, so where two states look alike to it
it can loop for the rest of the episode: a move and its reverse next to an obstacle, a move
the step rule refuses over and over (the agent stays, the observation barely changes), or
a longer cycle. The step rules of the arm and of the UAV are deterministic in the lattice
point, so taking the same move again from a point already left by it repeats a loop.

:class:`EpisodeMemoryPolicy` keeps, for every trial, how often each move was taken from
each lattice point it visited, read from the observation (:func:`memory_sections`): the
arm's ``joints`` section (ArmReach with ``observe_joints``), the UAV's agent position
(UavGrid with ``obs_mode`` ``thesis`` or ``relative``: entries 0-2, in metres or in units of
lambda). It steps in only where the greedy policy would repeat itself:

* the greedy move (highest Q-value), unless it was already taken from this configuration;
* else the best of the moves tried least often from here, among those the observation's
  bump flags (``observe_blocked``) do not mark as refused (all eight when none is free or
  the env has no flags).

So the network's own choices are kept, refused moves included (they count as collisions
as before), and the memory never overrides it with a move the sensor says is refused. It
never looks ahead and knows nothing of the obstacles but what the network sees.

A DQN checkpoint whose config has ``episode_memory=True`` acts with it by default
(:func:`learning.evaluation.policies.load_policy`); ``mjpath evaluate --acting greedy`` scores the
same weights without it, and ``--acting memory`` any UavGrid or ArmReach Q-checkpoint with it.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from learning.dqn.networks import ObsNormaliser, QNetwork
from learning.evaluation.harness import QPolicy


class EpisodeMemory:
    """The rule on any action scores (Q-values, or a peer's logits): per trial slot, the
    moves taken from each lattice point, and the choice the module docstring describes."""

    def __init__(self) -> None:
        self._point: slice | None = None  # where the lattice point is read
        self._blocked: slice | None = None  # the bump flags, when the env observes them
        self._delta = 0.0
        self._origin: dict[int, np.ndarray] = {}  # slot -> the point's reading at the start
        self._tried: dict[int, dict[tuple[int, ...], np.ndarray]] = {}  # slot -> point -> counts

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray) -> None:
        """A new trial in ``slot``: forget what was tried there."""
        if self._point is None:
            self._point, self._delta, self._blocked = memory_sections(env)
        self._origin[slot] = np.asarray(obs[self._point], np.float64)
        self._tried[slot] = {}

    def choose(self, obs: np.ndarray, scores: np.ndarray, slots: np.ndarray) -> np.ndarray:
        """The actions ``(B,)`` for observations ``(B, obs)`` with ``scores`` ``(B, n_actions)``."""
        if self._point is None:
            raise RuntimeError("the episode memory acts before reset: it needs a trial")
        out = np.empty(len(slots), dtype=np.int64)
        for i, slot in enumerate(slots):
            steps = (obs[i, self._point] - self._origin[slot]) / self._delta
            point = tuple(int(k) for k in np.rint(steps))
            counts = self._tried[slot].setdefault(point, np.zeros(scores.shape[1], np.int64))
            action = int(np.argmax(scores[i]))
            if counts[action]:  # greedy would repeat itself: the best least-tried free move
                pool = np.ones(len(counts), bool)
                if self._blocked is not None and (obs[i, self._blocked] < 0.5).any():
                    pool = obs[i, self._blocked] < 0.5
                least = pool & (counts == counts[pool].min())
                action = int(np.argmax(np.where(least, scores[i], -np.inf)))
            counts[action] += 1
            out[i] = action
        return out


class EpisodeMemoryPolicy(QPolicy):
    """Greedy on Q, except where that repeats a move from the same lattice point this trial.

    Args:
        q_network, normaliser: the trained network and its observation normaliser.
    """

    def __init__(self, q_network: QNetwork, normaliser: ObsNormaliser, name: str = "dqn+memory"):
        super().__init__(q_network, normaliser, name)
        self.memory = EpisodeMemory()

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray, info: dict[str, Any]) -> None:
        self.memory.reset(slot, env, obs)

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        return self.memory.choose(obs, self.q_values(obs), slots)


def memory_sections(env: gym.Env) -> tuple[slice, float, slice | None]:
    """Where the memory reads the lattice point, the lattice step in those units, and
    where the bump flags are (None without ``observe_blocked``).

    ArmReach: :func:`joints_section`. UavGrid (``obs_mode`` ``thesis``: metres,
    ``relative``: units of lambda): the agent position, entries 0-2, and the last six
    entries when the env observes its bump flags.

    Raises:
        ValueError: another env, or one whose observation holds no lattice point.
    """
    config = getattr(env.unwrapped, "config", None)
    mode = getattr(getattr(config, "obs_mode", None), "value", None)
    if mode in ("thesis", "relative"):
        step = config.delta / config.side if mode == "relative" else config.delta
        size = env.observation_space.shape[0]
        blocked = slice(size - 6, size) if config.observe_blocked else None
        return slice(0, 3), float(step), blocked
    if mode is not None:
        raise ValueError(
            f"episode_memory: obs_mode {mode!r} holds no agent position (the memory keys on it)"
        )
    joints, delta = joints_section(env)
    return joints, delta, _section(env, "blocked")


def joints_section(env: gym.Env) -> tuple[slice, float]:
    """The observation slice of an ArmReach env's joint angles and its lattice step (rad).

    Raises:
        ValueError: not an ArmReach env, or one without ``observe_joints``.
    """
    task = getattr(env.unwrapped, "task", None)
    if getattr(task, "sections", None) is None or not hasattr(task.config, "delta"):
        raise ValueError(
            "episode_memory: the memory remembers arm configurations or UAV waypoints; "
            f"{env.spec.id if env.spec else env} is neither an ArmReach nor a UavGrid env"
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
