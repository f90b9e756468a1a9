"""Imitation of the A* expert on GridNav: behaviour cloning, DAgger, the experiment.

The expert, its datasets and the split by map are in :mod:`.data`, the network in
:mod:`.policy`, the fit loop (:func:`~learning.imitation.fit.fit_policy`,
:class:`~learning.imitation.fit.BCConfig`) in :mod:`learning.imitation.fit`.

* **Behaviour cloning** (:func:`train_bc`): an MLP policy (the seed's 11-64-32-4 with
  ReLU and dropout 0.2 by default) fitted by :func:`fit_policy`: Adam with
  exponential learning-rate decay, early stopping on the validation loss.
  ``loss="label"`` is cross-entropy on the expert's move; ``loss="optimal"`` is
  ``-log sum_{a optimal} p(a)``, which does not punish an equally short move that
  A*'s tie-breaking did not pick.
* **DAgger** (:func:`dagger`; Ross, Gordon, Bagnell, "A Reduction of Imitation
  Learning and Structured Prediction to No-Regret Online Learning", AISTATS 2011):
  roll out the mixture ``beta_i * expert + (1 - beta_i) * learner`` on the training
  maps, label every visited state with the expert from that state, aggregate,
  retrain.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from dataclasses import dataclass

import numpy as np
import torch

from learning.imitation.fit import BCConfig, BCResult, fit_policy
from learning.imitation.gridnav.data import Expert, NavDataset, expert_dataset, split_by_map
from learning.imitation.gridnav.policy import PolicyMLP, policy_actions
from sim.gridnav.maps import GridMap, GridNavSim, ObsSpec, map_seeds, maps_from_seeds

# ----------------------------------------------------------------------------- BC


def train_bc(
    train: NavDataset, val: NavDataset, cfg: BCConfig, init: PolicyMLP | None = None
) -> BCResult:
    """Fit a policy on ``train``; keep the weights of the best validation epoch."""
    if len(train) == 0 or len(val) == 0:
        raise ValueError("train_bc needs non-empty train and validation sets")
    if train.spec != val.spec:
        raise ValueError("train and validation sets have different feature layouts")
    t0 = time.perf_counter()
    torch.manual_seed(cfg.seed)
    net = (
        copy.deepcopy(init) if init is not None else PolicyMLP(train.spec, cfg.hidden, cfg.dropout)
    )
    res = fit_policy(
        net, (train.X, train.y, train.optimal), (val.X, val.y, val.optimal), cfg, seeded=True
    )
    res.seconds = time.perf_counter() - t0
    return res


# ----------------------------------------------------------------------------- DAgger


@dataclass(frozen=True)
class DAggerConfig:
    """DAgger settings.

    Attributes:
        iterations: rollout-aggregate-retrain rounds after the initial BC fit.
        beta: expert mixing probability in the first round; round ``i`` (from 0)
            uses ``beta * beta_decay**i`` (per step, per episode independently).
        beta_decay: see ``beta``.
        rollout_steps: steps per rollout episode.
        warm_start: retrain from the previous weights (else from scratch).
        mask_blocked: the learner never picks a blocked move during rollouts.
        seed: Generator seed for the mixing draws.
        fresh_maps: 0 = roll out on the training maps every round; n > 0 = roll
            out on n new maps per round, seeds ``map_seeds(fresh_root, ...)`` (more
            map diversity, the expert labels them like any other).
        fresh_root: seed root of those maps (must differ from the held-out root).
    """

    iterations: int = 5
    beta: float = 0.5
    beta_decay: float = 0.5
    rollout_steps: int = 50
    warm_start: bool = True
    mask_blocked: bool = True
    seed: int = 0
    fresh_maps: int = 0
    fresh_root: int = 1


@dataclass
class DAggerResult:
    """Final policy, the aggregated data and per-round statistics."""

    net: PolicyMLP
    data: NavDataset
    rounds: list[dict]


def _unique_rows(ds: NavDataset) -> NavDataset:
    """Drop repeated (map, features) samples, keeping the first (loops repeat states)."""
    key = np.concatenate([ds.map_ids[:, None].astype(np.float32), ds.X], axis=1)
    _, first = np.unique(
        np.ascontiguousarray(key).view(np.void(key.shape[1] * 4)), return_index=True
    )
    keep = np.sort(first)
    return NavDataset(ds.X[keep], ds.y[keep], ds.optimal[keep], ds.map_ids[keep], ds.maps, ds.spec)


def collect_on_policy(
    net: PolicyMLP,
    expert: Expert,
    maps: list[GridMap],
    beta: float,
    steps: int,
    rng: np.random.Generator,
    mask_blocked: bool = True,
) -> tuple[NavDataset, float]:
    """Roll out the mixed policy on ``maps``; every visited state, expert-labelled.

    Returns the samples and the success rate of these (mixed-policy) episodes.
    """
    sim = GridNavSim(maps, net.spec)
    xs, ys, opts, ids = [], [], [], []
    for _ in range(steps):
        rows = np.flatnonzero(~sim.done)
        if len(rows) == 0:
            break
        x = sim.observe()[rows]
        label = expert.act(rows, sim.pos[rows])
        learner = policy_actions(net, x, sim.free_moves()[rows] if mask_blocked else None)
        use_expert = rng.random(len(rows)) < beta
        a = np.zeros(len(maps), np.int64)
        a[rows] = np.where(use_expert, label, learner)
        xs.append(x)
        ys.append(label)
        opts.append(expert.optimal(rows, sim.pos[rows]))
        ids.append(rows)
        sim.step(a)
    ds = NavDataset(
        np.concatenate(xs),
        np.concatenate(ys).astype(np.int8),
        np.concatenate(opts),
        np.concatenate(ids).astype(np.int64),
        maps,
        net.spec,
    )
    return ds, float(sim.success.mean())


def _concat(a: NavDataset, b: NavDataset) -> NavDataset:
    """Samples of both; map lists are joined unless ``b`` refers to ``a``'s maps."""
    same = a.maps is b.maps
    return NavDataset(
        np.concatenate([a.X, b.X]),
        np.concatenate([a.y, b.y]),
        np.concatenate([a.optimal, b.optimal]),
        np.concatenate([a.map_ids, b.map_ids + (0 if same else len(a.maps))]),
        a.maps if same else a.maps + b.maps,
        a.spec,
    )


def dagger(
    train: NavDataset,
    val: NavDataset,
    bc: BCConfig,
    cfg: DAggerConfig,
    init: PolicyMLP | None = None,
) -> DAggerResult:
    """BC on ``train`` (unless ``init``), then ``cfg.iterations`` DAgger rounds."""
    rng = np.random.default_rng(cfg.seed)
    expert = Expert(train.maps)
    net = init if init is not None else train_bc(train, val, bc).net
    data, rounds = train, []
    fresh = map_seeds(cfg.fresh_root, cfg.fresh_maps * cfg.iterations)
    for i in range(cfg.iterations):
        beta = cfg.beta * cfg.beta_decay**i
        maps, ex = train.maps, expert
        if cfg.fresh_maps:
            maps = maps_from_seeds(fresh[i * cfg.fresh_maps : (i + 1) * cfg.fresh_maps])
            ex = Expert(maps)
        new, success = collect_on_policy(
            net, ex, maps, beta, cfg.rollout_steps, rng, cfg.mask_blocked
        )
        data = _unique_rows(_concat(data, new))
        res = train_bc(data, val, bc, init=net if cfg.warm_start else None)
        net = res.net
        rounds.append(
            {
                "round": i,
                "beta": beta,
                "new_samples": len(new),
                "total_samples": len(data),
                "rollout_success": success,
                "val_optimal_acc": res.val_optimal_acc[res.best_epoch],
                "epochs": len(res.val_loss),
                "seconds": res.seconds,
            }
        )
    return DAggerResult(net, data, rounds)


# ----------------------------------------------------------------------------- runs


@dataclass(frozen=True)
class ImitateConfig:
    """One imitation experiment: maps, features, split, learner.

    Attributes:
        algo: ``"bc"`` or ``"dagger"``.
        train_maps: maps drawn for train + validation + test (seeds
            ``sim.gridnav.maps.map_seeds(map_root, train_maps)``).
        map_root: seed root of those maps (held-out evaluation uses another root).
        split: (train, val, test) fractions, by map.
        split_seed: Generator seed of the split.
        spec: feature layout.
        bc: behaviour-cloning settings (also each DAgger retrain).
        dagger: DAgger settings (``algo="dagger"`` only).
    """

    algo: str = "bc"
    train_maps: int = 2000
    map_root: int = 0
    split: tuple[float, float, float] = (0.8, 0.1, 0.1)
    split_seed: int = 0
    spec: ObsSpec = dataclasses.field(default_factory=ObsSpec)
    bc: BCConfig = dataclasses.field(default_factory=BCConfig)
    dagger: DAggerConfig = dataclasses.field(default_factory=DAggerConfig)

    def __post_init__(self) -> None:
        if self.algo not in ("bc", "dagger"):
            raise ValueError(f"algo must be 'bc' or 'dagger', got {self.algo!r}")
        if self.train_maps < 10:
            raise ValueError(f"train_maps must be >= 10, got {self.train_maps}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass
class ImitateResult:
    """Trained policy, the three map-disjoint datasets and DAgger's rounds."""

    net: PolicyMLP
    train: NavDataset
    val: NavDataset
    test: NavDataset
    rounds: list[dict]
    seconds: float


def imitate(cfg: ImitateConfig) -> ImitateResult:
    """Draw maps, build the expert dataset, split by map, train (BC or DAgger)."""
    if cfg.algo == "dagger" and cfg.dagger.fresh_maps and cfg.dagger.fresh_root == cfg.map_root:
        raise ValueError("DAgger's fresh maps need a seed root other than the training maps'")
    t0 = time.perf_counter()
    data = expert_dataset(maps_from_seeds(map_seeds(cfg.map_root, cfg.train_maps)), cfg.spec)
    tr, va, te = split_by_map(len(data.maps), cfg.split, np.random.default_rng(cfg.split_seed))
    train, val, test = data.subset_maps(tr), data.subset_maps(va), data.subset_maps(te)
    if cfg.algo == "bc":
        net, rounds = train_bc(train, val, cfg.bc).net, []
    else:
        res = dagger(train, val, cfg.bc, cfg.dagger)
        net, rounds = res.net, res.rounds
    return ImitateResult(net, train, val, test, rounds, time.perf_counter() - t0)
