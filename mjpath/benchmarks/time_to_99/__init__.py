"""Seconds to 99 %: each learner trains on D4 (delta 0.5) until its greedy policy clears the bar.

Lives here: the benchmark (this module), its SB3/SBX peers (``peers``), its plot (``plot``);
they may import learning, sim and the peers' packages (the ``bench`` extra), nothing of mjpath.

Every ``--every`` env steps (default :data:`EVERY`, per learner, or :data:`EVERY_MEMORY`; the run's sync points:
``checkpoint_interval`` is set to it, which changes where the envs are reset, so a
benchmarked run is not the preset's run bit for bit) the policy is scored on ``--trials`` held-out trials (one repeat, eval seed
2024) by :func:`learning.evaluation.harness.evaluate`, batched 32 envs at a time: ours
from the checkpoint the run has just saved, a peer's from its model in memory. The clock
stops at the first evaluation with found >= 99 % and collisions <= 1 %; a run that has
not got there by ``--cap`` seconds of training (a peer is also scored, and stopped, the
first step past the cap), or by the end of its budget, is "not reached". Training time is
reported with the evaluations excluded and included. The runs go seed by seed (every
learner on a seed, then the next seed), so that a drift in the machine's speed during the
benchmark falls on every learner alike; the table and JSON list them learner by learner.
``--plot F.png`` draws found rate against training seconds (evaluations excluded) per
learner, median and range over seeds.

Learners: ``pqn`` (``pqn-d4``), ``best-d4`` and ``best-d4-margin`` (the DQN), each on its
own preset's env kwargs; the peers ``sb3-dqn``, ``sb3-ppo``, ``sbx-dqn`` (see
:mod:`mjpath.benchmarks.time_to_99.peers`: rl-zoo3's hyperparameters) where
``make setup-bench`` installed them. By default every learner that can run here runs;
naming a peer that is not installed is an error. ``--acting memory`` scores every learner
with the episode memory (:mod:`learning.dqn.episode_memory`: greedy, except a move already
taken from the same waypoint this trial gives way to the best least-tried one), ours on
their Q-values, the peers on their models' action scores (Q-values, PPO's logits).

    mjpath bench time_to_99 --learners pqn sb3-dqn --seeds 3 4 5 --json t99.json --plot t99.png
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from learning.dqn.presets import get_preset
from learning.dqn.train import train as train_dqn
from learning.evaluation.harness import Policy, evaluate
from learning.evaluation.policies import ACTINGS, load_policy
from learning.pqn.presets import get_pqn_preset
from learning.pqn.train import train as train_pqn
from mjpath.benchmarks.time_to_99 import peers
from mjpath.benchmarks.time_to_99.plot import plot_found_against_time
from sim.io.atomic import OutputError
from sim.io.limits import MAX_STEPS, MAX_TRIALS, bounded_int

EVAL_SEED = 2024
FOUND, COLLISIONS = 0.99, 0.01
OURS = ("pqn", "best-d4", "best-d4-margin")
LEARNERS = (*OURS, *peers.PEERS)
#: env steps between evaluations by default: about every 3-10 s of training here, so that
#: a fast learner is not scored far more often than a slow one (``--every`` overrides)
EVERY = {"pqn": 100_000, "best-d4": 50_000, "best-d4-margin": 50_000, "sb3-dqn": 25_000,
         "sb3-ppo": 100_000, "sbx-dqn": 25_000}  # fmt: skip
#: the same with ``--acting memory``: our learners clear the bar within their first 50-100k
#: steps then (at the first score of EVERY's intervals), so they are scored ten times as
#: often; a peer about every 5-15 s of its training
EVERY_MEMORY = {"pqn": 8_192, "best-d4": 5_000, "best-d4-margin": 5_000, "sb3-dqn": 10_000,
                "sb3-ppo": 50_000, "sbx-dqn": 20_000}  # fmt: skip


class _Stop(Exception):
    """Raised from the sync-point callback: the bar was cleared, or the cap passed."""


def _train_ours(learner: str, seed: int, every: int, steps: int | None, run_dir: Path,
                on_sync: Callable[[int, Policy, str, dict], None], acting: str) -> None:  # fmt: skip
    """Train one of our learners; its sync points score the checkpoint just saved, acting by
    ``acting`` (``greedy`` or ``memory``), whatever the preset's config says."""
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

    def sync(step: int) -> None:
        policy, payload = load_policy(run_dir / "checkpoint.safetensors", acting)
        on_sync(step, policy, payload["env_id"], payload["env_kwargs"])

    result = train(cfg, run_dir, on_sync=sync)
    sync(result.steps)  # the end of the budget: the last checkpoint


def time_to_threshold(learner: str, seed: int, every: int, cap_s: float, trials: int,
                      steps: int | None = None, acting: str = "greedy") -> dict[str, Any]:  # fmt: skip
    """One learner, one seed: the evaluation curve and the seconds to the bar (or None).

    ``acting``: how the policies act when scored (``greedy``, or ``memory``:
    :mod:`learning.dqn.episode_memory`), ours from their checkpoints, a peer's on its
    model's action scores.
    """
    curve: list[dict[str, float]] = []
    state = {"eval_s": 0.0, "reached": None}
    start = time.perf_counter()

    def train_s() -> float:
        return time.perf_counter() - start - state["eval_s"]

    def score(step: int, policy: Policy, env_id: str, env_kwargs: dict) -> None:
        spent = train_s()
        t = time.perf_counter()
        report = evaluate(env_id, policy, trials=trials, repeats=1, seed=EVAL_SEED,
                          env_kwargs=env_kwargs)  # fmt: skip
        state["eval_s"] += time.perf_counter() - t
        curve.append({"steps": step, "train_s": spent, "found": report.found_path_rate,
                      "collisions": report.collision_rate})  # fmt: skip
        if spent > cap_s:
            raise _Stop  # scored, but past the cap: not reached
        if report.found_path_rate >= FOUND and report.collision_rate <= COLLISIONS:
            state["reached"] = curve[-1]
            raise _Stop

    try:
        if learner in peers.PEERS:
            env_id, env_kwargs = peers.env_spec()
            done, policy = peers.train_peer(
                learner, seed, steps or peers.BUDGET[learner], every,
                on_sync=lambda step, policy: score(step, policy, env_id, env_kwargs),
                past_cap=lambda: train_s() > cap_s, memory=acting == "memory",
            )  # fmt: skip
            if not curve or curve[-1]["steps"] != done:
                score(done, policy, env_id, env_kwargs)  # the end of the budget
        else:
            with tempfile.TemporaryDirectory() as folder:
                _train_ours(learner, seed, every, steps, Path(folder) / "run", score, acting)
    except _Stop:
        pass
    wall = time.perf_counter() - start
    hit = state["reached"]
    return {
        "learner": learner, "seed": seed, "reached": hit is not None,
        "acting": acting,
        "train_s": hit["train_s"] if hit else None,
        "train_with_eval_s": (hit["train_s"] + state["eval_s"]) if hit else None,
        "steps": hit["steps"] if hit else None, "wall_s": wall, "curve": curve,
    }  # fmt: skip


#: the warm-up: seed, env steps (past every learner's learning start), trials of a score,
#: and its cap (seconds of training: a slow peer stops at its first score past it)
WARM_SEED, WARM_STEPS, WARM_TRIALS, WARM_CAP_S = 0, 20_000, 64, 3.0


def warm_up(learners: list[str], every: dict[str, int], acting: str) -> dict[str, float]:
    """Run each learner once, briefly and untimed, before any timed run: one-off start-up
    (loading compiled kernels, torch's and JAX's first calls) then falls on no learner's
    clock -- the first timed run of a session had paid it alone (~1 s). Returns each warm
    run's wall seconds."""
    out = {}
    for learner in learners:
        t = time.perf_counter()
        time_to_threshold(learner, WARM_SEED, min(every[learner], WARM_STEPS), WARM_CAP_S,
                          WARM_TRIALS, WARM_STEPS, acting)  # fmt: skip
        out[learner] = time.perf_counter() - t
    return out


def check_plot_path(parser: argparse.ArgumentParser, plot: str) -> None:
    """Exit through ``parser.error`` unless ``plot`` is a ``.png`` in a writable folder."""
    if not plot.lower().endswith(".png"):
        parser.error(f"--plot: expected a .png file, got {plot!r}")
    folder = Path(plot).resolve().parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        parser.error(f"--plot: cannot make the folder {folder} ({exc.strerror or exc})")
    if not os.access(folder, os.W_OK):
        parser.error(f"--plot: cannot write in {folder}")


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(
        prog="mjpath bench time_to_99", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--learners", nargs="+", choices=LEARNERS,
                        help="default: every learner installed here")  # fmt: skip
    parser.add_argument("--seeds", nargs="+", type=int, default=[3, 4, 5])
    parser.add_argument("--every", type=bounded_int(MAX_STEPS),
                        help="env steps between evaluations (default: EVERY's, per learner)")  # fmt: skip
    parser.add_argument("--trials", type=bounded_int(MAX_TRIALS), default=1000)
    parser.add_argument("--cap", type=float, default=900.0, help="seconds of training per run")
    parser.add_argument("--steps", type=bounded_int(MAX_STEPS), help="budget override (tests)")
    parser.add_argument("--plot", metavar="FILE.png", help="also draw found rate against time")
    parser.add_argument("--no-warm-up", dest="warm_up", action="store_false",
                        help="skip the untimed warm-up run of each learner")  # fmt: skip
    parser.add_argument("--acting", choices=ACTINGS, default="greedy",
                        help="how every policy acts when scored (memory: the episode memory)")  # fmt: skip
    args = parser.parse_args(argv)
    if args.cap <= 0:
        parser.error(f"--cap: expected seconds > 0, got {args.cap}")
    if args.plot is not None:
        check_plot_path(parser, args.plot)  # before any training, not after it
    left_out = {p: why for p in peers.PEERS if (why := peers.missing(p))}
    if args.learners is None:
        learners = [name for name in LEARNERS if name not in left_out]
        for why in left_out.values():
            print(f"left out: {why}", file=sys.stderr)
    else:
        learners = args.learners
        for name in learners:
            if name in left_out:
                parser.error(f"--learners: {left_out[name]}")
    defaults = EVERY_MEMORY if args.acting == "memory" else EVERY
    every = {name: args.every or defaults[name] for name in learners}
    warm = warm_up(learners, every, args.acting) if args.warm_up else {}
    # seed by seed, every learner on a seed before the next: a shared host's speed drifts
    # within a run, and this way the drift falls on every learner alike
    done = {(learner, seed): time_to_threshold(learner, seed, every[learner], args.cap,
                                               args.trials, args.steps, args.acting)
            for seed in args.seeds for learner in learners}  # fmt: skip
    rows = [done[learner, seed] for learner in learners for seed in args.seeds]
    print("| learner | seed | reached | train s | train + eval s | env steps |", file=sys.stderr)
    print("|---|---|---|---|---|---|", file=sys.stderr)
    for r in rows:
        cells = ("yes", f"{r['train_s']:.1f}", f"{r['train_with_eval_s']:.1f}", str(r["steps"])) \
            if r["reached"] else ("no", "-", "-", "-")  # fmt: skip
        print(f"| {r['learner']} | {r['seed']} | " + " | ".join(cells) + " |", file=sys.stderr)
    if args.plot is not None:
        try:
            plot_found_against_time(rows, args.plot, threshold=FOUND)
        except OutputError as exc:
            parser.error(f"--plot: {exc}")
    return {"threshold": {"found": FOUND, "collisions": COLLISIONS}, "every": every,
            "acting": args.acting,
            "trials": args.trials, "eval_seed": EVAL_SEED, "cap_s": args.cap,
            "warm_up_s": warm,
            "left_out": {name: why for name, why in left_out.items() if name not in learners},
            "peers": {name: peers.settings(name) for name in learners if name in peers.PEERS},
            "runs": rows}  # fmt: skip


if __name__ == "__main__":
    print(json.dumps(main(), indent=1))
