"""The experiment registry: the thesis' experiments A-D, their presets and their targets.

Each :class:`Experiment` names the thesis preset and ours, the thesis' reported
figure and the target we hold ourselves to; :func:`target_met` judges a set of
per-seed rows against it. Running a cell (train, then the reliability test) is
:mod:`learning.experiments.cell`'s. This module loads neither torch nor a trainer, so a Ray
driver that only checks a grid (:mod:`learning.experiments.sweep`) stays light.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from learning.dqn.config import DQNConfig
from learning.env_ids import EnvIdError, make_env


@dataclass(frozen=True)
class Experiment:
    """One thesis experiment: its presets, the thesis' figure and our target."""

    key: str
    title: str
    presets: tuple[str, ...]  #: thesis preset first, then ours
    thesis: str  #: the thesis' reported figure
    target: str  #: our reproduction target for the experiment
    navigation: bool = True  #: found/collision rates are the headline (else mean return)
    min_found: float | None = None  #: target: mean found rate (fraction) at least this
    max_collisions: float | None = None  #: target: mean collision rate at most this
    min_return: float | None = None  #: target: mean greedy return at least this
    max_train_s: float | None = None  #: target: mean training wall time at most this
    max_path_ratio: float | None = 1.15  #: found paths at most this x A*-optimal (UAV only)
    trials: int | None = None  #: evaluation episodes per repeat when the target names them


def target_met(exp: Experiment, rows: list[dict[str, Any]]) -> str:
    """``met`` / ``missed (why)`` for the mean over seeds; ``n/a`` without a target."""
    if exp.min_found is None and exp.min_return is None:
        return "n/a"
    mean = lambda k: float(np.nanmean([np.nan if r[k] is None else r[k] for r in rows]))  # noqa: E731
    misses = []
    if exp.min_found is not None and not mean("found_path_rate") >= exp.min_found:
        misses.append("found")
    if exp.max_collisions is not None and not mean("collision_rate") <= exp.max_collisions:
        misses.append("collisions")
    if exp.min_return is not None and not mean("mean_return") >= exp.min_return:
        misses.append("return")
    if exp.max_train_s is not None and not mean("train_wall_time_s") <= exp.max_train_s:
        misses.append("time")
    ratios = [r.get("mean_path_ratio") for r in rows]
    ratios = [x for x in ratios if x is not None and np.isfinite(x)]  # none without a found path
    if exp.max_path_ratio is not None and ratios and not np.mean(ratios) <= exp.max_path_ratio:
        misses.append("path ratio")
    return "met" if not misses else f"missed ({', '.join(misses)})"


#: the registry, in table order
EXPERIMENTS = (
    Experiment("A", "CartPole (thesis 3.1)", ("thesis-a", "best-a"), "avg reward 195 after ~100 episodes",
               "greedy mean >= 195 over 100 episodes after <= 150 training episodes", navigation=False,
               min_return=195.0, max_path_ratio=None, trials=100),
    # found = reached y_goal; the speed half of the target (>= 80 % of the scripted controller's)
    # is measured by scripts/cubli_margin.py --checkpoint (RESULTS.md, section B)
    Experiment("B", "Cubli (thesis 3.2)", ("thesis-b", "best-b"), "reward rises; some complete turns after ~2000 ep.",
               ">= 90 % of 3 x 100 greedy episodes reach y_goal, at >= 80 % of the scripted speed",
               navigation=False, min_found=0.9, max_path_ratio=None, trials=100),
    Experiment("C", "ArmReach (thesis 3.3)", ("thesis-c-t3", "best-c"), "reaches sigma in each episode",
               ">= 99 % success on 1000 random goals", min_found=0.99, max_path_ratio=None),
    Experiment("D1", "UAV D.1 (0.5 m, no obstacles)", ("thesis-d1", "best-d1"), "path found", ">= 99.9 % found",
               min_found=0.999),
    Experiment("D2", "UAV D.2 (2 m, no obstacles)", ("thesis-d2", "best-d2"), "path found", ">= 99 % found",
               min_found=0.99),
    Experiment("D3", "UAV D.3 (3 m, one 1.5 m cube)", ("thesis-d3", "best-d3"), "path found",
               ">= 99 % found, <= 1 % collisions", min_found=0.99, max_collisions=0.01),
    Experiment("D4-T2", "UAV D.4, delta 0.5 (T2)", ("thesis-d4-t2", "best-d4", "best-d4-margin"), "94.2 % found, 8.5 % collisions, 7 min 14 s",
               ">= 99 % found, <= 1 % collisions, <= 120 s training", min_found=0.99, max_collisions=0.01,
               max_train_s=120.0),
    Experiment("D4-T1", "UAV D.4, delta 0.1 (T1)", ("thesis-d4-t1", "best-d4-t1", "best-d4-t1-margin"), "81 % found, 16.1 % collisions",
               ">= 97 % found, <= 3 % collisions", min_found=0.97, max_collisions=0.03),
)  # fmt: skip


def get_experiment(key: str) -> Experiment:
    """The experiment ``key`` (ValueError naming the known keys otherwise)."""
    for exp in EXPERIMENTS:
        if exp.key == key:
            return exp
    raise ValueError(f"unknown experiment {key!r}; known: {', '.join(e.key for e in EXPERIMENTS)}")


QUICK_STEPS = 4_000  #: --quick: env steps per training run


def quick_config(cfg: DQNConfig) -> DQNConfig:
    """A budget small enough for --quick: 4000 steps, learning after 500."""
    return dataclasses.replace(
        cfg, total_steps=QUICK_STEPS, total_episodes=None, learning_starts=500,
        buffer_size=min(cfg.buffer_size, 20_000), checkpoint_interval=max(QUICK_STEPS, cfg.num_envs),
    )  # fmt: skip


def available(env_id: str) -> str | None:
    """None when ``env_id`` can be made, else why not."""
    try:
        make_env(env_id).close()
    except (gym.error.Error, ImportError, ModuleNotFoundError, EnvIdError) as exc:
        return f"{exc.__class__.__name__}: {exc}"
    return None
