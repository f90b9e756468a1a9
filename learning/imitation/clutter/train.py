"""DAgger on ``mjpath/UavClutter-v0``: copy the privileged expert from rays, goal and velocity.

The navigator seed's method (a local view, the A* expert, DAgger) carried to 3-D flight
in MuJoCo dynamics. The learner sees only the env's observation (goal and velocity in
the yaw frame, setpoint error, the ray fan); the expert (:mod:`.expert`) sees the
episode's true edge table. Each round:

1. **Collect** ``episodes_per_round`` episodes, each on a training cell drawn uniformly
   from ``cells`` (env options: vehicle, density, wind, ...) and a training seed
   (:func:`learning.imitation.uav.data.training_seeds`: never one of the scorecard's
   held-out seeds). At every interval the expert's action is executed with probability
   ``beta`` (round 0: ``beta = 1``, the expert's demonstrations; then
   ``beta_decay ** round``), the learner's greedy action otherwise (DAgger; Ross,
   Gordon, Bagnell, AISTATS 2011). Every visited state is labelled with the expert's
   set of optimal moves from where the setpoint is.
2. **Fit** the network on everything collected so far (:func:`learning.imitation.fit.fit_policy`,
   ``loss="optimal"``: ``-log`` of the probability mass on the optimal set), continuing
   from the last round's weights, a tenth of the episodes held out for early stopping.

The network is the DQN's :class:`learning.dqn.networks.QNetwork` on the observation
normalised by its space's bounds, so the result is an ordinary policy checkpoint
(logits as Q-values): ``mjpath evaluate`` / ``render`` and
:func:`learning.evaluation.policies.load_policy` read it, and acting is its argmax.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learning.dqn.config import max_torch_threads
from learning.dqn.networks import ObsNormaliser, QNetwork
from learning.env_ids import make_env
from learning.evaluation.harness import QPolicy
from learning.experiments import runs
from learning.imitation.clutter.expert import ClutterExpert
from learning.imitation.clutter.map_view import MapView, MapViewPolicy, MapViewSpec
from learning.imitation.fit import BCConfig, fit_policy
from learning.imitation.uav.data import training_seeds
from sim.io.atomic import write_json_atomic

ENV_ID = "mjpath/UavClutter-v0"

#: the scorecard's cells a default run trains on: the quadrotor at every density and gust
DEFAULT_CELLS = tuple(
    {"vehicle": "quadrotor", "density": d, "wind": w}
    for d in ("low", "medium", "high")
    for w in (0.0, 2.0, 4.0)
)


#: the supervised fit of every round (hidden is the config's, not this one's)
BC_DEFAULT = BCConfig(dropout=0.0, batch_size=256, max_epochs=30, patience=5, loss="optimal",
                      lr=1e-3, lr_decay=0.95)  # fmt: skip


@dataclass(frozen=True)
class ClutterDaggerConfig:
    """A DAgger run (see the module docstring). Lengths in episodes."""

    cells: tuple[Mapping[str, Any], ...] = DEFAULT_CELLS
    rounds: int = 6
    episodes_per_round: int = 400
    beta_decay: float = 0.5
    expert_margin: float = 0.1
    """the expert's extra clearance (m, :class:`~learning.imitation.clutter.expert.ClutterExpert`)."""
    map_view: MapViewSpec | None = None
    """None: the learner sees the env's observation only; a spec: that plus its
    :class:`~learning.imitation.clutter.map_view.MapView` (an online map of its own rays)."""
    hidden: tuple[int, ...] = (256, 256)
    bc: BCConfig = field(default_factory=lambda: BC_DEFAULT)
    seed: int = 0
    torch_threads: int = 1
    """the fit's threads: the run is collection-bound, and one thread keeps a seed's
    weights the same on any machine's core count"""
    eval_seed: int = 2024
    """the scorecard's seed: no training episode uses one of its layouts."""

    def __post_init__(self) -> None:
        if not self.cells:
            raise ValueError("cells: at least one training cell")
        if self.rounds < 1 or self.episodes_per_round < 10:
            raise ValueError("rounds >= 1 and episodes_per_round >= 10")
        if not 0.0 <= self.beta_decay < 1.0:
            raise ValueError(f"beta_decay: must be in [0, 1), got {self.beta_decay}")


@dataclass
class ClutterDaggerResult:
    policy: QPolicy
    rounds: list[dict[str, Any]]
    seconds: float


def _episode(env, expert: ClutterExpert, policy: QPolicy, view: MapView | None, beta: float,
             seed: int, rng: np.random.Generator) -> tuple[list, list, dict]:  # fmt: skip
    """One rollout: (the learner's inputs, optimal sets, outcome)."""
    obs, _ = env.reset(seed=int(seed))
    task = env.unwrapped.task
    expert.start(task)
    if view is not None:
        view.start(task)
    xs, opts = [], []
    while True:
        x = obs if view is None else np.concatenate([obs, view.features(task)])
        optimal = expert.optimal(task, view if view is not None and view.spec.mask else None)
        xs.append(x)
        opts.append(optimal)
        if rng.random() < beta:
            best = np.flatnonzero(optimal)
            action = int(best[0]) if len(best) else 0
        elif view is not None:  # the learner acts as it will be scored: MapViewPolicy's rule
            action = view.choose(policy.q_values(x[None, :])[0], x[-view.spec.size :])
        else:
            action = int(policy.act(x[None, :], np.zeros(1, np.int64))[0])
        if view is not None:
            view.taken(action)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return (
                xs,
                opts,
                {"success": bool(info["is_success"]), "collided": bool(info["collided"])},
            )


def imitate_clutter(cfg: ClutterDaggerConfig, out: str | Path | None = None) -> ClutterDaggerResult:
    """Run DAgger (module docstring); with ``out``, write checkpoint.safetensors and
    dagger.json (per round: beta, episodes, samples, the rollouts' success and collision
    rates, validation accuracy) there."""
    t0 = time.perf_counter()
    torch.set_num_threads(min(cfg.torch_threads, max_torch_threads(cfg.torch_threads)))
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng([cfg.seed, 31])
    envs = [make_env(ENV_ID, dict(c)) for c in cfg.cells]
    space = envs[0].observation_space
    normaliser = fine_normaliser(space, cfg.map_view)
    net = QNetwork(len(normaliser.offset), 6, cfg.hidden)
    policy = QPolicy(net, normaliser, name="dagger")
    view = None if cfg.map_view is None else MapView(cfg.map_view)
    expert = ClutterExpert(cfg.expert_margin)
    n = cfg.rounds * cfg.episodes_per_round
    seeds = training_seeds(n, stream=cfg.seed, eval_seed=cfg.eval_seed, eval_trials=1000)
    xs: list[np.ndarray] = []
    opts: list[np.ndarray] = []
    episode_of: list[int] = []
    rounds: list[dict[str, Any]] = []
    for r in range(cfg.rounds):
        beta = 1.0 if r == 0 else cfg.beta_decay**r
        outcomes = []
        for k in range(cfg.episodes_per_round):
            e = r * cfg.episodes_per_round + k
            env = envs[int(rng.integers(len(envs)))]
            x, o, outcome = _episode(env, expert, policy, view, beta, int(seeds[e]), rng)
            xs += x
            opts += o
            episode_of += [e] * len(x)
            outcomes.append(outcome)
        best = np.asarray(opts, bool)
        keep = best.any(axis=1)  # a row with no optimal move has no label (expert.optimal)
        x, best = normaliser(np.asarray(xs, np.float32))[keep], best[keep]
        y = best.argmax(axis=1)
        held = (np.asarray(episode_of)[keep] % 10) == 9
        fit = fit_policy(net, (x[~held], y[~held], best[~held]), (x[held], y[held], best[held]),
                         dataclasses.replace(cfg.bc, seed=cfg.seed + r), seeded=True)  # fmt: skip
        rounds.append({
            "round": r, "beta": beta, "episodes": cfg.episodes_per_round, "samples": len(x),
            "unlabelled": int((~keep).sum()),
            "rollout_success": float(np.mean([o["success"] for o in outcomes])),
            "rollout_collisions": float(np.mean([o["collided"] for o in outcomes])),
            "val_optimal_acc": fit.val_optimal_acc[fit.best_epoch], "epochs": len(fit.val_loss),
            "seconds": time.perf_counter() - t0,
        })  # fmt: skip
    for env in envs:
        env.close()
    policy = QPolicy(net.eval(), normaliser, name="dagger")
    if cfg.map_view is not None:
        policy = MapViewPolicy(policy, cfg.map_view, name="dagger")
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        config = {"algo": "dagger-clutter", **_config_dict(cfg)}
        runs.save_policy_checkpoint(
            out / runs.CHECKPOINT_NAME, net, normaliser, hidden=cfg.hidden, config=config,
            env_id=ENV_ID, env_kwargs=dict(cfg.cells[0]),
            extra={"algo": "dagger-clutter", "episodes": n, "samples": len(xs)},
        )  # fmt: skip
        write_json_atomic(out / "dagger.json", {"config": config, "rounds": rounds})
    return ClutterDaggerResult(policy, rounds, time.perf_counter() - t0)


def fine_normaliser(space: Any, view: MapViewSpec | None = None) -> ObsNormaliser:
    """The observation's affine map for the learner: the vector parts in metres (goal,
    m/s velocity) and quarter metres (setpoint error), not onto [-1, 1] by their clip
    bounds, so one cell near the goal moves a feature by 0.25 rather than 0.025 (with
    the bounds' scaling the network oscillated next to the goal, unable to tell the
    goal's cell from its neighbour's); the ranges onto [-1, 1]; with a ``view``, its
    0/1 features onto -1/1."""
    base = ObsNormaliser.from_space(space)
    offset, scale = base.offset.copy(), base.scale.copy()
    offset[:9] = 0.0
    scale[:6], scale[6:9] = 1.0, 0.25
    if view is not None:
        offset = np.concatenate([offset, np.full(view.size, 0.5, np.float32)])
        scale = np.concatenate([scale, np.full(view.size, 0.5, np.float32)])
    return ObsNormaliser(offset, scale)


def _config_dict(cfg: ClutterDaggerConfig) -> dict[str, Any]:
    raw = dataclasses.asdict(cfg)
    raw["cells"] = [dict(c) for c in cfg.cells]
    raw["map_view"] = None if cfg.map_view is None else cfg.map_view.to_dict()
    return raw
