"""PQN: a vectorized Q-learner with Q(lambda) returns, LayerNorm, no replay and no target net.

Gallici et al. 2024, "Simplifying Deep Temporal Difference Learning" (CleanRL's
``pqn.py`` reads the same way). One iteration of :func:`train`:

1. **Rollout.** ``num_envs`` envs (:class:`learning.pqn.envs.VecSource`) step together
   for ``rollout_steps`` vector steps, epsilon-greedy on the current network. The
   network does not change during a rollout, so ``max_a Q(s', a)`` of every next state
   is taken from the forward pass that chooses the next actions (plus one pass over the
   true final observations of the episodes that ended).
2. **Targets.** Q(lambda) returns computed backwards over the rollout
   (:func:`learning.pqn.returns.q_lambda_targets`).
3. **Learn.** ``epochs`` passes of ``minibatches`` shuffled minibatches:
   ``0.5 * (Q(s, a) - G)^2``, Adam, the gradient norm clipped, the step size annealed
   linearly to 0 (the step written out, :class:`learning.pqn.q_step.QStep`, checked
   against autograd). The rollout is then dropped.

Exact resume. Every ``checkpoint_interval`` env steps (rounded to whole rollouts) the
loop reaches a *sync point*: it draws one reset seed per env from the run's generator,
saves ``checkpoint.safetensors``, ``resume.safetensors`` (weights, Adam, generators,
counters, metrics, the drawn seeds) and the new ``metrics.csv`` rows, then resets every
env from the seeds. A resumed run loads that state and resets from the same seeds, so
its weights and metrics are byte-identical to an uninterrupted run's
(``tests/test_pqn.py``). The policy checkpoint is the DQN's format (``mjpath-dqn-v2``,
``algo: "pqn"``, ``network.layer_norm``), so ``mjpath evaluate``, ``render`` and
``report`` read it through the one loader.
"""

from __future__ import annotations

import copy
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from learning.devices import torch_device
from learning.dqn.config import max_torch_threads
from learning.dqn.networks import ObsNormaliser, QNetwork
from learning.dqn.td_step import lerp_, make_adam
from learning.experiments import runs
from learning.experiments.checkpoint_file import (
    CheckpointError,
    load_checkpoint,
    load_weights,
    save_checkpoint,
)
from learning.pqn.config import (
    PQNConfig,
    average_rate,
    config_to_dict,
    epsilon_at,
    validate_config,
)
from learning.pqn.envs import VecSource
from learning.pqn.q_step import QStep
from learning.pqn.returns import q_lambda_targets
from learning.seeding import seed_everything
from sim.io.atomic import write_json_atomic

#: the ``format`` of a PQN resume state
RESUME_FORMAT = "mjpath-pqn-resume-v1"


@dataclass
class TrainResult:
    """What :func:`train` returns."""

    q_network: QNetwork
    normaliser: ObsNormaliser
    metrics: list[dict[str, float]]  #: one row per finished episode (runs.METRIC_FIELDS)
    steps: int
    episodes: int
    updates: int
    wall_time: float  #: seconds spent in this call
    run_dir: Path | None


@dataclass
class Progress:
    """The counters of a run; saved at every sync point and restored on resume."""

    step: int = 0
    rollout: int = 0
    updates: int = 0
    episode: int = 0
    metrics: list[dict[str, float]] = field(default_factory=list)
    csv_rows: int = 0
    losses: list[float] = field(default_factory=list)  #: of the last learning phase
    reset_seeds: np.ndarray | None = None  #: set when resumed


def rollouts_of(cfg: PQNConfig) -> int:
    """Rollouts the budget buys (the last one may pass ``total_steps`` by < one rollout)."""
    return math.ceil(cfg.total_steps / (cfg.num_envs * cfg.rollout_steps))


def train(
    cfg: PQNConfig,
    run_dir: str | Path | None = None,
    *,
    resume: bool = False,
    progress: bool = False,
    on_sync: Callable[[int], None] | None = None,
    device: str = "cpu",
) -> TrainResult:
    """Train a LayerNorm Q-network with PQN on ``cfg.env_id`` (see the module docstring).

    Args:
        cfg: the run's configuration.
        run_dir: folder for config.json, metrics.csv, checkpoint.safetensors,
            resume.safetensors and TensorBoard events (nothing is written when None).
        resume: continue from ``run_dir/resume.safetensors``.
        progress: a one-line progress report on stderr at every sync point.
        on_sync: called with the env-step count after each sync point's save (tests).
        device: ``"cpu"``, ``"cuda"`` or ``"auto"`` (:func:`learning.devices.torch_device`):
            where the network acts and learns. Rollouts, targets and the symmetry
            augmentation stay in NumPy / CPU tensors; each minibatch is moved to the
            device. Checkpoints are written from CPU copies, and the returned network is
            on the CPU. Not part of the config: a run resumes on any device.

    Raises:
        ValueError: impossible settings; CheckpointError: unusable resume state.
    """
    start = time.perf_counter()
    validate_config(cfg)
    rng = seed_everything(cfg.seed)
    torch.set_num_threads(min(cfg.torch_threads, max_torch_threads(cfg.torch_threads)))
    dev = torch_device(device)
    source = VecSource(cfg)
    q = QNetwork(source.obs_dim, source.n_actions, cfg.hidden, layer_norm=cfg.layer_norm).to(dev)
    optimizer = make_adam(q.parameters(), cfg.learning_rate)
    learn = QStep(q, optimizer, max_grad_norm=cfg.max_grad_norm,
                  expert_weight=cfg.expert_margin_weight, expert_margin=cfg.expert_margin)  # fmt: skip
    policy = copy.deepcopy(q) if cfg.policy_ema > 0 else q  # what the run saves and returns
    avg_params, q_params = list(policy.parameters()), list(q.parameters())
    run = Progress()
    run_dir = Path(run_dir) if run_dir is not None else None
    if run_dir is not None:
        run_dir.mkdir(parents=True, exist_ok=True)
        if resume:
            _restore(run_dir / runs.RESUME_NAME, cfg, q, policy, optimizer, run, rng)
            runs.resume_metrics_csv(run_dir / "metrics.csv", run.metrics)
        else:
            runs.write_metrics_csv(run_dir / "metrics.csv", [])
        run.csv_rows = len(run.metrics)
        write_json_atomic(run_dir / "config.json", {"algo": "pqn", **config_to_dict(cfg)})
    elif resume:
        raise ValueError("resume needs a run_dir")
    log = _Log(run_dir, run.step if resume else None)
    n, T = cfg.num_envs, cfg.rollout_steps
    total, sync_every = rollouts_of(cfg), max(1, math.ceil(cfg.checkpoint_interval / (n * T)))
    obs = np.zeros((T, n, source.obs_dim), np.float32)
    actions = np.zeros((T, n), np.int64)
    rewards, next_values = np.zeros((T, n), np.float32), np.zeros((T, n), np.float32)
    terminated, truncated = np.zeros((T, n), bool), np.zeros((T, n), bool)
    expert = np.zeros((T, n, source.n_actions), bool) if source.label_experts else None

    while run.rollout < total:
        # --- sync point: checkpoint, then reset every env from drawn seeds ---------------
        if run.rollout % sync_every == 0:
            seeds = run.reset_seeds
            if seeds is None:
                seeds = rng.integers(2**31, size=n)
                if run_dir is not None and run.rollout > 0:
                    _save(run_dir, cfg, source, q, policy, optimizer, run, rng, seeds)
                    if on_sync is not None:
                        on_sync(run.step)
                    if progress:
                        _report(run, time.perf_counter() - start)
            source.reset_all(seeds)
            run.reset_seeds = None

        # --- rollout: the network is fixed, so the acting pass gives the next values -----
        with torch.inference_mode():
            q_now = learn.q_values(torch.from_numpy(source.obs).to(dev))
            for t in range(T):
                epsilon = epsilon_at(cfg, run.step)
                explore = rng.random(n) < epsilon
                random_actions = rng.integers(source.n_actions, size=n)
                actions[t] = np.where(explore, random_actions, q_now.argmax(dim=1).cpu().numpy())
                obs[t] = source.obs
                step = source.step(actions[t])
                q_now = learn.q_values(torch.from_numpy(source.obs).to(dev))
                values = q_now.max(dim=1).values.cpu().numpy().copy()
                if len(step.ended):
                    final = learn.q_values(torch.from_numpy(step.final_obs).to(dev))
                    values[step.ended] = final.max(dim=1).values.cpu().numpy()
                rewards[t], next_values[t] = step.reward, values
                if expert is not None:
                    expert[t] = step.expert
                terminated[t], truncated[t] = step.terminated, step.truncated
                for e, ret, length, success, collisions in step.finished:
                    run.episode += 1
                    run.metrics.append({
                        "episode": run.episode, "step": run.step + e + 1, "return": ret,
                        "length": length, "epsilon": epsilon,
                        "loss": float(np.mean(run.losses)) if run.losses else float("nan"),
                        "success": success, "collisions": collisions,
                    })  # fmt: skip
                    log.episode(ret, success, collisions)
                run.step += n
        targets = q_lambda_targets(
            rewards, terminated, truncated, next_values, cfg.gamma, cfg.q_lambda
        )

        # --- learn: epochs of shuffled minibatches, then the rollout is dropped ----------
        if cfg.anneal_lr:
            optimizer.param_groups[0]["lr"] = cfg.learning_rate * (1.0 - run.rollout / total)
        flat_obs = torch.from_numpy(obs.reshape(n * T, -1))
        flat_actions = torch.from_numpy(actions.reshape(-1))
        flat_targets = torch.from_numpy(targets.reshape(-1))
        flat_expert = None if expert is None else torch.from_numpy(expert.reshape(n * T, -1))
        run.losses = []  # this learning phase's; the episode rows of the next rollout average them
        for _ in range(cfg.epochs):
            for batch in np.array_split(rng.permutation(n * T), cfg.minibatches):
                index = torch.from_numpy(batch)
                o, a = flat_obs[index], flat_actions[index]
                labels = None if flat_expert is None else flat_expert[index]
                if source.augment is not None:
                    o, a, labels = source.augment.states(o, a, labels, rng)
                o, a, target = o.to(dev), a.to(dev), flat_targets[index].to(dev)
                labels = None if labels is None else labels.to(dev)
                loss = learn(o, a, target, labels)  # the gradient step (learning.pqn.q_step)
                if policy is not q:  # the averaged policy follows (one foreach call)
                    lerp_(avg_params, q_params, average_rate(cfg, run.updates))
                run.updates += 1
                run.losses.append(loss)
        log.rollout(run, cfg, optimizer.param_groups[0]["lr"], time.perf_counter())
        run.rollout += 1

    source.close()
    log.close()
    if dev.type != "cpu":  # the returned networks live on the CPU (Module.cpu moves in place);
        q.cpu()  # the last save copies the optimizer's state to the CPU itself (_on_cpu)
        policy.cpu()
    policy.eval()
    if run_dir is not None:
        _save(run_dir, cfg, source, q, policy, optimizer, run, rng, rng.integers(2**31, size=n))
        runs.plot_rewards(run_dir / "reward.png", [m["return"] for m in run.metrics],
                          title=f"{cfg.env_id} PQN (seed {cfg.seed})")  # fmt: skip
    return TrainResult(policy, source.normalise, run.metrics, run.step, run.episode, run.updates,
                       time.perf_counter() - start, run_dir)  # fmt: skip


def _save(run_dir: Path, cfg: PQNConfig, source: VecSource, q: QNetwork, policy: QNetwork,
          optimizer: torch.optim.Optimizer, run: Progress, rng: np.random.Generator,
          seeds: np.ndarray) -> None:  # fmt: skip
    """The new metrics.csv rows, the policy checkpoint and the resume state of a sync point."""
    runs.append_metrics_csv(run_dir / "metrics.csv", run.metrics[run.csv_rows :])
    run.csv_rows = len(run.metrics)
    config = config_to_dict(cfg)
    runs.save_policy_checkpoint(
        run_dir / runs.CHECKPOINT_NAME, _on_cpu(policy), source.normalise, hidden=cfg.hidden, config=config,
        env_id=cfg.env_id, env_kwargs=dict(cfg.env_kwargs),
        extra={"algo": "pqn", "steps": run.step, "episodes": run.episode},
    )  # fmt: skip
    save_checkpoint(run_dir / runs.RESUME_NAME, {
        "format": RESUME_FORMAT, "config": config, "q_network": _on_cpu(q.state_dict()),
        "policy": _on_cpu(policy.state_dict()),
        "optimizer": _on_cpu(optimizer.state_dict()), "rng": rng.bit_generator.state,
        "torch_rng": torch.get_rng_state(), "step": run.step, "rollout": run.rollout,
        "updates": run.updates, "episode": run.episode, "metrics": runs.metrics_to_state(run.metrics),
        "losses": list(run.losses), "reset_seeds": seeds,
    })  # fmt: skip


def _restore(path: Path, cfg: PQNConfig, q: QNetwork, policy: QNetwork, optimizer: torch.optim.Optimizer,
             run: Progress, rng: np.random.Generator) -> None:  # fmt: skip
    """Load a sync point's resume state into the network, Adam, ``run`` and ``rng``."""
    if not path.is_file():
        raise CheckpointError(f"nothing to resume: {path} does not exist")
    state = load_checkpoint(path, kind=RESUME_FORMAT)
    ours = json.loads(json.dumps(config_to_dict(cfg)))
    saved = state.get("config")
    if saved != ours:
        diff = sorted(k for k in ours if not isinstance(saved, dict) or saved.get(k) != ours[k])
        raise CheckpointError(
            f"{path}: resume config differs from the saved run in: {', '.join(diff)}"
        )
    try:
        load_weights(q, state["q_network"], "q_network")
        load_weights(policy, state["policy"], "policy")
        optimizer.load_state_dict(state["optimizer"])
        rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"])
        run.step, run.rollout, run.updates, run.episode = (
            int(state[k]) for k in ("step", "rollout", "updates", "episode")
        )
        run.metrics, run.losses = (
            runs.metrics_from_state(state["metrics"], path),
            [float(x) for x in state["losses"]],
        )
        run.reset_seeds = np.asarray(state["reset_seeds"], np.int64)
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise CheckpointError(f"{path} is inconsistent: {exc.__class__.__name__}: {exc}") from None


def _on_cpu(tree: Any) -> Any:
    """``tree`` (a module, or nested dicts / lists of tensors) with its tensors on the CPU:
    the same objects when they are there already, so a CPU run saves what it always did."""
    if isinstance(tree, nn.Module):
        on_cpu = all(p.device.type == "cpu" for p in tree.parameters())
        return tree if on_cpu else copy.deepcopy(tree).cpu()
    if isinstance(tree, torch.Tensor):
        return tree.detach().cpu()
    if isinstance(tree, dict):
        return {k: _on_cpu(v) for k, v in tree.items()}
    if isinstance(tree, list | tuple):
        return type(tree)(_on_cpu(v) for v in tree)
    return tree


def _report(run: Progress, seconds: float) -> None:
    import sys

    recent = run.metrics[-200:]
    found = np.mean([m["success"] for m in recent]) if recent else float("nan")
    print(f"pqn: {run.step} steps, {run.episode} episodes, success {found:.1%} (last 200), "
          f"{seconds:.0f} s", file=sys.stderr)  # fmt: skip


class _Log:
    """TensorBoard points every ``log_interval`` env steps (nothing without a run folder).

    Tags as the DQN's (:mod:`learning.dqn.train_log`): ``rollout/ep_return``,
    ``rollout/success_rate``, ``rollout/collisions``, ``train/loss``, ``train/epsilon``,
    ``train/learning_rate``, ``time/steps_per_s``. Nothing here draws from the run's
    generators, so logging leaves the run as it is.
    """

    def __init__(self, run_dir: Path | None, purge_step: int | None) -> None:
        self.writer = None
        if run_dir is not None:
            from torch.utils.tensorboard import SummaryWriter

            self.writer = SummaryWriter(str(run_dir), purge_step=purge_step)
        self.returns: list[float] = []
        self.success: list[int] = []
        self.collisions: list[int] = []
        self.last_step, self.last_time = None, time.perf_counter()

    def episode(self, ret: float, success: int, collisions: int) -> None:
        self.returns.append(ret)
        self.success.append(success)
        self.collisions.append(collisions)

    def rollout(self, run: Progress, cfg: PQNConfig, lr: float, now: float) -> None:
        if self.writer is None:
            return
        if self.last_step is None:
            self.last_step = run.step - cfg.num_envs * cfg.rollout_steps
        if run.step // cfg.log_interval == self.last_step // cfg.log_interval:
            return
        w, s = self.writer, run.step
        if self.returns:
            w.add_scalar("rollout/ep_return", float(np.mean(self.returns)), s)
            w.add_scalar("rollout/success_rate", float(np.mean(self.success)), s)
            w.add_scalar("rollout/collisions", float(np.mean(self.collisions)), s)
        if run.losses:
            w.add_scalar("train/loss", float(np.mean(run.losses)), s)
        w.add_scalar("train/epsilon", epsilon_at(cfg, s), s)
        w.add_scalar("train/learning_rate", lr, s)
        w.add_scalar("time/steps_per_s", (s - self.last_step) / max(1e-9, now - self.last_time), s)
        self.returns.clear()
        self.success.clear()
        self.collisions.clear()
        self.last_step, self.last_time = s, now

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
