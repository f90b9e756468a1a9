"""Train and evaluate GridNav imitation learners (BC, DAgger) against the A* expert.

    mjpath imitate --algo bc --seed 0
    mjpath imitate --algo dagger --history 3 --visits --hidden 256 256 --loss optimal
    mjpath imitate --algo astar            # evaluate the expert itself
    mjpath imitate --checkpoint runs/.../checkpoint.safetensors   # evaluate only
    mjpath imitate --algo dqn --history 3 --visits --dqn-steps 300000
    mjpath imitate --dqn-checkpoint runs/GridNav.../checkpoint.safetensors  # a DQN

``--algo dqn`` trains learning.dqn on mjpath/GridNav-v0 with the same feature layout
(learning/imitation_dqn.py; its run folder is <out>/dqn) and scores the greedy
Q-network with the same metrics, on the same held-out maps.

Issue 7 names this ``mjpath train --algo bc|dagger``; train.py is the DQN
entry point, so the imitation learners live here with the same flag style until
the two are merged. A run writes ``runs/GridNav-v0__<algo>__<seed>__<time>/``
with config.json, checkpoint.safetensors (weights + feature layout + architecture) and
eval.json (held-out maps ``map_seeds(--eval-root, --eval-maps)``, never used for
training). Exit 1 with one line on a user error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from learning import runs
from learning.checkpoint_file import load_checkpoint, save_checkpoint
from learning.imitation import BCConfig, DAggerConfig, ImitateConfig, PolicyMLP, imitate
from learning.imitation_dqn import QNavNet, train_gridnav_dqn
from learning.imitation_eval import evaluate_navigator
from learning.seeding import seed_everything
from mjpath.commands.dataset import add_spec_args, spec_from_args
from sim.atomic import write_json_atomic
from sim.gridmaps import map_seeds, maps_from_seeds
from sim.paths import external_data_dir


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--algo", choices=["bc", "dagger", "dqn", "astar", "optimistic", "random"], default="bc"
    )
    p.add_argument("--dqn-steps", type=int, default=300_000, help="DQN: env steps")
    p.add_argument(
        "--dqn-checkpoint", type=Path, help="evaluate a GridNav DQN checkpoint.safetensors"
    )
    p.add_argument("--seed", type=int, default=0, help="torch/init seed and split seed")
    p.add_argument("--train-maps", type=int, default=2000)
    p.add_argument("--map-root", type=int, default=0, help="seed root of training maps")
    p.add_argument("--eval-maps", type=int, default=1000)
    p.add_argument("--eval-root", type=int, default=999, help="seed root of held-out maps")
    p.add_argument("--max-steps", type=int, default=100)
    add_spec_args(p)
    p.add_argument("--hidden", type=int, nargs="+", default=[64, 32])
    p.add_argument("--dropout", type=float, default=0.2)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--lr-decay", type=float, default=0.98)
    p.add_argument("--batch-size", type=int, default=64)
    p.add_argument("--epochs", type=int, default=100)
    p.add_argument("--patience", type=int, default=10)
    p.add_argument("--loss", choices=["label", "optimal"], default="label")
    p.add_argument("--dagger-iters", type=int, default=5)
    p.add_argument("--beta", type=float, default=0.5)
    p.add_argument("--beta-decay", type=float, default=0.5)
    p.add_argument("--rollout-steps", type=int, default=50)
    p.add_argument("--fresh-maps", type=int, default=0, help="DAgger: new maps per round")
    p.add_argument("--fresh-root", type=int, default=1, help="DAgger: seed root of those")
    p.add_argument("--checkpoint", type=Path, help="evaluate this checkpoint instead of training")
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument(
        "--out",
        "--run-dir",
        dest="out",
        type=Path,
        help="run folder (default runs/<env>__<algo>__<seed>__<time>)",
    )
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    seed_everything(args.seed)
    try:
        if args.eval_root in (args.map_root, args.fresh_root if args.fresh_maps else None):
            raise ValueError("--eval-root must differ from --map-root and --fresh-root")
        eval_maps = maps_from_seeds(map_seeds(args.eval_root, args.eval_maps))
        run_dir = args.out or runs.default_run_dir("mjpath/GridNav-v0", args.algo, args.seed)
        config, test, net = vars(args).copy(), None, None
        if args.checkpoint is not None:
            net = PolicyMLP.from_checkpoint(load_checkpoint(args.checkpoint))
            config["algo"] = args.algo = "checkpoint"
        elif args.dqn_checkpoint is not None:
            net = QNavNet.from_checkpoint(args.dqn_checkpoint)
            config["algo"] = args.algo = "dqn_checkpoint"
        elif args.algo == "dqn":
            net, summary = train_gridnav_dqn(
                spec_from_args(args), total_steps=args.dqn_steps, seed=args.seed,
                run_dir=run_dir / "dqn",
            )  # fmt: skip
            config["dqn"] = summary
        elif args.algo in ("bc", "dagger"):
            cfg = ImitateConfig(
                algo=args.algo,
                train_maps=args.train_maps,
                map_root=args.map_root,
                split_seed=args.seed,
                spec=spec_from_args(args),
                bc=BCConfig(
                    tuple(args.hidden),
                    args.dropout,
                    args.lr,
                    args.lr_decay,
                    args.batch_size,
                    args.epochs,
                    args.patience,
                    args.loss,
                    seed=args.seed,
                ),
                dagger=DAggerConfig(
                    args.dagger_iters,
                    args.beta,
                    args.beta_decay,
                    args.rollout_steps,
                    seed=args.seed,
                    fresh_maps=args.fresh_maps,
                    fresh_root=args.fresh_root,
                ),
            )
            res = imitate(cfg)
            net, test = res.net, res.test
            config = {
                "cli": {k: str(v) for k, v in vars(args).items()},
                **cfg.to_dict(),
                "train_seconds": res.seconds,
                "dagger_rounds": res.rounds,
                "samples": {"train": len(res.train), "val": len(res.val), "test": len(res.test)},
            }
            save_checkpoint(
                run_dir / runs.CHECKPOINT_NAME, net.checkpoint({"config": cfg.to_dict()})
            )
        report = evaluate_navigator(
            args.algo,
            eval_maps,
            net=net,
            max_steps=args.max_steps,
            test=test,
            external=_external_dataset(),
            seed=args.seed,
        )
        write_json_atomic(
            run_dir / "config.json",
            {k: str(v) if isinstance(v, Path) else v for k, v in config.items()},
        )
        write_json_atomic(run_dir / "eval.json", report)
    except (ValueError, OSError, KeyError, TypeError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    r = report["rollout"]
    eff = "n/a" if r["path_efficiency"] is None else f"{r['path_efficiency']:.3f}"
    print(
        f"{run_dir}: success {r['success_rate']:.3f}  efficiency {eff}  "
        f"collisions/ep {r['collisions_per_episode']:.3f}  "
        f"on-policy optimal {r['on_policy_optimal_acc']:.3f}"
    )
    return 0


def _external_dataset() -> Path | None:
    """The peer's navigator dataset (``$MJPATH_DATA`` or ../shared/data), when present."""
    root = external_data_dir()
    path = root / "robot_navigation" / "large_training_dataset.npz" if root else None
    return path if path is not None and path.is_file() else None


if __name__ == "__main__":
    sys.exit(main())
