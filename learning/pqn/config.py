"""PQN's configuration: one frozen dataclass, its JSON form and its checks.

:class:`PQNConfig` documents every field (units, meaning); :func:`validate_config`
refuses settings that cannot train, with a message that says why, before anything is
built. The presets of :mod:`learning.pqn.presets` are instances of this class.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from learning.dqn.config import episode_memory_problem
from learning.env_ids import check_env_id
from sim.io.limits import MAX_NUM_ENVS, MAX_STEPS


@dataclass(frozen=True)
class PQNConfig:
    env_id: str = "mjpath/UavGrid-D4-v0"
    """gymnasium id; UavGrid ids step on their batched vector env, others on SyncVectorEnv."""
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    """keyword arguments of every env (e.g. ``obs_mode``, ``delta``)."""
    seed: int = 0
    """seeds torch, NumPy, exploration and every env reset."""
    total_steps: int = 1_000_000
    """budget in env steps (transitions over all envs)."""
    num_envs: int = 128
    """envs stepped together: one vector step is ``num_envs`` transitions."""
    rollout_steps: int = 16
    """vector steps per rollout; a rollout of ``num_envs * rollout_steps`` transitions is
    learned from and dropped (no replay)."""
    gamma: float = 0.9
    """discount per env step."""
    q_lambda: float = 0.65
    """the lambda of the Q(lambda) returns (0: one-step Q-learning targets)."""
    learning_rate: float = 1e-3
    """Adam's step size at the start (see ``anneal_lr``)."""
    anneal_lr: bool = True
    """decay the step size linearly to 0 over the budget."""
    epochs: int = 2
    """passes over each rollout."""
    minibatches: int = 4
    """minibatches per epoch (each ``num_envs * rollout_steps / minibatches`` samples)."""
    hidden: tuple[int, ...] = (256, 256)
    """hidden layer widths of the Q-network."""
    layer_norm: bool = True
    """LayerNorm after each hidden layer (PQN's stabiliser in place of a target network)."""
    policy_ema: float = 0.0
    """the policy the run saves and returns is an exponential moving average of the learning
    network's weights, updated by this fraction after every gradient step (Polyak
    averaging, as the DQN's ``policy_ema``); 0: the learning network itself. The first
    updates use a larger fraction, ``9 / (10 + n)`` after ``n`` updates, until it falls to
    this one (:func:`average_rate`), so that the average is not held back by the random
    initial weights. Acting during training always uses the learning network."""
    max_grad_norm: float = 10.0
    """the gradient's global norm is clipped to this."""
    epsilon_start: float = 1.0
    """exploration rate at step 0."""
    epsilon_end: float = 0.05
    """exploration rate after ``exploration_fraction`` of the budget."""
    exploration_fraction: float = 0.5
    """share of the budget over which epsilon decays linearly."""
    geodesic_potential: bool = True
    """UavGrid: replace the env's Euclidean progress term by lattice geodesic progress
    (:mod:`learning.dqn.shaping_vector`; needs ``reward_mode="progress"``)."""
    expert_margin_weight: float = 0.0
    """weight of the lattice expert's large-margin loss on the rollout's own states (DQfD's
    J_E over the set of optimal moves, as the DQN's ``expert_margin_weight``; UavGrid with
    ``geodesic_potential``: the labels come from its distance fields). 0: off."""
    expert_margin: float = 0.8
    """that loss' margin, in Q units."""
    episode_memory: bool = False
    """the saved policy acts with the episode memory (:mod:`learning.dqn.episode_memory`:
    greedy among the moves tried least often from its lattice point this trial), as the
    DQN's field of the same name. Acting only: training is the same, bit for bit."""
    symmetry_augmentation: bool = True
    """UavGrid: each minibatch sample is replaced by a random mirror/rotation of itself
    (:mod:`learning.dqn.symmetry`), as the DQN does."""
    normalize_obs: bool = True
    """scale observations into [-1, 1] from the observation space's bounds."""
    torch_threads: int = 2
    """torch intra-op threads (capped by ``$MJPATH_MAX_TORCH_THREADS`` and the cores)."""
    checkpoint_interval: int = 100_000
    """env steps between sync points (checkpoint, resume state, env resets from drawn seeds);
    rounded up to whole rollouts."""
    log_interval: int = 10_000
    """env steps between TensorBoard points."""


def config_to_dict(cfg: PQNConfig) -> dict[str, Any]:
    """JSON-ready dict of a config."""
    out = dataclasses.asdict(cfg)
    out["env_kwargs"] = dict(cfg.env_kwargs)
    out["hidden"] = list(cfg.hidden)
    return out


_TYPES = {f.name: f.type for f in dataclasses.fields(PQNConfig)}


def config_from_dict(raw: Mapping[str, Any]) -> PQNConfig:
    """Inverse of :func:`config_to_dict`; unknown keys and wrong types are a ValueError.

    The ``env_id`` must be a registered gymnasium id (:func:`learning.env_ids.check_env_id`).
    """
    unknown = sorted(set(raw) - set(_TYPES))
    if unknown:
        raise ValueError(f"unknown PQNConfig field(s): {', '.join(unknown)}")
    values = dict(raw)
    for name, value in values.items():
        kind = _TYPES[name]
        if kind == "tuple[int, ...]":
            ok = isinstance(value, list | tuple) and all(_is_int(h) for h in value)
        elif kind == "Mapping[str, Any]":
            ok = isinstance(value, Mapping) and all(isinstance(k, str) for k in value)
        elif kind == "int":
            ok = _is_int(value)
        elif kind == "float":
            ok = isinstance(value, int | float) and not isinstance(value, bool)
        elif kind == "bool":
            ok = isinstance(value, bool)
        else:
            ok = isinstance(value, str)
        if not ok:
            raise ValueError(f"{name}: expected {kind}, got {value!r}"[:200])
    if "env_id" in values:
        check_env_id(values["env_id"])
    if "hidden" in values:
        values["hidden"] = tuple(values["hidden"])
    if "env_kwargs" in values:
        values["env_kwargs"] = dict(values["env_kwargs"])
    return PQNConfig(**values)


def validate_config(cfg: PQNConfig) -> None:
    """ValueError naming the field for settings that cannot train."""
    checks = [
        ("total_steps", 0 < cfg.total_steps <= MAX_STEPS, f"in 1..{MAX_STEPS:.0e}"),
        ("num_envs", 0 < cfg.num_envs <= MAX_NUM_ENVS, f"in 1..{MAX_NUM_ENVS}"),
        ("rollout_steps", 0 < cfg.rollout_steps <= 10_000, "in 1..10000"),
        ("gamma", 0 <= cfg.gamma < 1, "in [0, 1)"),
        ("q_lambda", 0 <= cfg.q_lambda <= 1, "in [0, 1]"),
        ("learning_rate", 0 < cfg.learning_rate < 1, "in (0, 1)"),
        ("epochs", 0 < cfg.epochs <= 100, "in 1..100"),
        ("minibatches", 0 < cfg.minibatches <= cfg.num_envs * cfg.rollout_steps,
         "in 1..num_envs * rollout_steps"),
        ("hidden", bool(cfg.hidden) and all(0 < h <= 8192 for h in cfg.hidden) and len(cfg.hidden) <= 16,
         "1-16 widths in 1..8192"),
        ("max_grad_norm", cfg.max_grad_norm > 0, "> 0"),
        ("policy_ema", 0 <= cfg.policy_ema < 1, "in [0, 1)"),
        ("expert_margin_weight", cfg.expert_margin_weight >= 0, ">= 0"),
        ("expert_margin", cfg.expert_margin >= 0, ">= 0"),
        ("epsilon_start", 0 <= cfg.epsilon_end <= cfg.epsilon_start <= 1,
         "0 <= epsilon_end <= epsilon_start <= 1"),
        ("exploration_fraction", 0 < cfg.exploration_fraction <= 1, "in (0, 1]"),
        ("torch_threads", cfg.torch_threads >= 1, ">= 1"),
        ("checkpoint_interval", cfg.checkpoint_interval >= 1, ">= 1"),
        ("log_interval", cfg.log_interval >= 1, ">= 1"),
    ]  # fmt: skip
    for name, ok, want in checks:
        if not ok:
            raise ValueError(f"{name} = {getattr(cfg, name)!r}: must be {want}")
    problem = episode_memory_problem(cfg.env_id, cfg.env_kwargs) if cfg.episode_memory else None
    if problem is not None:
        raise ValueError(f"episode_memory: {problem}")
    if cfg.total_steps < cfg.num_envs * cfg.rollout_steps:
        raise ValueError(
            f"total_steps = {cfg.total_steps} is less than one rollout "
            f"(num_envs * rollout_steps = {cfg.num_envs * cfg.rollout_steps}): nothing would be learned"
        )


def average_rate(cfg: PQNConfig, updates: int) -> float:
    """The averaged policy's step after ``updates`` gradient steps: ``policy_ema``, or more
    at first (``9 / (10 + updates)``: a window growing with the run, as timm's ModelEma
    warms up), so the average follows the learning network from the start."""
    return max(cfg.policy_ema, 9.0 / (10.0 + updates))


def epsilon_at(cfg: PQNConfig, step: int) -> float:
    """Exploration rate after ``step`` env steps: linear to ``epsilon_end``, then flat."""
    span = cfg.exploration_fraction * cfg.total_steps
    frac = min(1.0, step / span)
    return cfg.epsilon_start + frac * (cfg.epsilon_end - cfg.epsilon_start)


def _is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)
