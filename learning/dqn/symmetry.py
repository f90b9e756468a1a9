"""Symmetry augmentation of replay batches for the UAV lattice tasks.

The UavGrid tasks are symmetric: mirroring the workspace in y (y -> lambda - y) or in
z maps a layout, its start/goal distribution, its edge graph and its reward onto
another equally likely one, with the actions left/right (or up/down) exchanged; and
the D4 cylinders are unordered. A Q-function must respect these symmetries, so
every sampled transition ``(s, a, r, s', discount)`` can be replaced by its image
``(g s, g a, r, g s', discount)`` under a random group element ``g`` -- 4x (D1-D3)
to 8x (D4) more distinct training data at no env-step cost (the data-augmentation
idea of Laskin et al. 2020, "Reinforcement Learning with Augmented Data", here with
the task's exact symmetries instead of image crops).

The maps act on *normalised* observations (:class:`learning.dqn.networks.ObsNormaliser`):
the observation spaces' bounds are symmetric under each mirror, so a mirror is a
sign flip of the mirrored coordinates (and, for the D3 cube, an exchange of its low
and high corner), exactly, in both ``obs_mode="thesis"`` and ``"relative"``. The
six refused-move flags of ``observe_blocked=True`` are permuted like the actions.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch

from learning.dqn.buffers import ReplaySamples


@dataclass(frozen=True)
class Symmetry:
    """``obs' = sign * obs[perm]`` (normalised obs) and ``a' = actions[a]``.

    Attributes:
        name: e.g. ``mirror-y``.
        perm: (obs_dim,) int64 source index of every output feature.
        sign: (obs_dim,) float32, +1 or -1.
        actions: (n_actions,) int64 image of every action.
    """

    name: str
    perm: np.ndarray
    sign: np.ndarray
    actions: np.ndarray

    def apply_obs(self, obs: np.ndarray) -> np.ndarray:
        return self.sign * obs[..., self.perm]


# thesis actions (sim.core.lattice.Move order): up z+, down z-, left y+, right y-, forward x+, backward x-
_MIRROR_ACTIONS = {1: np.array([0, 1, 3, 2, 4, 5]), 2: np.array([1, 0, 2, 3, 4, 5])}


def uav_symmetries(env: gym.Env) -> list[Symmetry]:
    """The generators of a UavGrid env's symmetry group (they commute).

    Raises:
        ValueError: not a UavGrid env with ``obs_mode`` thesis or relative.
    """
    cfg = getattr(env.unwrapped, "config", None)
    mode = str(getattr(cfg, "obs_mode", ""))
    layout = str(getattr(cfg, "layout", ""))
    if mode not in ("thesis", "relative") or layout not in ("empty", "d3", "d4"):
        raise ValueError(
            "symmetry augmentation needs a UavGrid env with obs_mode 'thesis' or 'relative' "
            f"and layout empty, d3 or d4 (got obs_mode={mode!r}, layout={layout!r})"
        )
    dim = int(env.observation_space.shape[0])
    out = []
    for axis, name in ((1, "mirror-y"), (2, "mirror-z")):
        perm, sign = np.arange(dim), np.ones(dim, np.float32)
        sign[[axis, 3 + axis]] = -1.0  # agent and goal coordinates
        if layout == "d3":  # cube corners: low 6-8, high 9-11; a mirror swaps them
            low, high = 6 + axis, 9 + axis
            perm[low], perm[high] = high, low
            sign[[low, high]] = -1.0
        elif layout == "d4" and axis == 1:  # per cylinder (x, y, edge distance); z plays no part
            sign[7 : 6 + 3 * cfg.n_cylinders : 3] = -1.0
        if cfg.observe_blocked:  # flag of action a' is the old flag of its preimage
            flags = dim - 6
            perm[flags:] = flags + _MIRROR_ACTIONS[axis]
        out.append(Symmetry(name, perm, sign, _MIRROR_ACTIONS[axis]))
    if layout == "d4" and cfg.n_cylinders == 2:
        perm = np.arange(dim)
        perm[6:9], perm[9:12] = np.arange(9, 12), np.arange(6, 9)
        out.append(Symmetry("swap-cylinders", perm, np.ones(dim, np.float32), np.arange(6)))
    return out


class BatchAugmenter:
    """Applies an independent random group element to every transition of a batch.

    Every row draws one coin per generator; the generators it shows heads for are
    applied in order. The ``2**k`` products are precomputed, so a batch costs one
    gather per tensor whatever ``k`` is.
    """

    def __init__(self, generators: list[Symmetry]) -> None:
        self.n_generators = len(generators)
        dim, n_actions = len(generators[0].perm), len(generators[0].actions)
        perms, signs, actions = [], [], []
        for element in range(2**self.n_generators):
            perm, sign, action = np.arange(dim), np.ones(dim, np.float32), np.arange(n_actions)
            for bit, g in enumerate(generators):
                if element >> bit & 1:  # then g: obs'' = g.sign * obs'[g.perm]
                    perm, sign, action = perm[g.perm], g.sign * sign[g.perm], g.actions[action]
            perms.append(perm)
            signs.append(sign)
            actions.append(action)
        self.perms = torch.from_numpy(np.stack(perms).astype(np.int64))
        self.signs = torch.from_numpy(np.stack(signs))
        self.actions = torch.from_numpy(np.stack(actions).astype(np.int64))
        # an expert label row moves with the actions: label'[b] = label[g^-1 b]
        self.inverse_actions = torch.from_numpy(np.argsort(np.stack(actions), axis=1))
        self._weights = torch.from_numpy(2 ** np.arange(self.n_generators)).unsqueeze(1)

    def __call__(
        self,
        obs: torch.Tensor,
        actions: torch.Tensor,
        next_obs: torch.Tensor,
        rng: np.random.Generator,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``obs, next_obs`` (B, obs_dim) and ``actions`` (B,) mapped row by row."""
        return self._map(self._draw(len(actions), rng), obs, actions, next_obs)

    def batch(self, batch: ReplaySamples, rng: np.random.Generator) -> ReplaySamples:
        """A replay batch mapped row by row, its expert labels too when it has them
        (the same draws from ``rng`` as :meth:`__call__`)."""
        element = self._draw(len(batch.actions), rng)
        obs, actions, next_obs = self._map(element, batch.obs, batch.actions, batch.next_obs)
        batch = batch._replace(obs=obs, actions=actions, next_obs=next_obs)
        if batch.expert is not None:
            batch = batch._replace(expert=batch.expert.gather(1, self.inverse_actions[element]))
        return batch

    def states(
        self,
        obs: torch.Tensor,
        actions: torch.Tensor,
        expert: torch.Tensor | None,
        rng: np.random.Generator,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """``obs`` (B, obs_dim), ``actions`` (B,) and expert label rows (B, n_actions) or
        None, mapped row by row: for learners whose samples have no next state (PQN)."""
        element = self._draw(len(actions), rng)
        perm, sign = self.perms[element], self.signs[element]
        labels = None if expert is None else expert.gather(1, self.inverse_actions[element])
        return obs.gather(1, perm) * sign, self.actions[element, actions], labels

    def _draw(self, rows: int, rng: np.random.Generator) -> torch.Tensor:
        """One group element per row (int64 ``(rows,)``): a coin per generator."""
        coins = torch.from_numpy(rng.random((self.n_generators, rows)) < 0.5)
        return (coins.long() * self._weights).sum(dim=0)

    def _map(
        self,
        element: torch.Tensor,
        obs: torch.Tensor,
        actions: torch.Tensor,
        next_obs: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        perm, sign = self.perms[element], self.signs[element]
        return (
            obs.gather(1, perm) * sign,
            self.actions[element, actions],
            next_obs.gather(1, perm) * sign,
        )
