"""What a DQN run shows while it trains: TensorBoard scalars and a periodic greedy evaluation.

:class:`TrainLog` writes ``torch.utils.tensorboard`` events into the run folder, so
``tensorboard --logdir runs`` shows every run (one folder each). The x axis is env steps.

Every ``log_interval`` env steps (:class:`learning.dqn.config.DQNConfig`), a point of

==========================  ==============================================================
tag                         value
==========================  ==============================================================
``rollout/ep_return``       mean return of the episodes finished since the last point
``rollout/ep_length``       their mean length (env steps)
``rollout/success_rate``    the share of them that reached the goal (``info["is_success"]``)
``rollout/collisions``      their mean count of refused moves (``info["collision"]``)
``train/loss``              mean Huber TD loss of the gradient steps since the last point
``train/mean_q``            mean over the envs' current observations of max_a Q(s, a)
                            (online network; the "average action value" of Mnih et al. 2015)
``train/epsilon``           exploration rate
``train/learning_rate``     Adam's step size
``time/steps_per_s``        env steps per wall second since the last point
==========================  ==============================================================

and every ``eval_interval`` env steps (0 = never) a greedy evaluation of the policy
the run would save, :func:`learning.evaluation.batched.evaluate_batched` on one repeat of
``eval_trials`` trials from :data:`EVAL_SEED` (the same trials every time, and not the
seed-0 trials of the reliability reports): ``eval/found_path_rate``,
``eval/collision_rate``, ``eval/mean_path_ratio``, ``eval/mean_return``.

Nothing here draws from the run's generators, so logging and evaluating leave the run
(metrics, weights, resume) as it is (``tests/test_train_log.py``). The points are taken
where a step count crosses a multiple of the interval and the accumulators restart at
every sync point, so a resumed run writes the points of the uninterrupted one;
``purge_step`` tells TensorBoard to drop the killed run's events past the sync point.
A scalar costs ~80 us of Python (protobuf, a queue), which is why the
points are per interval and not per episode (episodes are in ``metrics.csv``).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from learning.dqn.config import DQNConfig
from learning.dqn.networks import ObsNormaliser, QNetwork
from learning.dqn.td_step import TDStep

#: the trial set of the periodic evaluation (learning.evaluation.harness.trial_seeds(EVAL_SEED, 0, n))
EVAL_SEED = 20_161


class TrainLog:
    """TensorBoard events of one run (nothing is written when ``run_dir`` is None).

    Args:
        cfg: the run's configuration (intervals, env for the evaluation).
        run_dir: the run folder; the events go straight into it.
        step: the env steps already taken (a resumed run: its sync point).
        purge_step: on resume, the sync point: TensorBoard hides older events past it.
    """

    def __init__(
        self, cfg: DQNConfig, run_dir: Path | None, step: int = 0, purge_step: int | None = None
    ) -> None:
        self.cfg = cfg
        self.writer = None
        if run_dir is not None:
            from torch.utils.tensorboard import SummaryWriter

            # a deep queue: with the default 10 every add_scalar waits on the writer thread
            self.writer = SummaryWriter(
                str(run_dir), purge_step=purge_step, max_queue=1_000, flush_secs=30
            )
        self.restart(step)

    @property
    def enabled(self) -> bool:
        return self.writer is not None

    def restart(self, step: int) -> None:
        """Clear the accumulators (at a sync point, so a resumed run logs the same)."""
        self._episodes = np.zeros(4)  # sums of return, length, success, collisions
        self._n_episodes = 0
        self._loss, self._n_losses = 0.0, 0
        self._step, self._time = step, time.perf_counter()

    def episode(self, ret: float, length: int, success: int, collisions: int) -> None:
        self._episodes += (ret, length, success, collisions)
        self._n_episodes += 1

    def losses(self, losses: list[float]) -> None:
        self._loss += sum(losses)
        self._n_losses += len(losses)

    def point_due(self, step: int, vector: int) -> bool:
        """Did the vector step that ended at env step ``step`` cross a log point?"""
        return self.enabled and _crossed(step, vector, self.cfg.log_interval)

    def evaluation_due(self, step: int, vector: int) -> bool:
        return self.enabled and self.cfg.eval_interval > 0 and _crossed(step, vector,
                                                                       self.cfg.eval_interval)  # fmt: skip

    def point(
        self, step: int, epsilon: float, learning_rate: float, td_step: TDStep, obs: np.ndarray
    ) -> None:
        """Write the training scalars at env step ``step`` and restart the accumulators."""
        w = self.writer
        if self._n_episodes:
            for tag, total in zip(_EPISODE_TAGS, self._episodes, strict=True):
                w.add_scalar(tag, total / self._n_episodes, step)
        if self._n_losses:
            w.add_scalar("train/loss", self._loss / self._n_losses, step)
        with torch.inference_mode():
            mean_q = td_step.q_values(torch.from_numpy(obs)).max(dim=1).values.mean()
        w.add_scalar("train/mean_q", float(mean_q), step)
        w.add_scalar("train/epsilon", epsilon, step)
        w.add_scalar("train/learning_rate", learning_rate, step)
        now = time.perf_counter()
        w.add_scalar("time/steps_per_s", (step - self._step) / max(now - self._time, 1e-9), step)
        self.restart(step)

    def evaluation(self, step: int, policy: QNetwork, normaliser: ObsNormaliser) -> dict[str, Any]:
        """Greedy evaluation of ``policy`` on the fixed trial set; written at ``step``."""
        cfg = self.cfg
        was_training = policy.training
        # imported here: the harness imports the env factory beside train(), which logs through this
        from learning.evaluation.batched import evaluate_batched
        from learning.evaluation.harness import QPolicy

        report = evaluate_batched(cfg.env_id, QPolicy(policy, normaliser), trials=cfg.eval_trials,
                                  repeats=1, seed=EVAL_SEED, env_kwargs=cfg.env_kwargs)  # fmt: skip
        policy.train(was_training)
        out = {
            "found_path_rate": report.found_path_rate,
            "collision_rate": report.collision_rate,
            "mean_path_ratio": report.mean_path_ratio,
            "mean_return": report.mean_return,
        }
        for name, value in out.items():
            if not math.isnan(value):
                self.writer.add_scalar(f"eval/{name}", value, step)
        return out

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


_EPISODE_TAGS = (
    "rollout/ep_return",
    "rollout/ep_length",
    "rollout/success_rate",
    "rollout/collisions",
)


def _crossed(step: int, vector: int, interval: int) -> bool:
    """Did ``(step - vector, step]`` cross a multiple of ``interval``?"""
    return step // interval != (step - vector) // interval
