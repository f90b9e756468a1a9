"""``mjpath train --env mjpath/UavSensor-v0``: BC and DAgger on the 3-D UAV lattice.

    mjpath train --env mjpath/UavSensor-v0 --algo dagger                  # D4 (delta 0.5)
    mjpath train --env mjpath/UavGrid-D4-v0 --algo dagger                 # the same scenes
    mjpath train --env mjpath/UavSensor-v0 --algo dagger --history 3 --visits
    mjpath train --env mjpath/UavSensor-v0 --algo dagger --layout clutter --delta 0.2
    mjpath train --env mjpath/UavSensor-v0 --algo expert                  # score the expert
    mjpath train --env mjpath/UavSensor-v0 --checkpoint C                 # re-score, no training

Reached through ``mjpath train --algo bc|dagger|expert`` (not a verb of its own).
The learner sees ``mjpath/UavSensor-v0`` with ``--layout``/``--delta`` (default d4 /
0.5: the scenes of ``mjpath/UavGrid-D4-v0``, seed for seed, which is why
``--env mjpath/UavGrid-D4-v0`` means exactly that). A run writes
``runs/UavSensor-v0__<algo>__<seed>__<time>/`` with config.json,
checkpoint.safetensors (``mjpath-imitation-uav-v2``, memory settings included; ``mjpath
evaluate --checkpoint`` and ``mjpath render --checkpoint`` load it), for a memoryless
policy also dqn_checkpoint.safetensors (the same net as a DQN checkpoint, unmasked),
and eval.json: the reliability test of ``mjpath evaluate`` on ``--eval-trials``
trials x ``--eval-repeats`` at ``--eval-seed`` (top-level keys, the schema every
learner and planner shares) and, under ``"heldout"``, the learners' benchmark on the
first repeat's trials, never trained on: masked and unmasked rollouts, optimal-move
accuracy, decision time (learning/imitation/uav/eval.py). Exit 1 with one line on a
user error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from learning.evaluation.harness import evaluate
from learning.evaluation.planner_policies import LatticePlannerPolicy
from learning.experiments import runs
from learning.experiments.checkpoint_file import load_checkpoint, save_checkpoint
from learning.imitation.fit import BCConfig
from learning.imitation.uav.eval import evaluate_uav
from learning.imitation.uav.policy import (
    CHECKPOINT_FORMAT,
    D4_KWARGS,
    ENV_ID,
    UavFeatures,
    UavImitationPolicy,
    UavPolicyNet,
    to_dqn_checkpoint,
)
from learning.imitation.uav.train import UavImitateConfig, imitate_uav
from learning.seeding import seed_everything
from mjpath.parser import ArgumentParser
from sim.io.atomic import write_json_atomic
from sim.io.limits import MAX_REPEATS, MAX_TRIALS, bounded_int

#: env ids a UAV learner trains on -> the UavSensor arguments they stand for
#: (``None``: the ``--layout``/``--delta`` flags)
ENVS: dict[str, dict | None] = {ENV_ID: None, "mjpath/UavGrid-D4-v0": dict(D4_KWARGS)}
ALGOS = ("bc", "dagger", "expert")


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="mjpath train", description=__doc__.splitlines()[0])
    p.add_argument("--env", default=ENV_ID, choices=list(ENVS))
    p.add_argument("--algo", choices=ALGOS, default="dagger")
    p.add_argument("--checkpoint", type=Path, help="re-score this checkpoint.safetensors")
    p.add_argument("--layout", help="d4, d3, clutter, empty (UavSensor-v0; default d4)")
    p.add_argument("--delta", type=float, help="lattice step (m; default 0.5)")
    p.add_argument("--seed", type=int, default=0, help="torch seed and DAgger mixing")
    p.add_argument("--train-scenes", type=int, default=2000)
    p.add_argument("--val-scenes", type=int, default=200)
    f = p.add_argument_group("features")
    f.add_argument("--rays", action="store_true", help="add the 14 rangefinders")
    f.add_argument("--history", type=int, default=0, help="last k actions one-hot")
    f.add_argument("--visits", action="store_true", help="visit counts over the patch")
    f.add_argument("--refused", action="store_true", help="moves refused from here (6 flags)")
    bc = p.add_argument_group("behaviour cloning (also each DAgger refit)")
    bc.add_argument("--hidden", type=int, nargs="+", default=[256, 256])
    bc.add_argument("--dropout", type=float, default=0.1)
    bc.add_argument("--lr", type=float, default=2e-3)
    bc.add_argument("--batch-size", type=int, default=256)
    bc.add_argument("--epochs", type=int, default=40)
    bc.add_argument("--patience", type=int, default=5)
    bc.add_argument("--loss", choices=["label", "optimal"], default="optimal")
    dg = p.add_argument_group("DAgger")
    dg.add_argument("--dagger-iters", type=int, default=4)
    dg.add_argument("--fresh-scenes", type=int, default=1000, help="scenes per round")
    dg.add_argument("--beta", type=float, default=0.5)
    ev = p.add_argument_group("evaluation (its seeds are never trained on)")
    ev.add_argument("--eval-trials", type=bounded_int(MAX_TRIALS), default=1000)
    ev.add_argument("--eval-repeats", type=bounded_int(MAX_REPEATS), default=1)
    ev.add_argument("--eval-seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--out", type=Path, help="run folder (default runs/<env>__<algo>__...)")
    return p


def env_kwargs_of(args: argparse.Namespace) -> dict:
    """The UavSensor arguments ``--env``, ``--layout`` and ``--delta`` ask for."""
    fixed = ENVS[args.env]
    if fixed is None:
        return {"layout": args.layout or "d4", "delta": 0.5 if args.delta is None else args.delta}
    asked = {"layout": args.layout, "delta": args.delta}
    for key, value in asked.items():
        if value is not None and value != fixed[key]:
            raise ValueError(f"--{key} {value}: {args.env} means {key}={fixed[key]!r}")
    return dict(fixed)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    torch.set_num_threads(args.threads)
    seed_everything(args.seed)
    algo = "checkpoint" if args.checkpoint is not None else args.algo
    try:
        env_kwargs = env_kwargs_of(args)
        run_dir = args.out or runs.default_run_dir(ENV_ID, algo, args.seed)
        config: dict = {"cli": {k: str(v) for k, v in vars(args).items()}}
        net = None
        if args.checkpoint is not None:
            ckpt = load_checkpoint(args.checkpoint, kind=CHECKPOINT_FORMAT)
            net = UavPolicyNet.from_checkpoint(ckpt)
            env_kwargs = ckpt.get("env_kwargs", env_kwargs)
        elif algo != "expert":
            bc = BCConfig(tuple(args.hidden), args.dropout, args.lr, 0.98, args.batch_size,
                          args.epochs, args.patience, args.loss, seed=args.seed)  # fmt: skip
            cfg = UavImitateConfig(
                algo=algo, env_kwargs=env_kwargs, train_scenes=args.train_scenes,
                val_scenes=args.val_scenes, bc=bc, iterations=args.dagger_iters,
                features=UavFeatures(args.rays, args.history, args.visits, args.refused),
                beta=args.beta, fresh_scenes=args.fresh_scenes, seed=args.seed,
                eval_seed=args.eval_seed,
            )  # fmt: skip
            res = imitate_uav(cfg)
            net = res.net
            config.update(
                {
                    **{k: v for k, v in cfg.__dict__.items() if k not in ("bc", "features")},
                    "bc": cfg.bc.__dict__,
                    "features": cfg.features.__dict__,
                    "train_seconds": res.seconds,
                    "rounds": res.rounds,
                    "samples": len(res.data),
                }
            )
            meta = {"env_id": ENV_ID, "env_kwargs": env_kwargs, "config": config}
            save_checkpoint(run_dir / runs.CHECKPOINT_NAME, net.checkpoint(meta))
            if net.features.memoryless:
                to_dqn_checkpoint(
                    net, str(run_dir / "dqn_checkpoint.safetensors"), ENV_ID, env_kwargs, config
                )
        trials = {"trials": args.eval_trials, "eval_seed": args.eval_seed, "env_kwargs": env_kwargs}
        bench = evaluate_uav(net, **trials)
        if net is not None:
            unmasked = evaluate_uav(net, **trials, mask_blocked=False, mask_refused=False)
            bench["rollout_unmasked"] = unmasked["rollout"]
        bench["algo"] = algo
        # the expert is learning.evaluation.harness's exact lattice planner (the same BFS labels)
        policy = LatticePlannerPolicy() if net is None else UavImitationPolicy(net, name=algo)
        report = evaluate(
            ENV_ID, policy, trials=args.eval_trials, repeats=args.eval_repeats,
            seed=args.eval_seed, env_kwargs=env_kwargs,
        )  # fmt: skip
        write_json_atomic(run_dir / "config.json", config)
        write_json_atomic(run_dir / "eval.json", {**report.to_dict(), "heldout": bench})
    except (ValueError, OSError, KeyError, TypeError, RuntimeError) as exc:
        print(f"mjpath train: error: {exc}", file=sys.stderr)
        return 1
    r = bench["rollout"]
    eff = "n/a" if r["path_efficiency"] is None else f"{r['path_efficiency']:.3f}"
    print(
        f"{run_dir}: success {r['success_rate']:.3f}  efficiency {eff}  "
        f"refused/ep {r['refused_per_episode']:.3f}  episodes with a refusal "
        f"{r['collision_episode_rate']:.3f}"
    )
    print(
        f"eval: found {report.found_path_rate:.1%}, collisions {report.collision_rate:.1%} "
        f"({report.trials} x {len(report.repeats)} trials)"
    )
    return 0
