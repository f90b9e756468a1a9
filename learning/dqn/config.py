"""The DQN's configuration: one frozen dataclass, its JSON form, its schedules and checks.

:class:`DQNConfig` documents every field (units, meaning); :func:`validate_config`
refuses settings that cannot train, with a message that says why, before anything
is built; :func:`epsilon_at` is the exploration schedule. The presets of
:mod:`learning.dqn.presets` are instances of this class.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from learning.env_ids import check_env_id
from sim.io.limits import MAX_BUFFER_SIZE, MAX_NUM_ENVS, power_of_ten


class ProgressPotential(StrEnum):
    EUCLIDEAN = "euclidean"  #: the env's own reward (progress mode: Euclidean distance)
    GEODESIC = "geodesic"  #: progress term replaced by lattice geodesic progress (UavGrid, ArmReach; learning.dqn.shaping)


class EpsilonSchedule(StrEnum):
    MULTIPLICATIVE = "multiplicative"  #: thesis: eps *= decay after every episode
    LINEAR = "linear"  #: linear from start to end over exploration_fraction of the budget


@dataclass(frozen=True)
class DQNConfig:
    env_id: str = "CartPole-v1"
    """gymnasium id (``mjpath/...`` ids are registered by ``import sim``)."""
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    """keyword arguments for ``gymnasium.make`` (e.g. ``obs_mode``, ``max_steps``)."""
    seed: int = 0
    """seeds torch, NumPy, exploration and every env reset."""
    total_steps: int | None = 100_000
    """budget in env steps (transitions); exactly one of total_steps / total_episodes."""
    total_episodes: int | None = None
    """budget in finished episodes (the thesis counts episodes)."""
    num_envs: int = 1
    """envs stepped together per vector step."""
    hidden: tuple[int, ...] = (64, 64)
    """hidden layer widths of the Q-network."""
    dueling: bool = False
    """dueling value/advantage head."""
    double_dqn: bool = True
    """Double-DQN target: online net picks the next action, target net values it."""
    n_step: int = 1
    """steps per return in the TD target."""
    gamma: float = 0.99
    """discount factor."""
    learning_rate: float = 1e-3
    """Adam step size (the thesis' alpha)."""
    learning_rate_end: float | None = None
    """step-budget runs: Adam step size falls linearly to this at the end (None = constant)."""
    batch_size: int = 64
    """transitions per gradient step."""
    buffer_size: int = 100_000
    """replay capacity in transitions."""
    learning_starts: int = 1_000
    """env steps collected before the first gradient step."""
    train_freq: int = 1
    """vector steps between training phases (SB3's meaning with a vector env)."""
    gradient_steps: int = 1
    """gradient steps per training phase."""
    target_update_interval: int = 1_000
    """env steps between target-network updates."""
    tau: float = 1.0
    """target update rate: 1 = hard copy, < 1 = Polyak averaging."""
    max_grad_norm: float = 10.0
    """global gradient-norm clip."""
    epsilon_schedule: EpsilonSchedule = EpsilonSchedule.MULTIPLICATIVE
    """exploration schedule."""
    epsilon_start: float = 1.0
    """initial exploration rate (the thesis' eps_max)."""
    epsilon_end: float = 0.01
    """final exploration rate (eps_min)."""
    epsilon_decay: float = 0.9995
    """multiplicative decay per finished episode (eps_decay)."""
    exploration_fraction: float = 0.5
    """linear schedule: fraction of the budget over which eps falls to epsilon_end."""
    normalize_obs: bool = True
    """map the observation space's finite bounds onto [-1, 1] inside the network."""
    checkpoint_interval: int = 50_000
    """env steps between sync points (checkpoints; see the module docstring)."""
    torch_threads: int = 1
    """intra-op threads: 1 suits the thesis' 64-wide nets; the 256-wide ``best-*`` presets use 2
    (a dueling Double-DQN update at batch 512 takes 2.5 ms instead of 4.1 on a quiet 2-core
    machine). The environment variable ``MJPATH_MAX_TORCH_THREADS`` caps it (parallel test
    workers)."""
    progress_potential: ProgressPotential = ProgressPotential.EUCLIDEAN
    """progress reward's potential during training (UavGrid, ArmReach; see :mod:`learning.dqn.shaping`)."""
    random_start_fraction: float = 0.0
    """UavGrid: share of training episodes started from a random waypoint (exploring starts)."""
    policy_ema: float = 0.0
    """> 0: the saved policy is an exponential moving average of the online weights, updated
    by this fraction after every gradient step (Polyak averaging; 0 = the online net itself)."""
    symmetry_augmentation: bool = False
    """map each replayed transition by a random task symmetry (UavGrid; :mod:`learning.dqn.symmetry`)."""
    expert_margin_weight: float = 0.0
    """> 0: every replayed transition carries the lattice expert's actions for its first state
    (the moves one step closer on the episode's geodesic distance field; UavGrid with
    ``progress_potential="geodesic"``) and the loss adds this weight times the large-margin
    loss of DQfD (Hester et al. 2018), ``max(0, max_{a not expert} Q + margin - max_{a expert} Q)``
    (:mod:`learning.dqn.td_step`). Training only: the policy still acts on the observation. 0 = off."""
    geodesic_repair: bool = False
    """ArmReach among boxes, ``progress_potential="geodesic"``: the potential's optimistic
    lattice drops the moves the env's step rule refuses at every configuration the arm
    reaches, and searches its field again where that took the last descent
    (:class:`learning.dqn.shaping.ArmGeodesicProgress`), so the potential and the expert labels
    never point at a refused move where the arm is. False = the lattice as built."""
    episode_memory: bool = False
    """ArmReach with ``observe_joints``, UavGrid with ``obs_mode`` thesis or relative: the saved
    policy acts greedily among the moves tried least often from its lattice point this trial
    (:mod:`learning.dqn.episode_memory`), so it cannot repeat a loop. Acting only: training is
    the same, bit for bit. False = greedy."""
    expert_margin: float = 0.8
    """the large-margin loss' margin (DQfD's 0.8), in Q units (reward units)."""
    log_interval: int = 1_000
    """env steps between TensorBoard points of the training scalars (loss, mean Q, epsilon,
    steps/s, episode means; :mod:`learning.dqn.train_log`). Logging never changes the run."""
    eval_interval: int = 0
    """env steps between greedy evaluations on a fixed trial set, logged to TensorBoard
    (``eval/*``; 0 = off). They do not change the run, only its wall time."""
    eval_trials: int = 100
    """trials of each periodic evaluation (one repeat, :data:`learning.dqn.train_log.EVAL_SEED`)."""


def config_to_dict(cfg: DQNConfig) -> dict[str, Any]:
    """JSON-ready dict of a config."""
    out = dataclasses.asdict(cfg)
    out["env_kwargs"] = dict(cfg.env_kwargs)
    out["hidden"] = list(cfg.hidden)
    out["epsilon_schedule"] = str(cfg.epsilon_schedule)
    out["progress_potential"] = str(cfg.progress_potential)
    return out


def config_from_dict(raw: Mapping[str, Any]) -> DQNConfig:
    """Inverse of :func:`config_to_dict`; unknown keys are a ValueError.

    The ``env_id`` must be a registered gymnasium id (:func:`learning.env_ids.check_env_id`):
    a config comes from files, and an id is data, never a module to import.
    """
    names = {f.name for f in dataclasses.fields(DQNConfig)}
    unknown = sorted(set(raw) - names)
    if unknown:
        raise ValueError(f"unknown DQNConfig field(s): {', '.join(unknown)}")
    values = dict(raw)
    for name, value in values.items():
        _check_type(name, value)
    if "hidden" in values:
        values["hidden"] = tuple(int(h) for h in values["hidden"])
    if "epsilon_schedule" in values:
        values["epsilon_schedule"] = EpsilonSchedule(values["epsilon_schedule"])
    if "progress_potential" in values:
        values["progress_potential"] = ProgressPotential(values["progress_potential"])
    if "env_kwargs" in values:
        values["env_kwargs"] = dict(values["env_kwargs"])
    if "env_id" in values:
        check_env_id(values["env_id"])
    return DQNConfig(**values)


#: what each annotated field accepts from JSON (int fields take no bool, float fields take int)
_JSON_TYPES = {
    "int": (int,), "float": (int, float), "bool": (bool,), "str": (str,),
    "int | None": (int, type(None)), "float | None": (int, float, type(None)),
}  # fmt: skip


def _check_type(name: str, value: Any) -> None:
    """ValueError naming the field when a JSON value has the wrong type for it."""
    annotation = {f.name: f.type for f in dataclasses.fields(DQNConfig)}[name]
    if annotation == "tuple[int, ...]":
        ok = isinstance(value, list | tuple) and all(
            isinstance(h, int) and not isinstance(h, bool) for h in value
        )
    elif annotation == "Mapping[str, Any]":
        ok = isinstance(value, Mapping)
    elif annotation in _JSON_TYPES:
        allowed = _JSON_TYPES[annotation]
        ok = isinstance(value, allowed) and (bool in allowed or not isinstance(value, bool))
    else:  # the enums: their string values
        ok = isinstance(value, str)
    if not ok:
        raise ValueError(f"{name}: expected {annotation}, got {value!r}")


def epsilon_at(cfg: DQNConfig, step: int, episode: int) -> float:
    """Exploration rate after ``step`` env steps and ``episode`` finished episodes."""
    if cfg.epsilon_schedule == EpsilonSchedule.MULTIPLICATIVE:
        return max(cfg.epsilon_end, cfg.epsilon_start * cfg.epsilon_decay**episode)
    done, budget = (step, cfg.total_steps) if cfg.total_steps else (episode, cfg.total_episodes)
    frac = min(1.0, done / max(1.0, cfg.exploration_fraction * budget))
    return cfg.epsilon_start + frac * (cfg.epsilon_end - cfg.epsilon_start)


def episode_memory_problem(env_id: str, env_kwargs: dict[str, Any]) -> str | None:
    """Why ``episode_memory`` cannot act on this env (None: it can), without making it: the
    DQN's and PQN's config checks. :func:`learning.dqn.episode_memory.memory_sections` checks
    the env itself again when the policy acts."""
    if env_id.startswith("mjpath/ArmReach"):
        if env_kwargs.get("observe_joints"):
            return None
        return "an ArmReach env needs observe_joints=True (the memory keys on the joints)"
    if env_id.startswith("mjpath/UavGrid"):
        mode = env_kwargs.get("obs_mode", "thesis")
        mode = str(getattr(mode, "value", mode))
        if mode in ("thesis", "relative"):
            return None
        return (
            f"a UavGrid env needs obs_mode 'thesis' or 'relative', not {mode!r} "
            "(the memory keys on the agent position)"
        )
    return f"{env_id} is neither an ArmReach nor a UavGrid env (the memory keys on lattice points)"


def validate_config(cfg: DQNConfig, episode_limit: int | None = None) -> None:
    """Refuse settings that cannot train, with a message that says why (ValueError)."""
    if (cfg.total_steps is None) == (cfg.total_episodes is None):
        raise ValueError("set exactly one of total_steps and total_episodes")
    budget = cfg.total_steps if cfg.total_steps is not None else cfg.total_episodes
    if budget is None or budget < 1:
        raise ValueError(f"the training budget must be >= 1, got {budget}")
    max_steps = cfg.total_steps
    if cfg.total_episodes is not None and episode_limit is not None:
        max_steps = cfg.total_episodes * episode_limit
    if max_steps is not None and cfg.learning_starts >= max_steps:
        raise ValueError(
            f"learning_starts={cfg.learning_starts} >= the {max_steps} env steps the budget "
            "allows: the network would never be trained"
        )
    memory = episode_memory_problem(cfg.env_id, cfg.env_kwargs) if cfg.episode_memory else None
    checks = [
        (cfg.num_envs >= 1, f"num_envs must be >= 1, got {cfg.num_envs}"),
        (
            cfg.num_envs <= MAX_NUM_ENVS,
            f"num_envs: {cfg.num_envs} exceeds the limit of {power_of_ten(MAX_NUM_ENVS)}",
        ),
        (
            cfg.buffer_size <= MAX_BUFFER_SIZE,
            f"buffer_size: {cfg.buffer_size} exceeds the limit of {power_of_ten(MAX_BUFFER_SIZE)}",
        ),
        (cfg.batch_size >= 1, f"batch_size must be >= 1, got {cfg.batch_size}"),
        (
            cfg.buffer_size >= cfg.batch_size,
            f"buffer_size={cfg.buffer_size} < batch_size={cfg.batch_size}",
        ),
        (
            cfg.buffer_size >= cfg.num_envs * cfg.n_step,
            "buffer_size must hold a vector step",
        ),
        (cfg.learning_starts >= 0, "learning_starts must be >= 0"),
        (0.0 <= cfg.gamma <= 1.0, f"gamma must be in [0, 1], got {cfg.gamma}"),
        (cfg.learning_rate > 0, f"learning_rate must be > 0, got {cfg.learning_rate}"),
        (cfg.n_step >= 1, f"n_step must be >= 1, got {cfg.n_step}"),
        (cfg.train_freq >= 1 and cfg.gradient_steps >= 0, "train_freq >= 1, gradient_steps >= 0"),
        (cfg.target_update_interval >= 1, "target_update_interval must be >= 1"),
        (0.0 < cfg.tau <= 1.0, f"tau must be in (0, 1], got {cfg.tau}"),
        (cfg.max_grad_norm > 0, "max_grad_norm must be > 0"),
        (
            0.0 <= cfg.epsilon_end <= cfg.epsilon_start <= 1.0,
            f"need 0 <= epsilon_end <= epsilon_start <= 1, got {cfg.epsilon_end}, {cfg.epsilon_start}",
        ),
        (
            0.0 < cfg.epsilon_decay <= 1.0,
            f"epsilon_decay must be in (0, 1], got {cfg.epsilon_decay}",
        ),
        (0.0 < cfg.exploration_fraction <= 1.0, "exploration_fraction must be in (0, 1]"),
        (cfg.checkpoint_interval >= cfg.num_envs, "checkpoint_interval must be >= num_envs"),
        (cfg.torch_threads >= 1, "torch_threads must be >= 1"),
        (0.0 <= cfg.random_start_fraction <= 1.0, "random_start_fraction must be in [0, 1]"),
        (0.0 <= cfg.policy_ema < 1.0, "policy_ema must be in [0, 1)"),
        (
            cfg.expert_margin_weight >= 0.0,
            f"expert_margin_weight must be >= 0 (0 = off), got {cfg.expert_margin_weight}",
        ),
        (cfg.expert_margin > 0.0, f"expert_margin must be > 0, got {cfg.expert_margin}"),
        (
            cfg.expert_margin_weight == 0.0 or cfg.progress_potential == ProgressPotential.GEODESIC,
            "expert_margin_weight > 0 needs progress_potential='geodesic' (the expert's "
            "actions come from that shaper's distance field)",
        ),
        (
            not cfg.geodesic_repair or cfg.progress_potential == ProgressPotential.GEODESIC,
            "geodesic_repair needs progress_potential='geodesic' (it repairs that potential)",
        ),
        (memory is None, f"episode_memory: {memory}"),
        (cfg.log_interval >= 1, f"log_interval must be >= 1, got {cfg.log_interval}"),
        (cfg.eval_interval >= 0, f"eval_interval must be >= 0 (0 = off), got {cfg.eval_interval}"),
        (cfg.eval_trials >= 1, f"eval_trials must be >= 1, got {cfg.eval_trials}"),
    ]
    for ok, message in checks:
        if not ok:
            raise ValueError(message)


@dataclass(frozen=True)
class Preset:
    """A named configuration with where it comes from.

    Attributes:
        name: preset id (``thesis-d1``, ``best-d4``, ...).
        config: the full DQN configuration (env id and kwargs included).
        source: "thesis table 3.9", "ours", ...
        thesis_result: the figure the thesis reports for this setting (for RESULTS.md).
    """

    name: str
    config: DQNConfig
    source: str
    thesis_result: str = ""
    notes: str = ""


def max_torch_threads(default: int) -> int:
    """``$MJPATH_MAX_TORCH_THREADS`` (a cap for parallel workers), else ``default``."""
    text = os.environ.get("MJPATH_MAX_TORCH_THREADS")
    if text is None:
        return default
    if not text.strip().isdigit() or int(text) < 1:
        raise ValueError(f"MJPATH_MAX_TORCH_THREADS must be a positive integer, got {text!r}")
    return int(text)
