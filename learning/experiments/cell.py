"""One cell of an experiment grid: train a preset's config, then its reliability test.

``mjpath reproduce`` runs the registry's cells (:mod:`learning.experiments.registry`) through
:func:`run_cell`, serially or as :mod:`learning.experiments.sweep` Ray tasks; :func:`path_figure`
draws the first found greedy path of a trained UAV cell.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from learning.dqn.config import DQNConfig
from learning.dqn.train import train
from learning.env_ids import make_env
from learning.evaluation.harness import (
    QPolicy,
    evaluate,
    run_trials,
    trial_seeds,
)
from learning.evaluation.planner_policies import LatticePlannerPolicy
from learning.experiments import runs
from sim.io.atomic import write_json_atomic


def run_cell(
    cfg: DQNConfig, run_dir: Path, trials: int, repeats: int, eval_seed: int,
    *, resume: bool = False,
) -> dict[str, Any]:  # fmt: skip
    """Train ``cfg`` into ``run_dir``, evaluate greedily; the row (also ``run_dir/eval.json``).

    ``resume`` continues from ``run_dir``'s last sync point (a retried sweep task); the
    row's ``train_wall_time_s`` is then the time of this call only.
    """
    result = train(cfg, run_dir, resume=resume)
    load = os.getloadavg()[0]  # 1-min load average at the end of training (2 cores here)
    report = evaluate(cfg.env_id, QPolicy(result.q_network, result.normaliser), trials=trials,
                      repeats=repeats, seed=eval_seed, env_kwargs=cfg.env_kwargs)  # fmt: skip
    out = {**report.to_dict(), "train_wall_time_s": result.wall_time, "train_steps": result.steps,
           "train_episodes": result.episodes, "run_dir": str(run_dir), "load_average": load}  # fmt: skip
    write_json_atomic(run_dir / "eval.json", out)
    return out


def path_figure(cfg: DQNConfig, run_dir: Path, out_png: Path, eval_seed: int) -> bool:
    """3-D plot of the first found greedy path on the evaluation trials (UAV envs only)."""
    env = make_env(cfg.env_id, cfg.env_kwargs)
    if not hasattr(getattr(env.unwrapped, "task", None), "scene"):
        return False
    policy, _ = QPolicy.from_checkpoint(str(run_dir / runs.CHECKPOINT_NAME))
    for trial in run_trials(cfg.env_id, policy, trial_seeds(eval_seed, 0, 20), env_kwargs=cfg.env_kwargs,
                            record_waypoints=True):  # fmt: skip
        if trial.found:
            env.reset(seed=trial.seed)
            scene = env.unwrapped.task.scene
            expert = run_trials(cfg.env_id, LatticePlannerPolicy(), np.array([trial.seed]),
                                env_kwargs=cfg.env_kwargs, record_waypoints=True)[0]  # fmt: skip
            paths = {
                "DQN (greedy)": np.asarray(trial.waypoints),
                "A* (lattice-optimal)": np.asarray(expert.waypoints),
            }
            try:
                from sim.render.plots import plot_path_3d
            except ImportError:
                return False
            plot_path_3d(scene, paths, out_png, title=f"{cfg.env_id}: a found path")
            return True
    return False
