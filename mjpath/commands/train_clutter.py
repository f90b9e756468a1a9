"""``mjpath train --algo dagger --env mjpath/UavClutter-v0``: DAgger from rays, goal and velocity.

    mjpath train --algo dagger --env mjpath/UavClutter-v0 --out runs/clutter_dagger
    mjpath train --algo dagger --env mjpath/UavClutter-v0 --rounds 3 --episodes 100 --margin 0
    mjpath train --algo dagger --env mjpath/UavClutter-v0 --map-view 0.2 --out runs/clutter_dagger_map

The learner of :mod:`learning.imitation.clutter.train` on the quadrotor's nine cells
(densities low / medium / high x gusts 0 / 2 / 4 m/s; ``--vehicle point`` for the point
mass). The run folder gets checkpoint.safetensors (a policy checkpoint: ``mjpath
sensing --checkpoint``, ``mjpath evaluate`` and ``mjpath render`` read it), dagger.json
(per round: beta, samples, rollout success and collisions, validation accuracy) and
eval.json: the scorecard of :mod:`learning.evaluation.clutter` on ``--eval-trials``
held-out layouts of the medium-density, 2 m/s cell. ``--map-view RADIUS`` gives the
learner its memory (:mod:`learning.imitation.clutter.map_view`): a local view of an
occupancy map built from its own rays. Exit 1 with one line on a user error.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from learning.evaluation.clutter import evaluate_clutter
from learning.experiments import runs
from learning.imitation.clutter.map_view import MapViewSpec
from learning.imitation.clutter.train import ClutterDaggerConfig, imitate_clutter
from mjpath.parser import ArgumentParser
from sim.io.atomic import write_json_atomic
from sim.io.limits import MAX_TRIALS, bounded_int

ENVS = ("mjpath/UavClutter-v0",)
ALGOS = ("dagger",)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="mjpath train --algo dagger --env mjpath/UavClutter-v0",
                            description=__doc__.splitlines()[0])  # fmt: skip
    parser.add_argument("--algo", choices=ALGOS, required=True)
    parser.add_argument("--env", choices=ENVS, required=True)
    parser.add_argument("--vehicle", choices=["point", "quadrotor"], default="quadrotor")
    parser.add_argument("--rounds", type=bounded_int(100), default=8)
    parser.add_argument("--episodes", type=bounded_int(100_000, minimum=10), default=400,
                        help="episodes per round (default 400)")  # fmt: skip
    parser.add_argument(
        "--margin", type=float, default=0.1, help="the expert's extra clearance (m)"
    )
    parser.add_argument(
        "--map-view", type=float, metavar="RADIUS", default=None,
        help="also feed the learner a local view of an occupancy map of its own rays, "
             "with moves checked at this inflation (m); off by default",
    )  # fmt: skip
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, metavar="DIR")
    parser.add_argument("--eval-trials", type=bounded_int(MAX_TRIALS, minimum=0), default=1000)
    parser.add_argument("--eval-seed", type=int, default=2024)
    args = parser.parse_args(argv)
    try:
        base = ClutterDaggerConfig()
        cfg = dataclasses.replace(
            base, cells=tuple({**c, "vehicle": args.vehicle} for c in base.cells),
            rounds=args.rounds, episodes_per_round=args.episodes, expert_margin=args.margin,
            seed=args.seed, eval_seed=args.eval_seed,
            map_view=None if args.map_view is None else MapViewSpec(radius=args.map_view),
        )  # fmt: skip
        out = args.out or runs.default_run_dir(ENVS[0], "dagger", args.seed)
        result = imitate_clutter(cfg, out)
        print(f"{ENVS[0]}: DAgger, {args.rounds} x {args.episodes} episodes, "
              f"{result.seconds:.0f} s -> {out}", file=sys.stderr)  # fmt: skip
        if args.eval_trials > 0:
            cell = {"vehicle": args.vehicle, "density": "medium", "wind": 2.0}
            report = evaluate_clutter(result.policy, cell, args.eval_trials, args.eval_seed)
            write_json_atomic(Path(out) / "eval.json", {**report.summary(), "env_kwargs": cell,
                              "train_seconds": result.seconds})  # fmt: skip
            print(f"eval (medium, 2 m/s): success {report.success_rate:.1%}, collisions "
                  f"{report.collision_rate:.1%} on {args.eval_trials} layouts", file=sys.stderr)  # fmt: skip
    except ValueError as exc:
        print(f"mjpath train: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
