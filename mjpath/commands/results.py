"""The results tables of RESULTS.md that are not one evaluation: the arm planners, the quadrotor, the Cubli.

    mjpath results arm --scenes 100 --seed 0 --json runs/arm1000/arm_0.json
    mjpath results arm --scenes 1000 --planners "" --checkpoint best-c-boxes-refusal=runs/r4/s1/checkpoint.safetensors
    mjpath results quadrotor --checkpoint runs/best-d4-s0/checkpoint.safetensors \\
        --checkpoint-t1 runs/best-d4-t1-s0/checkpoint.safetensors --trials 1000
    mjpath results cubli                       # the scripted yardstick of the env spec
    mjpath results cubli --checkpoint runs/X/checkpoint.safetensors --seed 2024 --json speed.json

``arm``: random arm-boxes scenes planned by the joint lattice and RRT-Connect (and learned
rows), kinematic and physics figures (:mod:`learning.experiments.arm_results`).
``quadrotor``: the DQN's, A*'s and smoothed RRT-Connect's D4 paths flown by the point
mass and the quadrotor (:mod:`learning.experiments.quadrotor_results`). ``cubli``: the
scripted controller's figures, or checkpoints against it
(:mod:`learning.evaluation.cubli_yardstick`). Exit 0; 1 with one line on stderr for a bad
checkpoint or setting; 2 for bad arguments. This module only parses arguments.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from learning.evaluation.policies import ACTINGS
from learning.experiments.checkpoint_file import CheckpointError
from mjpath.parser import ArgumentParser
from sim.io.atomic import write_json_atomic
from sim.io.limits import MAX_REPEATS, MAX_TRIALS, bounded_int

ARM_PLANNERS = ("lattice", "rrt_connect")
QUADROTOR_ROWS = ("dqn", "astar", "rrt_connect_smoothed")


def make_parser() -> ArgumentParser:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    table = parser.add_subparsers(dest="table", required=True, metavar="arm|quadrotor|cubli")
    arm = table.add_parser("arm", help="the arm-boxes planner table")
    arm.add_argument("--scenes", type=bounded_int(MAX_TRIALS), default=1000)
    arm.add_argument("--seed", type=int, default=0)
    arm.add_argument("--checkpoint", action="append", default=[], metavar="NAME=PATH",
                     help="a learned row: an arm policy checkpoint, named NAME")  # fmt: skip
    arm.add_argument("--planners", default=",".join(ARM_PLANNERS),
                     help=f"comma-separated, of {', '.join(ARM_PLANNERS)}; '' for none")  # fmt: skip
    arm.add_argument("--acting", choices=ACTINGS, default=None,
                     help="the checkpoints' acting rule (default: each checkpoint's)")  # fmt: skip
    arm.add_argument("--json", type=Path)
    quad = table.add_parser("quadrotor", help="point mass vs quadrotor on D4 paths")
    quad.add_argument("--checkpoint", type=Path, help="the best-d4 DQN (D4 rows)")
    quad.add_argument("--checkpoint-t1", type=Path, help="the best-d4-t1 DQN (T1 rows)")
    quad.add_argument("--trials", type=bounded_int(MAX_TRIALS), default=1000)
    quad.add_argument("--seed", type=int, default=0)
    quad.add_argument("--out", type=Path, default=Path("runs/quadrotor"),
                      help="one JSON per row and table.md")  # fmt: skip
    quad.add_argument("--only", choices=["d4", "d4t1"], action="append")
    quad.add_argument("--rows", default=",".join(QUADROTOR_ROWS),
                      help=f"comma-separated subset of {', '.join(QUADROTOR_ROWS)}")  # fmt: skip
    cubli = table.add_parser("cubli", help="the Cubli's scripted yardstick, checkpoints against it")
    cubli.add_argument("--checkpoint", type=Path, nargs="+", help="checkpoints of Cubli DQNs")
    cubli.add_argument(
        "--seeds", type=bounded_int(MAX_TRIALS), default=100, help="scripted episodes"
    )
    cubli.add_argument("--sweep-seeds", type=bounded_int(MAX_TRIALS), default=5,
                       help="open-loop sweep: episodes each")  # fmt: skip
    cubli.add_argument("--trials", type=bounded_int(MAX_TRIALS), default=100)
    cubli.add_argument("--repeats", type=bounded_int(MAX_REPEATS), default=3)
    cubli.add_argument("--seed", type=int, default=0, help="trial seed of the comparison")
    cubli.add_argument("--json", type=Path, help="write the figures here")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    try:
        return {"arm": _arm, "quadrotor": _quadrotor, "cubli": _cubli}[args.table](args)
    except (ValueError, CheckpointError) as exc:
        print(f"mjpath results {args.table}: error: {exc}", file=sys.stderr)
        return 1


def _arm(args) -> int:
    from learning.experiments.arm_results import run, table

    planners = tuple(p for p in args.planners.split(",") if p)
    if any(p not in ARM_PLANNERS for p in planners):
        raise ValueError(
            f"--planners: expected some of {', '.join(ARM_PLANNERS)}, got {args.planners!r}"
        )
    checkpoints = dict(item.partition("=")[::2] for item in args.checkpoint)
    if any(not name or not path for name, path in checkpoints.items()):
        raise ValueError("--checkpoint takes NAME=PATH")
    if not planners and not checkpoints:
        raise ValueError("--planners: no rows: give --planners or --checkpoint")
    result = run(args.scenes, args.seed, checkpoints, planners, args.acting)
    if args.json:
        write_json_atomic(args.json, result)
    print(table(result))
    print(f"{args.scenes} scenes, seed {args.seed}, {result['seconds']:.0f} s")
    return 0


def _quadrotor(args) -> int:
    from learning.experiments.quadrotor_results import run

    names = tuple(args.rows.split(","))
    text = run(args.checkpoint, args.checkpoint_t1, args.trials, args.seed, args.out, args.only,
               names, on_row=lambda row: print(json.dumps(row), flush=True))  # fmt: skip
    print(text)
    return 0


def _cubli(args) -> int:
    from learning.evaluation.cubli_yardstick import compare_checkpoints, margin

    if args.checkpoint is None:
        out = margin(args.seeds, args.sweep_seeds, range(12, 19), range(1, 7))
        print(json.dumps({k: v for k, v in out.items() if k != "open_loop_sweep"}, indent=1))
    else:
        out = compare_checkpoints(args.checkpoint, args.trials, args.repeats, args.seed)
        for row in out["checkpoints"]:
            p, s, faces = row["policy"], row["scripted"], np.asarray(row["policy"]["faces"])
            print(f"{row['checkpoint']}: reaches y_goal in {p['reach_rate']:.1%} of {p['episodes']} episodes "
                  f"(per repeat {', '.join(f'{x:.0%}' for x in p['reach_rate_per_repeat'])}), "
                  f"{p['mean_time_s']:.2f} s; scripted: {s['reach_rate']:.1%}, {s['mean_time_s']:.2f} s; "
                  f"speed ratio {row['speed_ratio']:.3f}; faces forward per episode: mean "
                  f"{faces.mean():.2f}, max {faces.max()}, >= 1 in {np.mean(faces > 0):.0%}")  # fmt: skip
    if args.json is not None:
        write_json_atomic(args.json, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
