"""Train and evaluate 3-D UAV imitation learners (BC, DAgger) against the lattice expert.

    mjpath imitate-uav --algo dagger                       # D4 (delta 0.5)
    mjpath imitate-uav --algo dagger --history 3 --visits
    mjpath imitate-uav --algo dagger --layout clutter --delta 0.2
    mjpath imitate-uav --algo expert                        # score the expert
    mjpath imitate-uav --checkpoint runs/.../checkpoint.safetensors  # evaluate only

Env: ``mjpath/UavSensor-v0`` with ``--layout``/``--delta`` (default d4 / 0.5: the
scenes of ``mjpath/UavGrid-D4-v0``, seed for seed). A run writes
``runs/UavSensor-v0__<algo>__<seed>__<time>/`` with config.json, checkpoint.safetensors
(``mjpath-imitation-uav-v1``), eval.json (``--eval-trials`` episodes on the seeds of
``mjpath evaluate --seed <eval-seed>``'s first repeat, never trained on; masked
and unmasked rollouts) and, for a memoryless policy, dqn_checkpoint.safetensors, which
``mjpath evaluate --checkpoint`` and ``mjpath render --checkpoint`` load.
Exit 1 with one line on a user error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from learning import runs
from learning.checkpoint_file import load_checkpoint, save_checkpoint
from learning.imitation import BCConfig
from learning.imitation_uav import (
    ENV_ID,
    UavFeatures,
    UavImitateConfig,
    UavPolicyNet,
    evaluate_uav,
    imitate_uav,
    to_dqn_checkpoint,
)
from learning.imitation_uav_policy import CHECKPOINT_FORMAT as UAV_CHECKPOINT_FORMAT
from learning.seeding import seed_everything
from sim.atomic import write_json_atomic
from sim.limits import MAX_TRIALS, bounded_int


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--algo", choices=["bc", "dagger", "expert"], default="dagger")
    p.add_argument("--layout", default="d4", help="d4, d3, clutter, empty")
    p.add_argument("--delta", type=float, default=0.5, help="lattice step (m)")
    p.add_argument("--seed", type=int, default=0, help="torch seed and DAgger mixing")
    p.add_argument("--train-scenes", type=int, default=2000)
    p.add_argument("--val-scenes", type=int, default=200)
    p.add_argument("--rays", action="store_true", help="add the 14 rangefinders")
    p.add_argument("--history", type=int, default=0, help="last k actions one-hot")
    p.add_argument("--visits", action="store_true", help="visit counts over the patch")
    p.add_argument("--refused", action="store_true", help="moves refused from here (6 flags)")
    p.add_argument("--hidden", type=int, nargs="+", default=[256, 256])
    p.add_argument("--dropout", type=float, default=0.1)
    p.add_argument("--lr", type=float, default=2e-3)
    p.add_argument("--batch-size", type=int, default=256)
    p.add_argument("--epochs", type=int, default=40)
    p.add_argument("--patience", type=int, default=5)
    p.add_argument("--loss", choices=["label", "optimal"], default="optimal")
    p.add_argument("--dagger-iters", type=int, default=4)
    p.add_argument("--fresh-scenes", type=int, default=1000, help="DAgger: scenes per round")
    p.add_argument("--beta", type=float, default=0.5)
    p.add_argument("--eval-trials", type=bounded_int(MAX_TRIALS), default=1000)
    p.add_argument("--eval-seed", type=int, default=0)
    p.add_argument("--checkpoint", type=Path, help="evaluate this checkpoint.safetensors instead")
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--out", type=Path, help="run folder (default runs/<env>__<algo>__...)")
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    seed_everything(args.seed)
    env_kwargs = {"layout": args.layout, "delta": args.delta}
    run_dir = args.out or runs.default_run_dir(ENV_ID, args.algo, args.seed)
    try:
        config: dict = {"cli": {k: str(v) for k, v in vars(args).items()}}
        net = None
        if args.checkpoint is not None:
            ckpt = load_checkpoint(args.checkpoint, kind=UAV_CHECKPOINT_FORMAT)
            net = UavPolicyNet.from_checkpoint(ckpt)
            env_kwargs = ckpt.get("env_kwargs", env_kwargs)
        elif args.algo != "expert":
            bc = BCConfig(tuple(args.hidden), args.dropout, args.lr, 0.98, args.batch_size,
                          args.epochs, args.patience, args.loss, seed=args.seed)  # fmt: skip
            cfg = UavImitateConfig(
                algo=args.algo, env_kwargs=env_kwargs, train_scenes=args.train_scenes,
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
        report = evaluate_uav(
            net, trials=args.eval_trials, eval_seed=args.eval_seed, env_kwargs=env_kwargs
        )
        if net is not None:
            report["rollout_unmasked"] = evaluate_uav(
                net,
                trials=args.eval_trials,
                eval_seed=args.eval_seed,
                env_kwargs=env_kwargs,
                mask_blocked=False,
                mask_refused=False,
            )["rollout"]
        report["algo"] = "checkpoint" if args.checkpoint else args.algo
        write_json_atomic(run_dir / "config.json", config)
        write_json_atomic(run_dir / "eval.json", report)
    except (ValueError, OSError, KeyError, TypeError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    r = report["rollout"]
    eff = "n/a" if r["path_efficiency"] is None else f"{r['path_efficiency']:.3f}"
    print(
        f"{run_dir}: success {r['success_rate']:.3f}  efficiency {eff}  "
        f"refused/ep {r['refused_per_episode']:.3f}  episodes with a refusal "
        f"{r['collision_episode_rate']:.3f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
