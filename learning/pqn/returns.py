"""Q(lambda) targets over a rollout, computed backwards (Gallici et al. 2024, eq. 5).

For a rollout of ``T`` vector steps of ``N`` envs, with ``v'_t = max_a Q(s'_t, a)`` the
value of the state the transition at ``t`` led to (the true final observation where an
episode ended at ``t``, as gymnasium's same-step autoreset reports it)::

    G_t = r_t + gamma * (1 - terminated_t) * ( v'_t + lambda * c_t * (G_{t+1} - v'_t) )

where ``c_t = 0`` when the episode ended at ``t`` (terminated or truncated: ``G_{t+1}``
belongs to the next episode) or ``t = T - 1`` (the rollout's end: nothing follows),
else 1. So an episode's return is carried back through its own steps only;
a termination bootstraps nothing (``1 - terminated``) while a truncation bootstraps
from its final observation's value, as gymnasium defines the two. ``lambda = 0`` gives
the one-step Q-learning target ``r_t + gamma * (1 - terminated_t) * v'_t``;
``lambda = 1`` the discounted Monte-Carlo return up to the rollout's end, bootstrapped
there.
"""

from __future__ import annotations

import numpy as np


def q_lambda_targets(
    rewards: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
    next_values: np.ndarray,
    gamma: float,
    q_lambda: float,
) -> np.ndarray:
    """The Q(lambda) target of every transition of a rollout (see the module docstring).

    Args:
        rewards, terminated, truncated: ``(T, N)`` per transition.
        next_values: ``(T, N)`` ``max_a Q(s'_t, a)`` of each transition's next state.
        gamma: discount; q_lambda: the trace parameter in [0, 1].

    Returns:
        ``(T, N)`` float32 targets.
    """
    rewards = np.asarray(rewards, np.float64)
    T = rewards.shape[0]
    cont = 1.0 - np.asarray(terminated, np.float64)
    ended = np.asarray(terminated, bool) | np.asarray(truncated, bool)
    next_values = np.asarray(next_values, np.float64)
    targets = np.empty_like(rewards)
    following = np.zeros(rewards.shape[1:])
    for t in range(T - 1, -1, -1):
        carry = 0.0 if t == T - 1 else q_lambda * np.where(ended[t], 0.0, 1.0)
        v = next_values[t]
        targets[t] = rewards[t] + gamma * cont[t] * (v + carry * (following - v))
        following = targets[t]
    return targets.astype(np.float32)
