"""The Cubli margin (experiment B's yardstick): what the scripted controller achieves, and a checkpoint against it.

    python scripts/cubli_margin.py                         # the figures of the env spec
    python scripts/cubli_margin.py --checkpoint runs/X/checkpoint.safetensors runs/Y/checkpoint.safetensors --seed 2024

Without ``--checkpoint``: the closed-loop :class:`sim.cubli.scripted.ThresholdController`
on ``--seeds`` seeded episodes (reach rate, steps and seconds to y_goal, the period
between brakes, faces per second, distance at the step limit) and the open-loop cycle
swept over spin/brake lengths (which periods reach y_goal on each of ``--sweep-seeds``
episodes). With ``--checkpoint``: each greedy policy and the scripted controller on the same
``--repeats`` x ``--trials`` episodes (:func:`learning.evaluation.cubli_yardstick.compare_to_scripted`),
and the faces each tips forward in those episodes (``RollReport.faces``).
``--json`` writes the figures. Exit 0; 1 with one line on stderr for an unusable
checkpoint or a checkpoint of another env; 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

from learning.evaluation.cubli_yardstick import (
    CUBLI,
    ControllerPolicy,
    compare_to_scripted,
    roll,
)
from learning.evaluation.harness import QPolicy
from learning.experiments import runs
from sim.cubli.scripted import PeriodicController, ThresholdController, rollout
from sim.envs.cubli import BRAKE


def margin(seeds: int, sweep_seeds: int, spins: range, brakes: range) -> dict:
    """The scripted figures on the thesis task (see the module docstring)."""
    env = gym.make(CUBLI)
    rolls = [rollout(env, ThresholdController(), seed=s) for s in range(seeds)]
    reached = [r for r in rolls if r.success]
    steps = [r.steps for r in reached]
    periods = np.concatenate([np.diff(np.flatnonzero(r.actions == BRAKE)) for r in rolls])
    dt = rolls[0].control_dt
    long = rollout(gym.make(CUBLI, y_goal=1e3), ThresholdController(), seed=0)
    sweep = []
    for spin in spins:
        for brake in brakes:
            rs = [rollout(env, PeriodicController(spin, brake), seed=s) for s in range(sweep_seeds)]
            ok = [r.steps for r in rs if r.success]
            sweep.append({"spin": spin, "brake": brake, "period": spin + brake,
                          "reach_rate": len(ok) / sweep_seeds, "max_steps": max(ok) if ok else None})  # fmt: skip
    reliable = [row for row in sweep if row["reach_rate"] == 1.0]
    fastest = min(reliable, key=lambda row: (row["max_steps"], row["period"])) if reliable else None
    return {
        "seeds": seeds,
        "sweep_seeds": sweep_seeds,
        "control_dt_s": dt,
        "reach_rate": len(reached) / seeds,
        "steps_to_goal": [min(steps), float(np.mean(steps)), max(steps)] if steps else None,
        "time_to_goal_s": float(np.mean([r.seconds for r in reached])) if reached else None,
        "brake_period_steps": sorted({int(p) for p in periods}),
        "faces_per_s": 1.0 / (float(np.median(periods)) * dt),
        "at_step_limit": {"steps": long.steps, "faces": long.faces, "distance_m": long.distance},
        "open_loop_sweep": sweep,
        "open_loop_fastest_reliable": fastest,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--checkpoint", type=Path, nargs="+", help="checkpoint.safetensors of Cubli DQNs"
    )
    parser.add_argument("--seeds", type=int, default=100, help="scripted: seeded episodes")
    parser.add_argument("--sweep-seeds", type=int, default=5, help="open-loop sweep: episodes each")
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0, help="trial seed of the comparison")
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args(argv)
    if min(args.seeds, args.sweep_seeds, args.trials, args.repeats) < 1:
        parser.error("--seeds, --sweep-seeds, --trials and --repeats must be >= 1")
    if args.checkpoint is None:
        out = margin(args.seeds, args.sweep_seeds, range(12, 19), range(1, 7))
        print(json.dumps({k: v for k, v in out.items() if k != "open_loop_sweep"}, indent=1))
    else:
        policies = []
        for path in args.checkpoint:  # all of them first: a bad one fails before any rollout
            try:
                policy, payload = QPolicy.from_checkpoint(str(path))
                if payload["env_id"] != CUBLI:
                    raise runs.CheckpointError(
                        f"{path} is a {payload['env_id']} policy, not {CUBLI}"
                    )
            except (runs.CheckpointError, ValueError, KeyError) as exc:
                print(f"cubli_margin.py: error: {exc}", file=sys.stderr)
                return 1
            policies.append((path, policy, payload["env_kwargs"]))
        trials = {"trials": args.trials, "repeats": args.repeats, "seed": args.seed}
        scripted = roll(ControllerPolicy(), None, **trials)
        out = {"checkpoints": []}
        for path, policy, env_kwargs in policies:
            row = compare_to_scripted(policy, env_kwargs, **trials, scripted=scripted)
            faces = np.asarray(row["policy"]["faces"])  # the same episodes' travel
            row["faces_forward"] = {"mean": float(faces.mean()), "max": int(faces.max()),
                                    "episodes_with_a_face": float(np.mean(faces > 0)),
                                    "counts": np.bincount(faces - faces.min()).tolist(),
                                    "min": int(faces.min())}  # fmt: skip
            out["checkpoints"].append({"checkpoint": str(path), **row})
            p, s = row["policy"], row["scripted"]
            print(f"{path}: reaches y_goal in {p['reach_rate']:.1%} of {p['episodes']} episodes "
                  f"(per repeat {', '.join(f'{x:.0%}' for x in p['reach_rate_per_repeat'])}), "
                  f"{p['mean_time_s']:.2f} s; scripted: {s['reach_rate']:.1%}, {s['mean_time_s']:.2f} s; "
                  f"speed ratio {row['speed_ratio']:.3f}; faces forward per episode: mean "
                  f"{faces.mean():.2f}, max {faces.max()}, >= 1 in {np.mean(faces > 0):.0%}")  # fmt: skip
    if args.json is not None:
        runs.write_json_atomic(args.json, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
