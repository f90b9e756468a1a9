"""Imitation of the exact lattice expert on the 3-D UAV task with a local 3x3x3 patch.

The GridNav pipeline (:mod:`learning.imitation.gridnav`) carried to the UAV lattice of
``mjpath/UavSensor-v0``. With ``layout="d4", delta=0.5`` its scenes are, seed for
seed, those of ``mjpath/UavGrid-D4-v0`` (same ``random_scene`` call on the same
generator); only the observation differs.

* **Features** (:class:`UavFeatures`), in this order:

  =============  ========  ======================================================
  block          length    meaning
  =============  ========  ======================================================
  goal vector    3         env obs 0-2, ``(g - a) / lambda``
  patch          27        env obs 3-29: the robot sphere collides at waypoint
                           ``a + delta (i, j, k)`` (MuJoCo, ``World.occupancy``),
                           C order, outside the workspace = 1
  rays           14        env obs 30-43 (optional): rangefinders / range
  history        ``6 k``   last ``k`` attempted actions one-hot, oldest first,
                           zero blocks before the k-th step (optional)
  visits         27        arrivals at each patch waypoint so far (current one
                           included), ``min(n, 3) / 3``; outside = 0 (optional)
  refused        6         1 for each thesis move already refused from this
                           waypoint in this episode (a bump memory; optional)
  =============  ========  ======================================================

* **Expert** (:class:`LatticeExpert`): the breadth-first distance field of
  :func:`sim.core.lattice_graph.distance_field` on the episode's own edge table
  (``task.plus``: swept segments checked by MuJoCo, the step rule's edges); the
  label is :func:`sim.uav.planning.thesis_action_towards` (first optimal action in
  action order) and every action that goes one move closer is *optimal*.
* **Data** (:func:`collect`): episodes on env seeds, ``beta`` = probability that
  the expert's action is executed (1 = expert demonstrations, BC; below 1 = DAgger
  rollouts); every visited state is labelled by the expert from where it is.
* **Learner** (:class:`UavPolicyNet`, trained by :func:`learning.imitation.fit.fit_policy`),
  **policy** (:class:`UavImitationPolicy`, the ``learning.evaluation.harness.Policy``
  protocol: ``reset(slot, env, obs, info)`` / ``act(obs, slots)``, with the
  history and visit memory per slot), and :func:`to_dqn_checkpoint`: a memoryless
  policy exported as a DQN checkpoint (logits as Q-values). The policy's own
  checkpoint (``mjpath-imitation-uav-v2``, memory included) loads through
  :func:`learning.evaluation.policies.load_policy` in ``mjpath evaluate --checkpoint`` and
  ``mjpath render --checkpoint``.
* **Modules**: :mod:`.policy` (features, network, policy, export), :mod:`.data`
  (expert, seeds, datasets, :func:`collect`), :mod:`.eval` (held-out metrics,
  :func:`~learning.imitation.uav.eval.evaluate_uav`); this module runs the
  experiment (:func:`imitate_uav`).
* **Seeds**: :func:`training_seeds` never returns a seed of the evaluation trials
  (``learning.evaluation.harness.trial_seeds(eval_seed, r, eval_trials)`` for r < 3).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch

from learning.env_ids import make_env
from learning.imitation.fit import BCConfig, fit_policy
from learning.imitation.uav.data import UavDataset, collect, training_seeds
from learning.imitation.uav.policy import (
    D4_KWARGS,
    ENV_ID,
    UavFeatures,
    UavImitationPolicy,
    UavPolicyNet,
)

# ----------------------------------------------------------------------------- runs


@dataclass(frozen=True)
class UavImitateConfig:
    """One UAV imitation experiment.

    Attributes:
        algo: ``"bc"`` or ``"dagger"``.
        env_kwargs: ``mjpath/UavSensor-v0`` arguments (default: D4, delta 0.5).
        train_scenes: expert demonstration episodes (seed stream 0).
        val_scenes: validation demonstrations (stream 1).
        features: input layout.
        bc: network and fit settings (``BCConfig.hidden``, ``loss`` ...).
        iterations: DAgger rounds; each rolls out on ``fresh_scenes`` new scenes
            (stream 2 + round), mixing ``beta * beta_decay**round``.
        beta, beta_decay, fresh_scenes: see ``iterations``.
        seed: DAgger mixing draws.
        eval_seed: the evaluation trials' seed (their seeds are never trained on).
    """

    algo: str = "dagger"
    env_kwargs: dict = field(default_factory=lambda: dict(D4_KWARGS))
    train_scenes: int = 2000
    val_scenes: int = 200
    features: UavFeatures = field(default_factory=UavFeatures)
    bc: BCConfig = field(
        default_factory=lambda: BCConfig(
            hidden=(256, 256),
            dropout=0.1,
            lr=2e-3,
            batch_size=256,
            max_epochs=40,
            patience=5,
            loss="optimal",
        )
    )
    iterations: int = 4
    beta: float = 0.5
    beta_decay: float = 0.5
    fresh_scenes: int = 1000
    seed: int = 0
    eval_seed: int = 0

    def __post_init__(self) -> None:
        if self.algo not in ("bc", "dagger"):
            raise ValueError(f"algo must be 'bc' or 'dagger', got {self.algo!r}")
        if self.train_scenes < 1 or self.val_scenes < 1:
            raise ValueError("train_scenes and val_scenes must be >= 1")


@dataclass
class UavImitateResult:
    net: UavPolicyNet
    data: UavDataset
    rounds: list[dict]
    seconds: float


def imitate_uav(cfg: UavImitateConfig) -> UavImitateResult:
    """Expert demonstrations, BC, then (``dagger``) rounds of rollout-label-aggregate-refit."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(cfg.seed)
    seeds = lambda stream, k: training_seeds(k, stream, cfg.eval_seed)  # noqa: E731
    kw = cfg.env_kwargs
    train, _ = collect(
        seeds(0, cfg.train_scenes), None, cfg.features, beta=1.0, rng=rng, env_kwargs=kw
    )
    val, _ = collect(seeds(1, cfg.val_scenes), None, cfg.features, beta=1.0, rng=rng, env_kwargs=kw)
    probe = make_env(ENV_ID, kw)
    torch.manual_seed(cfg.bc.seed)
    net = UavPolicyNet.for_env(probe, cfg.features, cfg.bc.hidden, cfg.bc.dropout)
    probe.close()
    res = fit_policy(net, train.arrays(), val.arrays(), cfg.bc, seeded=True)
    rounds = [_round_stats(-1, 1.0, len(train), len(train), None, res)]
    data = train
    for i in range(cfg.iterations if cfg.algo == "dagger" else 0):
        beta = cfg.beta * cfg.beta_decay**i
        policy = UavImitationPolicy(res.net, mask_blocked=True)
        new, stats = collect(
            seeds(2 + i, cfg.fresh_scenes), policy, cfg.features, beta=beta, rng=rng, env_kwargs=kw
        )
        data = data.concat(new)
        res = fit_policy(res.net, data.arrays(), val.arrays(), cfg.bc)
        rounds.append(_round_stats(i, beta, len(new), len(data), stats, res))
    return UavImitateResult(res.net, data, rounds, time.perf_counter() - t0)


def _round_stats(i: int, beta: float, new: int, total: int, stats, res) -> dict:
    return {
        "round": i,
        "beta": beta,
        "new_samples": new,
        "total_samples": total,
        "rollout_success": None if stats is None else float(stats.success.mean()),
        "val_optimal_acc": res.val_optimal_acc[res.best_epoch],
        "epochs": len(res.val_loss),
        "seconds": res.seconds,
    }
