"""``mjpath train --env mjpath/GridNav-v0``: BC, DAgger and the DQN on the 2-D navigator.

    mjpath train --env mjpath/GridNav-v0 --algo bc --seed 0
    mjpath train --env mjpath/GridNav-v0 --algo dagger --history 3 --visits --hidden 256 256 --loss optimal
    mjpath train --env mjpath/GridNav-v0 --algo dqn --history 3 --visits [--steps 300000]
    mjpath train --env mjpath/GridNav-v0 --algo astar|optimistic|random   # score a baseline
    mjpath train --env mjpath/GridNav-v0 --checkpoint C                   # re-score, no training

Reached through ``mjpath train`` (not a verb of its own). ``--algo dqn`` trains
learning.dqn.train with ``GRIDNAV_DQN`` (learning/imitation/gridnav/dqn.py; ``--set KEY=VALUE``
overrides a field) on the same feature layout. A run writes
``runs/GridNav-v0__<algo>__<seed>__<time>/`` with checkpoint.safetensors (weights +
feature layout + architecture; the DQN's run files), config.json and eval.json:
the reliability test of ``mjpath evaluate`` on ``--eval-trials`` env trials at
``--eval-seed`` (top-level keys, the schema every learner and planner shares; the
optimistic replanner, whose memory lives in the batched simulator, has none) and, under
``"heldout"``, the learners' benchmark on the held-out maps
``map_seeds(--eval-root, --eval-maps)``, never trained on (learning/imitation/gridnav/eval.py).
Exit 1 with one line on a user error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from learning.dqn.presets import apply_overrides
from learning.evaluation.harness import Policy, ScriptedPolicy, evaluate
from learning.experiments import runs
from learning.experiments.checkpoint_file import load_checkpoint, save_checkpoint
from learning.imitation.fit import BCConfig
from learning.imitation.gridnav.data import ExpertPolicy
from learning.imitation.gridnav.dqn import GRIDNAV_DQN, QNavNet, train_gridnav_dqn
from learning.imitation.gridnav.eval import evaluate_navigator
from learning.imitation.gridnav.policy import (
    CHECKPOINT_FORMAT,
    ENV_ID,
    GridNavPolicy,
    PolicyMLP,
    spec_kwargs,
)
from learning.imitation.gridnav.train import DAggerConfig, ImitateConfig, imitate
from learning.seeding import seed_everything
from mjpath.commands.dataset import add_spec_args, spec_from_args
from mjpath.parser import ArgumentParser
from sim.core.paths import external_data_file
from sim.gridnav.maps import map_seeds, maps_from_seeds
from sim.io.atomic import write_json_atomic
from sim.io.limits import MAX_REPEATS, MAX_TRIALS, bounded_int

LEARNERS, BASELINES = ("bc", "dagger", "dqn"), ("astar", "optimistic", "random")


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="mjpath train", description=__doc__.splitlines()[0])
    p.add_argument("--env", default=ENV_ID, choices=[ENV_ID])
    p.add_argument("--algo", choices=[*LEARNERS, *BASELINES], default="bc")
    p.add_argument("--checkpoint", type=Path, help="re-score a GridNav checkpoint (any learner)")
    p.add_argument("--seed", type=int, default=0, help="torch/init seed and split seed")
    p.add_argument("--train-maps", type=int, default=2000)
    p.add_argument("--map-root", type=int, default=0, help="seed root of training maps")
    p.add_argument("--eval-maps", type=int, default=1000)
    p.add_argument("--eval-root", type=int, default=999, help="seed root of held-out maps")
    p.add_argument("--max-steps", type=int, default=100)
    add_spec_args(p)
    bc = p.add_argument_group("behaviour cloning (also each DAgger refit)")
    bc.add_argument("--hidden", type=int, nargs="+", default=[64, 32])
    bc.add_argument("--dropout", type=float, default=0.2)
    bc.add_argument("--lr", type=float, default=1e-3)
    bc.add_argument("--lr-decay", type=float, default=0.98)
    bc.add_argument("--batch-size", type=int, default=64)
    bc.add_argument("--epochs", type=int, default=100)
    bc.add_argument("--patience", type=int, default=10)
    bc.add_argument("--loss", choices=["label", "optimal"], default="label")
    dg = p.add_argument_group("DAgger")
    dg.add_argument("--dagger-iters", type=int, default=5)
    dg.add_argument("--beta", type=float, default=0.5)
    dg.add_argument("--beta-decay", type=float, default=0.5)
    dg.add_argument("--rollout-steps", type=int, default=50)
    dg.add_argument("--fresh-maps", type=int, default=0, help="new maps per round")
    dg.add_argument("--fresh-root", type=int, default=1, help="seed root of those")
    dq = p.add_argument_group("DQN (--algo dqn)")
    dq.add_argument("--steps", type=int, default=GRIDNAV_DQN.total_steps, help="env steps")
    dq.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a GRIDNAV_DQN field (JSON value)")  # fmt: skip
    dq.add_argument("--no-progress", action="store_true")
    ev = p.add_argument_group("the shared reliability test (eval.json's top level)")
    ev.add_argument("--eval-trials", type=bounded_int(MAX_TRIALS, minimum=0), default=1000,
                    help="0 skips it")  # fmt: skip
    ev.add_argument("--eval-repeats", type=bounded_int(MAX_REPEATS), default=1)
    ev.add_argument("--eval-seed", type=int, default=12345)
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--out", "--run-dir", dest="out", type=Path,
                   help="run folder (default runs/<env>__<algo>__<seed>__<time>)")  # fmt: skip
    return p


def _load_net(path: Path) -> PolicyMLP | QNavNet:
    """The navigator net of a GridNav imitation or DQN checkpoint."""
    tree = load_checkpoint(path)
    if tree.get("format") == CHECKPOINT_FORMAT:
        return PolicyMLP.from_checkpoint(tree)
    if tree.get("format") == runs.CHECKPOINT_FORMAT:
        return QNavNet.from_checkpoint(path)
    raise ValueError(f"{path}: a {tree.get('format')!r} checkpoint is no GridNav navigator")


def _policy(algo: str, net: PolicyMLP | QNavNet | None, seed: int) -> Policy | None:
    """The ``learning.evaluation.harness`` policy of a navigator (None: the optimistic replanner,
    whose seen-map memory lives in ``GridNavSim`` only)."""
    if net is not None:
        # a DQN acts greedily without a mask, as mjpath evaluate's QPolicy does
        dqn = isinstance(net, QNavNet)
        return GridNavPolicy(net, mask_blocked=not dqn, name="dqn" if dqn else algo)
    if algo == "astar":
        return ExpertPolicy()
    if algo == "random":
        rng = np.random.default_rng(seed)
        return ScriptedPolicy(lambda _obs: int(rng.integers(0, 4)), name="random")
    return None


def _bc_config(args: argparse.Namespace) -> BCConfig:
    return BCConfig(tuple(args.hidden), args.dropout, args.lr, args.lr_decay, args.batch_size,
                    args.epochs, args.patience, args.loss, seed=args.seed)  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    torch.set_num_threads(args.threads)
    seed_everything(args.seed)
    algo = "checkpoint" if args.checkpoint is not None else args.algo
    try:
        if args.eval_root in (args.map_root, args.fresh_root if args.fresh_maps else None):
            raise ValueError("--eval-root must differ from --map-root and --fresh-root")
        eval_maps = maps_from_seeds(map_seeds(args.eval_root, args.eval_maps))
        run_dir = args.out or runs.default_run_dir(ENV_ID, algo, args.seed)
        cli = {k: str(v) for k, v in vars(args).items()}
        config: dict | None = {"cli": cli, "algo": algo}
        test, net = None, None
        if args.checkpoint is not None:
            net = _load_net(args.checkpoint)
        elif algo == "dqn":
            base = apply_overrides(GRIDNAV_DQN, args.set)
            net, summary = train_gridnav_dqn(
                spec_from_args(args), total_steps=args.steps, seed=args.seed, run_dir=run_dir,
                base=base, progress=not args.no_progress,
            )  # fmt: skip
            config = None  # the DQN wrote its own config.json (resume reads it)
            cli["dqn"] = summary
        elif algo in ("bc", "dagger"):
            cfg = ImitateConfig(
                algo=algo, train_maps=args.train_maps, map_root=args.map_root,
                split_seed=args.seed, spec=spec_from_args(args), bc=_bc_config(args),
                dagger=DAggerConfig(
                    args.dagger_iters, args.beta, args.beta_decay, args.rollout_steps,
                    seed=args.seed, fresh_maps=args.fresh_maps, fresh_root=args.fresh_root,
                ),
            )  # fmt: skip
            res = imitate(cfg)
            net, test = res.net, res.test
            config = {
                "cli": cli,
                **cfg.to_dict(),
                "train_seconds": res.seconds,
                "dagger_rounds": res.rounds,
                "samples": {"train": len(res.train), "val": len(res.val), "test": len(res.test)},
            }
            save_checkpoint(
                run_dir / runs.CHECKPOINT_NAME, net.checkpoint({"config": cfg.to_dict()})
            )
        bench = evaluate_navigator(
            algo, eval_maps, net=net, max_steps=args.max_steps, test=test,
            external=_external_dataset(), seed=args.seed,
        )  # fmt: skip
        report: dict = {}
        policy = _policy(algo, net, args.seed)
        if policy is not None and args.eval_trials > 0:
            spec = net.spec if net is not None else spec_from_args(args)
            report = evaluate(
                ENV_ID, policy, trials=args.eval_trials, repeats=args.eval_repeats,
                seed=args.eval_seed, env_kwargs={**spec_kwargs(spec), "max_steps": args.max_steps},
            ).to_dict()  # fmt: skip
        if config is not None:
            write_json_atomic(run_dir / "config.json", config)
        write_json_atomic(run_dir / "eval.json", {**report, "heldout": bench})
    except (ValueError, OSError, KeyError, TypeError, RuntimeError) as exc:
        print(f"mjpath train: error: {exc}", file=sys.stderr)
        return 1
    r = bench["rollout"]
    eff = "n/a" if r["path_efficiency"] is None else f"{r['path_efficiency']:.3f}"
    print(
        f"{run_dir}: success {r['success_rate']:.3f}  efficiency {eff}  "
        f"collisions/ep {r['collisions_per_episode']:.3f}  "
        f"on-policy optimal {r['on_policy_optimal_acc']:.3f}"
    )
    if report:
        print(
            f"eval: found {report['found_path_rate']:.1%}, collisions "
            f"{report['collision_rate']:.1%} ({report['trials']} x {len(report['repeats'])} trials)"
        )
    return 0


def _external_dataset() -> Path | None:
    """The peer's navigator dataset (``$MJPATH_DATA`` or the checkout's tests/data), when present."""
    return external_data_file("robot_navigation/large_training_dataset.npz")
