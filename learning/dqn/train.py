"""Deep Q-learning (Mnih et al. 2015) with an optional Double-DQN target (van Hasselt et al. 2016).

Read :func:`train` top to bottom: seeding, envs (:class:`Collector`), networks and
replay (:class:`Learner`), then one loop of named steps: at a sync point
checkpoint and reset, act, step the envs, store the (n-step) transitions, log the
finished episodes, train, update the target network, and write the TensorBoard
points and periodic evaluations (:mod:`learning.dqn.train_log`). The configuration is
:class:`learning.dqn.config.DQNConfig`. The UavGrid ids collect on their batched
vector env, every other env on a plain list stepped in turn
(:func:`learning.dqn.collector.make_collector`); both give the same run.

Exact resume. Every ``checkpoint_interval`` env steps the loop reaches a *sync
point*: episodes still running are cut (stored as truncated, so they bootstrap, and
not logged), every env is reset with a seed drawn from the run's generator, and the
checkpoint is written and the episodes since the last one are appended to
``metrics.csv``. A resumed run reloads that state, cuts ``metrics.csv`` back to the
sync point's rows, resets with the same seeds and therefore continues bit-for-bit like
the uninterrupted run, which goes through the very same sync points (the same
metrics.csv bytes, too).

Epsilon-greedy exploration has two schedules: the thesis' multiplicative decay per
finished episode, ``eps = max(eps_end, eps_start * decay**episodes)``, and a linear
one over ``exploration_fraction`` of the budget (CleanRL/SB3).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from learning.dqn.buffers import NStepAccumulator, ReplayBuffer
from learning.dqn.collector import Collector, VectorCollector, make_collector
from learning.dqn.config import (
    DQNConfig,
    config_to_dict,
    epsilon_at,
    max_torch_threads,
)
from learning.dqn.networks import ObsNormaliser, QNetwork
from learning.dqn.symmetry import BatchAugmenter
from learning.dqn.td_step import TDStep, lerp_, make_adam
from learning.dqn.train_log import TrainLog
from learning.experiments import runs
from learning.experiments.checkpoint_file import (
    CheckpointError,
    load_checkpoint,
    load_weights,
    save_checkpoint,
)
from learning.seeding import seed_everything
from sim.io.atomic import write_json_atomic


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


@dataclass
class Progress:
    """The counters of a run; saved at every sync point and restored on resume."""

    step: int = 0  #: env steps taken
    vstep: int = 0  #: vector steps taken
    updates: int = 0  #: gradient steps taken
    episode: int = 0  #: episodes logged
    metrics: list[dict[str, float]] = field(default_factory=list)  #: one row per episode
    losses: list[float] = field(default_factory=list)  #: losses since the last logged episode
    reset_seeds: np.ndarray | None = None  #: set when resumed: the sync point's reset seeds
    csv_rows: int = 0  #: rows of ``metrics`` already in metrics.csv

    def finished(self, cfg: DQNConfig) -> bool:
        if cfg.total_steps is not None:
            return self.step >= cfg.total_steps
        return self.episode >= cfg.total_episodes


class Learner:
    """Online, target and (optionally averaged) policy networks, Adam, the replay buffer."""

    def __init__(self, cfg: DQNConfig, obs_dim: int, n_actions: int) -> None:
        self.cfg = cfg
        make = lambda: QNetwork(obs_dim, n_actions, cfg.hidden, dueling=cfg.dueling)  # noqa: E731
        self.q_network, self.target_network = make(), make()
        self.target_network.load_state_dict(self.q_network.state_dict())
        self.target_network.requires_grad_(False)
        # the policy that is saved and returned: the online net, or an average of its weights
        self.policy = make() if cfg.policy_ema > 0 else self.q_network
        if self.averaged:
            self.policy.load_state_dict(self.q_network.state_dict())
            self.policy.requires_grad_(False)
        self.policy_params = list(self.policy.parameters())
        # fused: one kernel for the whole Adam step (2.5x faster than foreach, 4x than the
        # per-tensor loop SB3 gets by default on CPU); TDStep: the step without autograd's
        # bookkeeping (learning.dqn.td_step; mjpath/benchmarks/dqn.py)
        self.optimizer = make_adam(self.q_network.parameters(), cfg.learning_rate)
        self.td_step = TDStep(self.q_network, self.target_network, self.optimizer,
                              double_dqn=cfg.double_dqn, max_grad_norm=cfg.max_grad_norm,
                              expert_weight=cfg.expert_margin_weight,
                              expert_margin=cfg.expert_margin)  # fmt: skip
        # expert_margin_weight > 0: every transition keeps its lattice expert's actions
        labels = n_actions if cfg.expert_margin_weight > 0 else 0
        self.buffer = ReplayBuffer(cfg.buffer_size, obs_dim, expert_actions=labels)
        self.nstep = NStepAccumulator(cfg.n_step, cfg.gamma, cfg.num_envs, obs_dim, labels)

    @property
    def averaged(self) -> bool:
        return self.policy is not self.q_network

    def store(self, transitions: tuple[np.ndarray, ...]) -> None:
        """Push a vector step's 1-step transitions; store the n-step ones that completed."""
        _buffer_add(self.buffer, self.nstep.push(*transitions))

    def flush(self, obs: np.ndarray) -> None:
        """Cut every running episode (sync point): store its pending n-step transitions."""
        _buffer_add(self.buffer, self.nstep.flush(obs))

    def train(
        self, progress: Progress, rng: np.random.Generator, augment: BatchAugmenter | None
    ) -> list[float]:
        """A training phase after a vector step, when one is due (``train_freq``); its losses."""
        cfg = self.cfg
        if (
            progress.step < cfg.learning_starts
            or progress.vstep % cfg.train_freq
            or not len(self.buffer)
        ):
            return []
        if cfg.learning_rate_end is not None and cfg.total_steps is not None:
            frac = min(1.0, progress.step / cfg.total_steps)
            for group in self.optimizer.param_groups:
                group["lr"] = cfg.learning_rate + frac * (cfg.learning_rate_end - cfg.learning_rate)
        losses = []
        for _ in range(cfg.gradient_steps):
            batch = self.buffer.sample(cfg.batch_size, rng)
            if augment is not None:
                batch = augment.batch(batch, rng)
            losses.append(self.td_step(batch))
            if self.averaged:
                with torch.no_grad():
                    lerp_(self.policy_params, self.td_step.params, cfg.policy_ema)
            progress.updates += 1
        progress.losses += losses
        return losses

    def update_target(self, step: int) -> None:
        """Copy (or Polyak-average) into the target network when an interval was crossed."""
        cfg = self.cfg
        if (
            step // cfg.target_update_interval
            == (step - cfg.num_envs) // cfg.target_update_interval
        ):
            return
        if cfg.tau >= 1.0:
            self.target_network.load_state_dict(self.q_network.state_dict())
        else:
            with torch.no_grad():
                lerp_(
                    list(self.target_network.parameters()),
                    list(self.q_network.parameters()),
                    cfg.tau,
                )

    def state_dict(self) -> dict[str, Any]:
        return {
            "q_network": self.q_network.state_dict(),
            "target_network": self.target_network.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "buffer": self.buffer.state_dict(),
            **({"policy": self.policy.state_dict()} if self.averaged else {}),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        load_weights(self.q_network, state["q_network"], "q_network")
        load_weights(self.target_network, state["target_network"], "target_network")
        if self.averaged:
            load_weights(self.policy, state["policy"], "policy")
        self.optimizer.load_state_dict(state["optimizer"])
        self.buffer.load_state_dict(state["buffer"])


def train(
    cfg: DQNConfig,
    run_dir: str | Path | None = None,
    *,
    resume: bool = False,
    progress: bool = False,
    on_sync: Callable[[int], None] | None = None,
    vector_env: bool | None = None,
) -> TrainResult:
    """Train a Q-network on ``cfg.env_id``; write the run folder when ``run_dir`` is given.

    Args:
        cfg: the run's configuration.
        run_dir: folder for config.json, metrics.csv, checkpoint.safetensors,
            resume.safetensors, reward.png, TensorBoard events (nothing is written
            when None).
        resume: continue from ``run_dir/resume.safetensors``.
        progress: show a tqdm bar on stderr.
        on_sync: called with the env-step count after each sync-point checkpoint
            (tests use it to kill a run).
        vector_env: collect on the batched vector env (True) or a list of envs (False);
            None picks the vector env where it supports the run. Either gives the same
            run; the switch is for tests and benchmarks.

    Raises:
        ValueError: impossible settings; CheckpointError: unusable resume state.
    """
    start_time = time.perf_counter()
    # --- seeding, envs, networks, replay -----------------------------------------------
    rng = seed_everything(cfg.seed)
    torch.set_num_threads(min(cfg.torch_threads, max_torch_threads(cfg.torch_threads)))
    collector = make_collector(cfg, rng, vector_env)
    learner = Learner(cfg, collector.obs_dim, collector.n_actions)
    run = Progress()
    run_dir = Path(run_dir) if run_dir is not None else None
    if run_dir is not None:
        run_dir.mkdir(parents=True, exist_ok=True)
        if resume:
            _restore(run_dir / runs.RESUME_NAME, cfg, learner, run, rng)
            runs.resume_metrics_csv(run_dir / "metrics.csv", run.metrics)
        else:
            runs.write_metrics_csv(run_dir / "metrics.csv", [])
        run.csv_rows = len(run.metrics)
        write_json_atomic(run_dir / "config.json", config_to_dict(cfg))
    elif resume:
        raise ValueError("resume needs a run_dir")
    log = TrainLog(cfg, run_dir, run.step, purge_step=run.step if resume else None)

    budget = cfg.total_steps or cfg.total_episodes
    bar = tqdm(total=budget, initial=min(budget, run.step if cfg.total_steps else run.episode),
               unit="step" if cfg.total_steps else "ep", disable=not progress, dynamic_ncols=True)  # fmt: skip
    sync_every = max(1, cfg.checkpoint_interval // cfg.num_envs)  # in vector steps
    steps_at_start, t_loop = run.step, time.perf_counter()

    while not run.finished(cfg):
        # --- sync point: cut running episodes, checkpoint, reset every env from drawn seeds
        if run.vstep % sync_every == 0:
            seeds = run.reset_seeds
            if seeds is None:  # not just resumed: this is a fresh sync point
                if run.vstep > 0:
                    learner.flush(collector.obs)
                seeds = rng.integers(2**31, size=cfg.num_envs)
                if run_dir is not None and run.vstep > 0:
                    _save(run_dir, cfg, collector, learner, run, rng, seeds)
                    if on_sync is not None:
                        on_sync(run.step)
            collector.reset_all(seeds)
            run.reset_seeds = None
            log.restart(run.step)

        # --- act, step, store --------------------------------------------------------
        epsilon = epsilon_at(cfg, run.step, run.episode)
        transitions, finished = collector.step(collector.act(learner.td_step, epsilon))
        learner.store(transitions)

        # --- log the finished episodes ---------------------------------------------------
        for e, ret, length, success, collisions in finished:
            if cfg.total_episodes is not None and run.episode >= cfg.total_episodes:
                continue
            run.episode += 1
            run.metrics.append({
                "episode": run.episode, "step": run.step + e + 1, "return": ret, "length": length,
                "epsilon": epsilon, "loss": float(np.mean(run.losses)) if run.losses else float("nan"),
                "success": success, "collisions": collisions,
            })  # fmt: skip
            run.losses.clear()
            log.episode(ret, length, success, collisions)
            if cfg.total_episodes is not None:
                bar.update(1)
            if progress:
                fps = (run.step - steps_at_start) / max(1e-9, time.perf_counter() - t_loop)
                bar.set_postfix(ep=run.episode, ret=f"{ret:.1f}", eps=f"{epsilon:.3f}", fps=f"{fps:.0f}",
                                refresh=False)  # fmt: skip
        run.step += cfg.num_envs
        run.vstep += 1
        if cfg.total_steps is not None:
            bar.update(cfg.num_envs)

        # --- train, target network -------------------------------------------------------
        log.losses(learner.train(run, rng, collector.augment))
        learner.update_target(run.step)

        # --- TensorBoard: training scalars, periodic greedy evaluation -------------------
        if log.point_due(run.step, cfg.num_envs):
            lr = learner.optimizer.param_groups[0]["lr"]
            log.point(run.step, epsilon, lr, learner.td_step, collector.obs)
        if log.evaluation_due(run.step, cfg.num_envs):
            log.evaluation(run.step, learner.policy, collector.normalise)

    bar.close()
    collector.close()
    log.close()
    if run_dir is not None:
        _save(run_dir, cfg, collector, learner, run, rng, rng.integers(2**31, size=cfg.num_envs))
        runs.plot_rewards(run_dir / "reward.png", [m["return"] for m in run.metrics],
                          title=f"{cfg.env_id} (seed {cfg.seed})")  # fmt: skip
    return TrainResult(learner.policy.eval(), collector.normalise, run.metrics, run.step,
                       run.episode, run.updates, time.perf_counter() - start_time, run_dir)  # fmt: skip


def _buffer_add(buffer: ReplayBuffer, transitions: tuple[np.ndarray, ...]) -> None:
    if len(transitions[1]):
        buffer.add(*transitions)


def _save(run_dir: Path, cfg: DQNConfig, collector: Collector | VectorCollector, learner: Learner, run: Progress,
          rng: np.random.Generator, seeds: np.ndarray) -> None:  # fmt: skip
    """The new rows of metrics.csv, the policy checkpoint and the resume state of a sync point."""
    runs.append_metrics_csv(run_dir / "metrics.csv", run.metrics[run.csv_rows :])
    run.csv_rows = len(run.metrics)
    runs.save_policy_checkpoint(
        run_dir / runs.CHECKPOINT_NAME, learner.policy, collector.normalise, hidden=cfg.hidden,
        config=config_to_dict(cfg), env_id=cfg.env_id, env_kwargs=dict(cfg.env_kwargs),
        extra={"steps": run.step, "episodes": run.episode},
    )  # fmt: skip
    save_checkpoint(run_dir / runs.RESUME_NAME, {
        "format": runs.RESUME_FORMAT, "config": config_to_dict(cfg), **learner.state_dict(),
        "rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state(),
        "step": run.step, "vstep": run.vstep, "updates": run.updates, "episode": run.episode,
        "metrics": runs.metrics_to_state(run.metrics), "reset_seeds": seeds, "losses": list(run.losses),
    })  # fmt: skip


def _restore(path: Path, cfg: DQNConfig, learner: Learner, run: Progress,
             rng: np.random.Generator) -> None:  # fmt: skip
    """Load a sync point's resume state into ``learner``, ``run`` and ``rng``."""
    if not path.is_file():
        raise CheckpointError(f"nothing to resume: {path} does not exist")
    state = load_checkpoint(path, kind=runs.RESUME_FORMAT)
    # compared as JSON, the form the file holds (tuples come back as lists); a field added
    # since the run was saved counts as its default (defaults keep the old behaviour)
    ours = json.loads(json.dumps(config_to_dict(cfg)))
    saved = state.get("config")
    if isinstance(saved, dict):
        defaults = json.loads(json.dumps(config_to_dict(DQNConfig())))
        saved = {**{k: defaults[k] for k in ours if k not in saved}, **saved}
    if saved != ours:
        diff = sorted(k for k in {*ours, *(saved or {})} if (saved or {}).get(k) != ours.get(k))
        raise CheckpointError(
            f"{path}: resume config differs from the saved run in: {', '.join(diff)}"
        )
    try:
        learner.load_state_dict(state)
        rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"])
        run.step, run.vstep, run.updates, run.episode = (
            int(state[k]) for k in ("step", "vstep", "updates", "episode")
        )
        run.metrics, run.losses = (
            runs.metrics_from_state(state["metrics"], path),
            list(state["losses"]),
        )
        run.reset_seeds = np.asarray(state["reset_seeds"], np.int64)
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise CheckpointError(f"{path} is inconsistent: {exc.__class__.__name__}: {exc}") from None
