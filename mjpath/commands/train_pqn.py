"""``mjpath train --algo pqn``: the vectorized Q-learner (learning/pqn) on any env.

    mjpath train --algo pqn --preset pqn-d4 --seed 3
    mjpath train --algo pqn --env mjpath/UavGrid-D2-v0 --steps 300000 --set gamma=0.8
    mjpath train --algo pqn --out runs/x --resume        # continue a killed run

The run folder (``runs/<env>__pqn__<seed>__<time>/`` or ``--out``) gets config.json,
metrics.csv, checkpoint.safetensors (the DQN's format: ``mjpath evaluate``, ``render``
and ``report`` read it), resume.safetensors, reward.png, TensorBoard events and, at the
end, eval.json (the reliability test on ``--eval-trials`` random trials). Exit 0 on
success, 1 with one line on stderr for a user error, 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import gymnasium as gym

from learning.devices import DEVICES
from learning.dqn.presets import set_fields
from learning.evaluation.harness import evaluate
from learning.evaluation.policies import trained_policy
from learning.experiments import runs
from learning.experiments.checkpoint_file import CheckpointError
from learning.pqn.config import PQNConfig, config_from_dict, config_to_dict
from learning.pqn.presets import PQN_PRESETS, get_pqn_preset
from learning.pqn.train import train
from mjpath.commands.resume import saved_run
from mjpath.parser import ArgumentParser, env_id_arg
from sim.io.atomic import write_json_atomic
from sim.io.limits import (
    MAX_REPEATS,
    MAX_STEPS,
    MAX_TRIALS,
    bounded_int,
)

DEFAULT_PRESET = "pqn-d4"


def build_config(args: argparse.Namespace, base: PQNConfig | None = None) -> PQNConfig:
    """The config a command line asks for: the preset (or ``base``), then --env, --steps,
    --seed, then ``--set key=value`` (JSON values; ``env_kwargs.NAME=value``)."""
    cfg = get_pqn_preset(args.preset or DEFAULT_PRESET) if args.preset or base is None else base
    if args.env and args.env != cfg.env_id:
        cfg = dataclasses.replace(cfg, env_id=args.env, env_kwargs={})
    if args.steps is not None:
        cfg = dataclasses.replace(cfg, total_steps=args.steps)
    if args.seed is not None or base is None:
        cfg = dataclasses.replace(cfg, seed=args.seed or 0)
    return config_from_dict(set_fields(config_to_dict(cfg), args.set))


def resume_config(args: argparse.Namespace) -> PQNConfig:
    """The PQN run saved in ``--out``; the rest of the command line must describe it
    (:func:`mjpath.commands.resume.saved_run`)."""
    return saved_run(args.out, "pqn", config_from_dict, lambda saved: build_config(args, saved),
                     args.preset or "run")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="mjpath train --algo pqn", description=__doc__.splitlines()[0],
                            epilog=f"presets: {', '.join(PQN_PRESETS)} (default {DEFAULT_PRESET})")  # fmt: skip
    parser.add_argument("--algo", choices=["pqn"], required=True)
    parser.add_argument("--env", type=env_id_arg, help="gymnasium id (default: the preset's)")
    parser.add_argument("--preset", choices=list(PQN_PRESETS), help=f"default {DEFAULT_PRESET}")
    parser.add_argument("--seed", type=int, help="default 0")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="run folder (default runs/<env>__pqn__<seed>__<time>)")  # fmt: skip
    parser.add_argument(
        "--steps", type=bounded_int(MAX_STEPS), metavar="N", help="budget in env steps"
    )
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a PQNConfig field (JSON value); env_kwargs.NAME=VALUE")  # fmt: skip
    parser.add_argument("--resume", action="store_true", help="continue the run in --out")
    parser.add_argument("--eval-trials", type=bounded_int(MAX_TRIALS, minimum=0), default=1000,
                        metavar="N", help="0 skips eval.json")  # fmt: skip
    parser.add_argument("--eval-repeats", type=bounded_int(MAX_REPEATS), default=1, metavar="N")
    parser.add_argument("--eval-seed", type=int, default=12345, metavar="N")
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--device", choices=DEVICES, default="cpu",
                        help="where the network learns (default cpu; auto: CUDA if torch sees one)")  # fmt: skip
    args = parser.parse_args(argv)
    try:
        if args.resume:
            cfg, run_dir = resume_config(args), args.out
        else:
            cfg = build_config(args)
            run_dir = args.out or runs.default_run_dir(cfg.env_id, "pqn", cfg.seed)
        result = train(cfg, run_dir, resume=args.resume, progress=not args.no_progress,
                       device=args.device)  # fmt: skip
        rate = result.steps / max(result.wall_time, 1e-9)
        print(f"{cfg.env_id}: {result.steps} steps, {result.episodes} episodes, "
              f"{result.wall_time:.1f} s ({rate:.0f} steps/s) -> {run_dir}", file=sys.stderr)  # fmt: skip
        if args.eval_trials > 0:
            policy = trained_policy(result.q_network, result.normaliser, cfg.episode_memory, "pqn")
            report = evaluate(cfg.env_id, policy,
                              trials=args.eval_trials, repeats=args.eval_repeats,
                              seed=args.eval_seed, env_kwargs=cfg.env_kwargs)  # fmt: skip
            write_json_atomic(run_dir / "eval.json", {**report.to_dict(), "algo": "pqn",
                              "acting": "memory" if cfg.episode_memory else "greedy",
                              "train_wall_time_s": result.wall_time, "train_steps": result.steps})  # fmt: skip
            acting = " (episode memory)" if cfg.episode_memory else ""
            print(f"eval{acting}: found {report.found_path_rate:.1%}, collisions {report.collision_rate:.1%} "
                  f"({report.trials} x {len(report.repeats)})", file=sys.stderr)  # fmt: skip
    except (ValueError, CheckpointError, gym.error.Error) as exc:
        print(f"mjpath train: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("mjpath train: interrupted; resume with --algo pqn --resume --out <run folder>",
              file=sys.stderr)  # fmt: skip
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
