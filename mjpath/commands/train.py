"""Train any learner: the DQN on any env, BC / DAgger on the navigator and the UAV.

    mjpath train --env mjpath/UavGrid-D4-v0 --preset best-d4 --seed 0
    mjpath train --preset thesis-d1 --episodes 500 --set learning_rate=5e-4
    mjpath train --out runs/x --resume        # continue a killed run
    mjpath train --algo bc|dagger|dqn --env mjpath/GridNav-v0 [...]       # train_gridnav.py
    mjpath train --algo bc|dagger --env mjpath/UavSensor-v0|mjpath/UavGrid-D4-v0 [...]  # train_uav.py
    mjpath train --algo dagger --env mjpath/UavClutter-v0 [...]          # train_clutter.py
    mjpath train --preset-file runs/tune/best.json   # a preset file (mjpath tune)
    mjpath train --experimental [--help]   # the superseded research presets, still runnable

``--help`` lists, per experiment, the thesis' presets and the one to pick
(:data:`learning.dqn.presets.FRONT`); the research's steps toward those
(:data:`learning.dqn.presets.EXPERIMENTAL`) are listed by ``--experimental`` and
train by name with their configs unchanged, so a checkpoint's or figure's command
still runs.

``--algo dqn`` (the default) on any env but GridNav is the preset path below.
``--env mjpath/GridNav-v0`` (any algo) and ``--algo bc|dagger`` on the UAV go to
the imitation learners, whose flags ``mjpath train --algo A --env ID --help`` lists
(mjpath/commands/train_gridnav.py, train_uav.py); they write the same run folder
layout and an eval.json of the same schema, with the learners' own held-out
benchmark under ``"heldout"``.

The DQN run folder (``runs/<env>__dqn__<seed>__<time>/`` or ``--out``) gets
config.json, metrics.csv, checkpoint.safetensors, resume.safetensors, reward.png and, at the end,
eval.json (the reliability test on ``--eval-trials`` random trials). A progress bar
goes to stderr. Exit 0 on success, 1 with one line on stderr for a user error
(bad setting, unknown env, unusable checkpoint), 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import gymnasium as gym

from learning.dqn.config import DQNConfig, config_from_dict
from learning.dqn.preset_file import load_preset_file
from learning.dqn.presets import (
    apply_overrides,
    experimental_listing,
    front_listing,
    get_preset,
)
from learning.dqn.train import train
from learning.evaluation.harness import evaluate
from learning.evaluation.policies import trained_policy
from learning.experiments import runs
from learning.experiments.checkpoint_file import CheckpointError
from learning.imitation.gridnav.policy import ENV_ID as GRIDNAV_ID
from mjpath.commands.resume import saved_run
from mjpath.parser import ArgumentParser, env_id_arg, preset_arg
from sim.io.atomic import write_json_atomic
from sim.io.limits import (
    MAX_EPISODES,
    MAX_REPEATS,
    MAX_STEPS,
    MAX_TRIALS,
    bounded_int,
)

#: the preset trained when the command line names none
DEFAULT_PRESET = "best-d4"


def build_config(args: argparse.Namespace, base: DQNConfig | None = None) -> DQNConfig:
    """The config a command line asks for (preset, then --env/--seed/budget, then --set).

    ``base``: the config to start from when the command line names no preset (``--resume``
    starts from the saved run's); otherwise the default preset.
    """
    name = args.preset_file or args.preset or DEFAULT_PRESET
    if args.preset_file:
        cfg = load_preset_file(args.preset_file).config
    elif args.preset or base is None:
        cfg = get_preset(args.preset or DEFAULT_PRESET).config
    else:
        cfg, name = base, "the saved run"
    if args.env and args.env != cfg.env_id:
        # a preset's env kwargs belong to its env; another env starts from its defaults
        if cfg.env_kwargs and base is None:  # (--resume refuses the mismatch in one line)
            print(f"note: dropping {name}'s env_kwargs {dict(cfg.env_kwargs)} for {args.env}",
                  file=sys.stderr)  # fmt: skip
        cfg = dataclasses.replace(cfg, env_id=args.env, env_kwargs={})
    if args.episodes is not None:
        cfg = dataclasses.replace(cfg, total_episodes=args.episodes, total_steps=None)
    if args.steps is not None:
        cfg = dataclasses.replace(cfg, total_steps=args.steps, total_episodes=None)
    if args.seed is not None or base is None:
        cfg = dataclasses.replace(cfg, seed=args.seed or 0)
    return apply_overrides(cfg, args.set)


def resume_config(args: argparse.Namespace) -> DQNConfig:
    """The DQN run saved in ``--out``; the rest of the command line must describe it
    (:func:`mjpath.commands.resume.saved_run`)."""
    return saved_run(args.out, "dqn", config_from_dict, lambda saved: build_config(args, saved),
                     args.preset_file or args.preset or "run")  # fmt: skip


def learner_module(algo: str, env: str | None, checkpoint: bool = False):
    """The module that trains ``algo`` on ``env``: train_gridnav, train_uav, or None (DQN).

    ``checkpoint``: ``--checkpoint`` was given (re-score on the learners' benchmark;
    the DQN path has no such flag).

    Raises:
        ValueError: an imitation algorithm on an env it has no expert for.
    """
    from mjpath.commands import train_clutter, train_gridnav, train_pqn, train_uav

    if algo == "pqn":
        return train_pqn
    if env in train_clutter.ENVS and algo in train_clutter.ALGOS:
        return train_clutter
    if env == GRIDNAV_ID:
        return train_gridnav
    if env in train_uav.ENVS and (algo in train_uav.ALGOS or checkpoint):
        return train_uav
    if algo != "dqn":
        envs = ", ".join([GRIDNAV_ID, *train_uav.ENVS, *train_clutter.ENVS])
        where = f"not {env}" if env else "give --env"
        raise ValueError(f"--algo {algo} trains on {envs} (where an expert exists); {where}")
    return None


def make_parser(experimental: bool = False) -> ArgumentParser:
    """The DQN path's parser; its epilog lists the presets (``experimental``: the superseded too)."""
    listing = f"presets (--preset NAME; default {DEFAULT_PRESET}):\n{front_listing()}\n"
    if experimental:
        listing += f"superseded research steps, runnable as they were:\n{experimental_listing()}\n"
    else:
        listing += "superseded research steps: mjpath train --experimental [--help]\n"
    parser = ArgumentParser(
        description=__doc__.splitlines()[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=listing + "bc/dagger: mjpath train --algo bc --env mjpath/GridNav-v0 --help",
    )
    parser.add_argument("--algo", choices=["dqn", "pqn", "bc", "dagger"], default="dqn",
                        help="pqn: mjpath train --algo pqn --help; bc/dagger: on "
                        "mjpath/GridNav-v0 or the UAV envs (see below)")  # fmt: skip
    parser.add_argument("--env", type=env_id_arg, help="gymnasium id (default: the preset's)")
    parser.add_argument("--preset", type=preset_arg, metavar="NAME", help="see the list below")
    parser.add_argument("--experimental", action="store_true",
                        help="list the superseded research presets too")  # fmt: skip
    parser.add_argument("--preset-file", type=Path, metavar="FILE",
                        help="a preset JSON (mjpath tune's best.json)")  # fmt: skip
    parser.add_argument("--seed", type=int, help="default 0")
    parser.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="run folder (default runs/<env>__dqn__<seed>__<time>)",
    )
    budget = parser.add_mutually_exclusive_group()
    budget.add_argument("--episodes", type=bounded_int(MAX_EPISODES), metavar="N",
                        help="budget in episodes")  # fmt: skip
    budget.add_argument(
        "--steps", type=bounded_int(MAX_STEPS), metavar="N", help="budget in env steps"
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a DQNConfig field (JSON value); env_kwargs.NAME=VALUE for the env",
    )
    parser.add_argument("--resume", action="store_true", help="continue the run in --out")
    parser.add_argument("--eval-trials", type=bounded_int(MAX_TRIALS, minimum=0), default=1000,
                        metavar="N", help="0 skips eval.json")  # fmt: skip
    parser.add_argument("--eval-repeats", type=bounded_int(MAX_REPEATS), default=1, metavar="N")
    parser.add_argument("--eval-seed", type=int, default=12345, metavar="N")
    parser.add_argument("--no-progress", action="store_true")
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--algo", default="dqn")
    pre.add_argument("--env")
    pre.add_argument("--checkpoint")
    known, _ = pre.parse_known_args(argv)
    try:
        module = learner_module(known.algo, known.env, known.checkpoint is not None)
    except ValueError as exc:
        print(f"mjpath train: error: {exc}", file=sys.stderr)
        return 1
    if module is not None:
        return module.main(argv)
    experimental = "--experimental" in argv
    parser = make_parser(experimental)
    if experimental and not {"-h", "--help"} & set(argv):
        print(experimental_listing())  # the listing is the answer, as --help's is
        return 0
    args = parser.parse_args(argv)  # fmt: skip
    try:
        if args.resume:
            cfg, run_dir = resume_config(args), args.out
        else:
            cfg = build_config(args)
            run_dir = args.out or runs.default_run_dir(cfg.env_id, "dqn", cfg.seed)
        result = train(cfg, run_dir, resume=args.resume, progress=not args.no_progress)
        print(
            f"{cfg.env_id}: {result.steps} steps, {result.episodes} episodes, "
            f"{result.wall_time:.1f} s ({result.steps / max(result.wall_time, 1e-9):.0f} steps/s) -> {run_dir}",
            file=sys.stderr,
        )
        if args.eval_trials > 0:
            report = evaluate(
                cfg.env_id, trained_policy(result.q_network, result.normaliser, cfg.episode_memory),
                trials=args.eval_trials,
                repeats=args.eval_repeats, seed=args.eval_seed, env_kwargs=cfg.env_kwargs,
            )  # fmt: skip
            payload = {
                **report.to_dict(),
                "acting": "memory" if cfg.episode_memory else "greedy",
                "train_wall_time_s": result.wall_time,
                "train_steps": result.steps,
            }
            write_json_atomic(run_dir / "eval.json", payload)
            print(
                f"eval{' (episode memory)' if cfg.episode_memory else ''}: "
                f"found {report.found_path_rate:.1%}, collisions {report.collision_rate:.1%}, "
                f"mean return {report.mean_return:.2f} ({report.trials} x {len(report.repeats)})",
                file=sys.stderr,
            )
    except (ValueError, CheckpointError, gym.error.Error) as exc:
        print(f"mjpath train: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("mjpath train: interrupted; resume with --resume --out <run folder>", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
