"""Deep Q-learning (Mnih et al. 2015) with an optional Double-DQN target (van Hasselt et al. 2016).

Read :func:`train` top to bottom: seeding, envs, networks, replay, then one loop that
collects a vector step from ``num_envs`` envs, stores the (n-step) transitions,
trains, and updates the target network. The envs are a plain list stepped in turn
(auto-reset by hand, so the true final observation is stored); that is lighter than
``gymnasium.vector.SyncVectorEnv``, whose info-merging dominates at these env
speeds (see ``mjpath/benchmarks/dqn.py``).

Exact resume. Every ``checkpoint_interval`` env steps the loop reaches a *sync
point*: episodes still running are cut (stored as truncated, so they bootstrap, and
not logged), every env is reset with a seed drawn from the run's generator, and the
checkpoint is written. A resumed run reloads that state, resets with the same
seeds and therefore continues bit-for-bit like the uninterrupted run, which goes
through the very same sync points.

Epsilon-greedy exploration has two schedules: the thesis' multiplicative decay per
finished episode, ``eps = max(eps_end, eps_start * decay**episodes)``, and a linear
one over ``exploration_fraction`` of the budget (CleanRL/SB3).
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

from learning import runs
from learning.buffers import NStepAccumulator, ReplayBuffer
from learning.checkpoint_file import CheckpointError, load_checkpoint, save_checkpoint
from learning.networks import ObsNormaliser, QNetwork
from learning.seeding import seed_everything
from learning.shaping import GeodesicProgress, exploring_start, geodesic_progress
from learning.symmetry import BatchAugmenter, uav_symmetries
from learning.td_step import TDStep, lerp_, make_adam
from sim.limits import MAX_BUFFER_SIZE, MAX_NUM_ENVS, power_of_ten


class ProgressPotential(StrEnum):
    EUCLIDEAN = "euclidean"  #: the env's own reward (progress mode: Euclidean distance)
    GEODESIC = "geodesic"  #: progress term replaced by lattice geodesic progress (UavGrid, ArmReach; learning.shaping)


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
    """progress reward's potential during training (UavGrid, ArmReach; see :mod:`learning.shaping`)."""
    random_start_fraction: float = 0.0
    """UavGrid: share of training episodes started from a random waypoint (exploring starts)."""
    policy_ema: float = 0.0
    """> 0: the saved policy is an exponential moving average of the online weights, updated
    by this fraction after every gradient step (Polyak averaging; 0 = the online net itself)."""
    symmetry_augmentation: bool = False
    """map each replayed transition by a random task symmetry (UavGrid; :mod:`learning.symmetry`)."""


@dataclass
class TrainResult:
    """What :func:`train` returns."""

    q_network: QNetwork
    normaliser: ObsNormaliser
    metrics: list[dict[str, float]]  #: one row per finished episode (runs.METRIC_FIELDS)
    steps: int  #: env steps taken
    episodes: int  #: episodes logged
    updates: int  #: gradient steps taken
    wall_time: float  #: seconds spent in this call
    run_dir: Path | None


def config_to_dict(cfg: DQNConfig) -> dict[str, Any]:
    """JSON-ready dict of a config."""
    out = dataclasses.asdict(cfg)
    out["env_kwargs"] = dict(cfg.env_kwargs)
    out["hidden"] = list(cfg.hidden)
    out["epsilon_schedule"] = str(cfg.epsilon_schedule)
    out["progress_potential"] = str(cfg.progress_potential)
    return out


def config_from_dict(raw: Mapping[str, Any]) -> DQNConfig:
    """Inverse of :func:`config_to_dict`; unknown keys are a ValueError."""
    names = {f.name for f in dataclasses.fields(DQNConfig)}
    unknown = sorted(set(raw) - names)
    if unknown:
        raise ValueError(f"unknown DQNConfig field(s): {', '.join(unknown)}")
    values = dict(raw)
    if "hidden" in values:
        values["hidden"] = tuple(int(h) for h in values["hidden"])
    if "epsilon_schedule" in values:
        values["epsilon_schedule"] = EpsilonSchedule(values["epsilon_schedule"])
    if "progress_potential" in values:
        values["progress_potential"] = ProgressPotential(values["progress_potential"])
    if "env_kwargs" in values:
        values["env_kwargs"] = dict(values["env_kwargs"])
    return DQNConfig(**values)


def make_env(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> gym.Env:
    """``gymnasium.make`` after importing ``sim`` for ``mjpath/`` ids."""
    if env_id.startswith("mjpath/"):
        importlib.import_module("sim")
        importlib.import_module("sim.envs")
    return gym.make(env_id, **dict(env_kwargs or {}))


def max_episode_steps(env: gym.Env) -> int | None:
    """The env's step limit, when it declares one."""
    if env.spec is not None and env.spec.max_episode_steps:
        return int(env.spec.max_episode_steps)
    limit = getattr(env.unwrapped, "max_steps", None)
    return int(limit) if isinstance(limit, int | np.integer) else None


def epsilon_at(cfg: DQNConfig, step: int, episode: int) -> float:
    """Exploration rate after ``step`` env steps and ``episode`` finished episodes."""
    if cfg.epsilon_schedule == EpsilonSchedule.MULTIPLICATIVE:
        return max(cfg.epsilon_end, cfg.epsilon_start * cfg.epsilon_decay**episode)
    done, budget = (step, cfg.total_steps) if cfg.total_steps else (episode, cfg.total_episodes)
    frac = min(1.0, done / max(1.0, cfg.exploration_fraction * budget))
    return cfg.epsilon_start + frac * (cfg.epsilon_end - cfg.epsilon_start)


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
    ]
    for ok, message in checks:
        if not ok:
            raise ValueError(message)


def _spaces(env: gym.Env) -> tuple[int, int]:
    if not isinstance(env.action_space, gym.spaces.Discrete):
        raise ValueError(f"DQN needs a Discrete action space, {env.spec.id} has {env.action_space}")
    space = env.observation_space
    if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
        raise ValueError(f"DQN needs a 1-D Box observation space, got {space}")
    return int(space.shape[0]), int(env.action_space.n)


def train(
    cfg: DQNConfig,
    run_dir: str | Path | None = None,
    *,
    resume: bool = False,
    progress: bool = False,
    on_sync: Callable[[int], None] | None = None,
) -> TrainResult:
    """Train a Q-network on ``cfg.env_id``; write the run folder when ``run_dir`` is given.

    Args:
        cfg: the run's configuration.
        run_dir: folder for config.json, metrics.csv, checkpoint.safetensors,
            resume.safetensors, reward.png (nothing is written when None).
        resume: continue from ``run_dir/resume.safetensors``.
        progress: show a tqdm bar on stderr.
        on_sync: called with the env-step count after each sync-point checkpoint
            (tests use it to kill a run).

    Raises:
        ValueError: impossible settings; CheckpointError: unusable resume state.
    """
    start_time = time.perf_counter()
    # --- seeding, envs ---------------------------------------------------------------
    rng = seed_everything(cfg.seed)
    torch.set_num_threads(
        min(cfg.torch_threads, int(os.environ.get("MJPATH_MAX_TORCH_THREADS", cfg.torch_threads)))
    )
    envs = [make_env(cfg.env_id, cfg.env_kwargs)]
    validate_config(cfg, max_episode_steps(envs[0]))  # before num_envs - 1 more are built
    envs += [make_env(cfg.env_id, cfg.env_kwargs) for _ in range(cfg.num_envs - 1)]
    obs_dim, n_actions = _spaces(envs[0])
    for env in envs:
        env.action_space.seed(int(rng.integers(2**31)))
    shapers = None
    if cfg.progress_potential == ProgressPotential.GEODESIC:
        shapers = [geodesic_progress(env) for env in envs]
    augment = BatchAugmenter(uav_symmetries(envs[0])) if cfg.symmetry_augmentation else None
    if cfg.random_start_fraction > 0:
        GeodesicProgress.check(envs[0], need_progress=False)

    def reset(e: int, seed: int | None = None) -> np.ndarray:
        """Reset env ``e`` (exploring start, shaping state); its normalised observation."""
        o = envs[e].reset(seed=seed)[0]
        if cfg.random_start_fraction > 0 and rng.random() < cfg.random_start_fraction:
            o = exploring_start(envs[e], rng)[0]
        if shapers is not None:
            shapers[e].reset(envs[e])
        return normalise(o)

    # --- networks, optimiser, replay -------------------------------------------------
    normalise = ObsNormaliser.from_space(envs[0].observation_space, enabled=cfg.normalize_obs)
    q_network = QNetwork(obs_dim, n_actions, cfg.hidden, dueling=cfg.dueling)
    target_network = QNetwork(obs_dim, n_actions, cfg.hidden, dueling=cfg.dueling)
    target_network.load_state_dict(q_network.state_dict())
    target_network.requires_grad_(False)
    # the policy that is saved and returned: the online net, or an average of its weights
    policy = (
        QNetwork(obs_dim, n_actions, cfg.hidden, dueling=cfg.dueling)
        if cfg.policy_ema > 0
        else q_network
    )
    if policy is not q_network:
        policy.load_state_dict(q_network.state_dict())
        policy.requires_grad_(False)
    policy_params = list(policy.parameters())
    # fused: one kernel for the whole Adam step (2.5x faster than foreach, 4x than the
    # per-tensor loop SB3 gets by default on CPU); TDStep: the step without autograd's
    # bookkeeping (learning.td_step; mjpath/benchmarks/dqn.py)
    optimizer = make_adam(q_network.parameters(), cfg.learning_rate)
    td_step = TDStep(q_network, target_network, optimizer, double_dqn=cfg.double_dqn,
                     max_grad_norm=cfg.max_grad_norm)  # fmt: skip
    buffer = ReplayBuffer(cfg.buffer_size, obs_dim)
    nstep = NStepAccumulator(cfg.n_step, cfg.gamma, cfg.num_envs, obs_dim)

    # --- counters; restored on resume --------------------------------------------------
    step = vstep = updates = episode = 0
    metrics: list[dict[str, float]] = []
    pending_losses: list[float] = []  # losses since the last logged episode
    reset_seeds: np.ndarray | None = None
    run_dir = Path(run_dir) if run_dir is not None else None
    if run_dir is not None:
        run_dir.mkdir(parents=True, exist_ok=True)
        if resume:
            state = _load_resume(run_dir / runs.RESUME_NAME, cfg)
            try:
                q_network.load_state_dict(state["q_network"])
                target_network.load_state_dict(state["target_network"])
                if policy is not q_network:
                    policy.load_state_dict(state["policy"])
                optimizer.load_state_dict(state["optimizer"])
                buffer.load_state_dict(state["buffer"])
                rng.bit_generator.state = state["rng"]
                torch.set_rng_state(state["torch_rng"])
                step, vstep, updates, episode = (
                    int(state[k]) for k in ("step", "vstep", "updates", "episode")
                )
                metrics, pending_losses = list(state["metrics"]), list(state["losses"])
                reset_seeds = np.asarray(state["reset_seeds"], np.int64)
            except (KeyError, TypeError, ValueError, RuntimeError) as exc:
                raise CheckpointError(
                    f"{run_dir / runs.RESUME_NAME} is inconsistent: {exc.__class__.__name__}: {exc}"
                ) from None
        runs.write_json_atomic(run_dir / "config.json", config_to_dict(cfg))
    elif resume:
        raise ValueError("resume needs a run_dir")

    def save(seeds: np.ndarray) -> None:
        extra = {"steps": step, "episodes": episode}
        runs.save_policy_checkpoint(
            run_dir / runs.CHECKPOINT_NAME, policy, normalise, hidden=cfg.hidden, config=config_to_dict(cfg),
            env_id=cfg.env_id, env_kwargs=dict(cfg.env_kwargs), extra=extra,
        )  # fmt: skip
        save_checkpoint(run_dir / runs.RESUME_NAME, {
            "format": runs.RESUME_FORMAT, "config": config_to_dict(cfg),
            "q_network": q_network.state_dict(), "target_network": target_network.state_dict(),
            "optimizer": optimizer.state_dict(), "buffer": buffer.state_dict(),
            "rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
            "step": step, "vstep": vstep, "updates": updates, "episode": episode,
            "metrics": metrics, "reset_seeds": seeds, "losses": list(losses),
            **({"policy": policy.state_dict()} if policy is not q_network else {}),
        })  # fmt: skip
        runs.write_metrics_csv(run_dir / "metrics.csv", metrics)

    def finished() -> bool:
        if cfg.total_steps is not None:
            return step >= cfg.total_steps
        return episode >= cfg.total_episodes

    budget = cfg.total_steps or cfg.total_episodes
    bar = tqdm(total=budget, initial=min(budget, step if cfg.total_steps else episode),
               unit="step" if cfg.total_steps else "ep", disable=not progress, dynamic_ncols=True)  # fmt: skip
    sync_every = max(1, cfg.checkpoint_interval // cfg.num_envs)  # in vector steps
    obs = np.zeros((cfg.num_envs, obs_dim), np.float32)
    ep_return = np.zeros(cfg.num_envs)
    ep_length = np.zeros(cfg.num_envs, np.int64)
    ep_success = np.zeros(cfg.num_envs, bool)
    ep_collisions = np.zeros(cfg.num_envs, np.int64)
    losses = pending_losses
    steps_at_start, t_loop = step, time.perf_counter()

    while not finished():
        # --- sync point: cut running episodes, reset every env from a drawn seed ------
        if vstep % sync_every == 0:
            if reset_seeds is None:  # not just resumed: this is a fresh sync point
                if vstep > 0:
                    buffer_add(buffer, nstep.flush(obs))
                reset_seeds = rng.integers(2**31, size=cfg.num_envs)
                if run_dir is not None and vstep > 0:
                    save(reset_seeds)
                    if on_sync is not None:
                        on_sync(step)
            for e in range(cfg.num_envs):
                obs[e] = reset(e, int(reset_seeds[e]))
            reset_seeds = None
            ep_return[:], ep_length[:], ep_success[:], ep_collisions[:] = 0, 0, False, 0

        # --- act: epsilon-greedy on the online network -------------------------------
        epsilon = epsilon_at(cfg, step, episode)
        with torch.inference_mode():
            greedy = td_step.q_values(torch.from_numpy(obs)).argmax(dim=1).numpy()
        explore = rng.random(cfg.num_envs) < epsilon
        actions = np.where(explore, rng.integers(n_actions, size=cfg.num_envs), greedy)

        # --- step every env; auto-reset by hand so the true final obs is stored -------
        real_next = np.empty_like(obs)  # raw until normalised below, all envs at once
        resets: dict[int, np.ndarray] = {}
        rewards = np.empty(cfg.num_envs, np.float32)
        terminated = np.zeros(cfg.num_envs, bool)
        truncated = np.zeros(cfg.num_envs, bool)
        for e, env in enumerate(envs):
            o, r, term, trunc, info = env.step(int(actions[e]))
            if shapers is not None:
                r = shapers[e].reward(r, info)
            real_next[e] = o
            rewards[e], terminated[e], truncated[e] = r, term, trunc
            ep_return[e] += r
            ep_length[e] += 1
            ep_success[e] |= bool(info.get("is_success", False))
            ep_collisions[e] += bool(info.get("collision", False))
            if term or trunc:
                if cfg.total_episodes is None or episode < cfg.total_episodes:
                    episode += 1
                    mean_loss = float(np.mean(losses)) if losses else float("nan")
                    losses.clear()
                    metrics.append({
                        "episode": episode, "step": step + e + 1, "return": float(ep_return[e]),
                        "length": int(ep_length[e]), "epsilon": epsilon, "loss": mean_loss,
                        "success": int(ep_success[e]), "collisions": int(ep_collisions[e]),
                    })  # fmt: skip
                    if cfg.total_episodes is not None:
                        bar.update(1)
                    if progress:
                        bar.set_postfix(ep=episode, ret=f"{ep_return[e]:.1f}", eps=f"{epsilon:.3f}",
                                        fps=f"{(step - steps_at_start) / max(1e-9, time.perf_counter() - t_loop):.0f}",
                                        refresh=False)  # fmt: skip
                resets[e] = reset(e)
                ep_return[e], ep_length[e], ep_success[e], ep_collisions[e] = 0, 0, False, 0
        real_next = normalise(real_next)
        next_obs = real_next.copy()
        for e, o in resets.items():
            next_obs[e] = o
        buffer_add(buffer, nstep.push(obs, actions, rewards, real_next, terminated, truncated))
        obs = next_obs
        step += cfg.num_envs
        vstep += 1
        if cfg.total_steps is not None:
            bar.update(cfg.num_envs)

        # --- train --------------------------------------------------------------------
        if step >= cfg.learning_starts and vstep % cfg.train_freq == 0 and len(buffer) > 0:
            if cfg.learning_rate_end is not None and cfg.total_steps is not None:
                frac = min(1.0, step / cfg.total_steps)
                lr = cfg.learning_rate + frac * (cfg.learning_rate_end - cfg.learning_rate)
                for group in optimizer.param_groups:
                    group["lr"] = lr
            for _ in range(cfg.gradient_steps):
                losses.append(_update(cfg, td_step, buffer, rng, augment))
                if policy is not q_network:
                    with torch.no_grad():
                        lerp_(policy_params, td_step.params, cfg.policy_ema)
                updates += 1

        # --- target network ---------------------------------------------------------
        if (
            step // cfg.target_update_interval
            != (step - cfg.num_envs) // cfg.target_update_interval
        ):
            if cfg.tau >= 1.0:
                target_network.load_state_dict(q_network.state_dict())
            else:
                with torch.no_grad():
                    lerp_(list(target_network.parameters()), list(q_network.parameters()), cfg.tau)

    bar.close()
    for env in envs:
        env.close()
    if run_dir is not None:
        save(rng.integers(2**31, size=cfg.num_envs))
        runs.plot_rewards(run_dir / "reward.png", [m["return"] for m in metrics],
                          title=f"{cfg.env_id} (seed {cfg.seed})")  # fmt: skip
    return TrainResult(
        policy.eval(),
        normalise,
        metrics,
        step,
        episode,
        updates,
        time.perf_counter() - start_time,
        run_dir,
    )


def buffer_add(buffer: ReplayBuffer, transitions: tuple[np.ndarray, ...]) -> None:
    if len(transitions[1]):
        buffer.add(*transitions)


def _update(
    cfg: DQNConfig,
    td_step: TDStep,
    buffer: ReplayBuffer,
    rng: np.random.Generator,
    augment: BatchAugmenter | None = None,
) -> float:
    """One gradient step on a sampled (and symmetry-mapped) batch; returns the Huber loss."""
    batch = buffer.sample(cfg.batch_size, rng)
    if augment is not None:
        obs, actions, next_obs = augment(batch.obs, batch.actions, batch.next_obs, rng)
        batch = batch._replace(obs=obs, actions=actions, next_obs=next_obs)
    return td_step(batch)


def _load_resume(path: Path, cfg: DQNConfig) -> dict[str, Any]:
    if not path.is_file():
        raise CheckpointError(f"nothing to resume: {path} does not exist")
    state = load_checkpoint(path, kind=runs.RESUME_FORMAT)
    # compared as JSON, the form the file holds (tuples come back as lists)
    ours = json.loads(json.dumps(config_to_dict(cfg)))
    saved = state.get("config")
    if saved != ours:
        diff = sorted(k for k in {*ours, *(saved or {})} if (saved or {}).get(k) != ours.get(k))
        raise CheckpointError(f"{path}: resume config differs from the saved run in: {', '.join(diff)}")
    return state
