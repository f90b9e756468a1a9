"""Seconds to 99 %: each learner trains on D4 (delta 0.5) until its greedy policy clears the bar.

Every ``--every`` env steps (the run's sync points: ``checkpoint_interval`` is set to it,
which changes where the envs are reset, so a benchmarked run is not the preset's run
bit for bit) the policy the run has just saved is scored on ``--trials`` held-out trials
(one repeat, eval seed 2024, batched where the harness can). The clock stops at the first
evaluation with found >= 99 % and collisions <= 1 %; a run that has not got there by
``--cap`` seconds of training, or by the end of its budget, is "not reached". Training
time is reported with the evaluations excluded and included.

Learners: ``pqn`` (``pqn-d4``), ``best-d4`` and ``best-d4-margin`` (the DQN), each on its
own preset's env kwargs. The peers of the issue (Stable-Baselines3's DQN and PPO, SBX) are
not in the locked stack, so they are not rows here.

    mjpath bench time_to_99 --learners pqn best-d4 --seeds 3 4 5 --json t99.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from learning.dqn.presets import get_preset
from learning.dqn.train import train as train_dqn
from learning.evaluation.harness import evaluate
from learning.evaluation.policies import load_policy
from learning.pqn.presets import get_pqn_preset
from learning.pqn.train import train as train_pqn
from sim.io.limits import MAX_STEPS, MAX_TRIALS, bounded_int

EVAL_SEED = 2024
FOUND, COLLISIONS = 0.99, 0.01
LEARNERS = ("pqn", "best-d4", "best-d4-margin")


class _Stop(Exception):
    """Raised from the sync-point callback: the bar was cleared, or the cap passed."""


def time_to_threshold(learner: str, seed: int, every: int, cap_s: float, trials: int,
                      steps: int | None = None) -> dict[str, Any]:  # fmt: skip
    """One learner, one seed: the evaluation curve and the seconds to the bar (or None)."""
    if learner == "pqn":
        cfg = dataclasses.replace(get_pqn_preset("pqn-d4"), seed=seed, checkpoint_interval=every)
        if steps is not None:
            cfg = dataclasses.replace(cfg, total_steps=steps)
        train = train_pqn
    else:
        cfg = dataclasses.replace(get_preset(learner).config, seed=seed, checkpoint_interval=every)
        if steps is not None:
            cfg = dataclasses.replace(cfg, total_steps=steps, total_episodes=None)
        train = train_dqn
    curve: list[dict[str, float]] = []
    state = {"eval_s": 0.0, "reached": None}
    with tempfile.TemporaryDirectory() as folder:
        run_dir = Path(folder) / "run"
        start = time.perf_counter()

        def score(step: int) -> None:
            train_s = time.perf_counter() - start - state["eval_s"]
            t = time.perf_counter()
            policy, payload = load_policy(run_dir / "checkpoint.safetensors")
            report = evaluate(payload["env_id"], policy, trials=trials, repeats=1, seed=EVAL_SEED,
                              env_kwargs=payload["env_kwargs"])  # fmt: skip
            state["eval_s"] += time.perf_counter() - t
            curve.append({"steps": step, "train_s": train_s, "found": report.found_path_rate,
                          "collisions": report.collision_rate})  # fmt: skip
            if report.found_path_rate >= FOUND and report.collision_rate <= COLLISIONS:
                state["reached"] = curve[-1]
                raise _Stop
            if train_s > cap_s:
                raise _Stop

        try:
            result = train(cfg, run_dir, on_sync=score)
            score(result.steps)  # the end of the budget: the last checkpoint
        except _Stop:
            pass
        wall = time.perf_counter() - start
    hit = state["reached"]
    return {
        "learner": learner, "seed": seed, "reached": hit is not None,
        "train_s": hit["train_s"] if hit else None,
        "train_with_eval_s": (hit["train_s"] + state["eval_s"]) if hit else None,
        "steps": hit["steps"] if hit else None, "wall_s": wall, "curve": curve,
    }  # fmt: skip


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(
        prog="mjpath bench time_to_99", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--learners", nargs="+", choices=LEARNERS, default=list(LEARNERS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[3, 4, 5])
    parser.add_argument("--every", type=bounded_int(MAX_STEPS), default=100_000,
                        help="env steps between evaluations (default 100000)")  # fmt: skip
    parser.add_argument("--trials", type=bounded_int(MAX_TRIALS), default=1000)
    parser.add_argument("--cap", type=float, default=900.0, help="seconds of training per run")
    parser.add_argument("--steps", type=bounded_int(MAX_STEPS), help="budget override (tests)")
    args = parser.parse_args(argv)
    rows = [time_to_threshold(learner, seed, args.every, args.cap, args.trials, args.steps)
            for learner in args.learners for seed in args.seeds]  # fmt: skip
    print("| learner | seed | reached | train s | train + eval s | env steps |", file=sys.stderr)
    print("|---|---|---|---|---|---|", file=sys.stderr)
    for r in rows:
        cells = ("yes", f"{r['train_s']:.1f}", f"{r['train_with_eval_s']:.1f}", str(r["steps"])) \
            if r["reached"] else ("no", "-", "-", "-")  # fmt: skip
        print(f"| {r['learner']} | {r['seed']} | " + " | ".join(cells) + " |", file=sys.stderr)
    return {"threshold": {"found": FOUND, "collisions": COLLISIONS}, "every": args.every,
            "trials": args.trials, "eval_seed": EVAL_SEED, "runs": rows}  # fmt: skip


if __name__ == "__main__":
    print(json.dumps(main(), indent=1))
