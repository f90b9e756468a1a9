"""The thesis' reliability test for any trained policy or a planner, on the same random trials.

    mjpath evaluate --checkpoint runs/X/checkpoint.safetensors --trials 1000 --repeats 3 --json out.json
    mjpath evaluate --planner astar --env mjpath/UavGrid-D4-v0 --json astar.json
    mjpath evaluate --planner lattice --env mjpath/ArmReachObstacles-v0 --mode dynamic --trials 20
    mjpath evaluate --planner rrt_connect --env mjpath/ArmReachObstacles-v0 --mode dynamic
    mjpath evaluate --checkpoint C --mode dynamic    # also fly the paths in MuJoCo
    mjpath evaluate --checkpoint C --acting greedy   # a checkpoint without its episode memory
    mjpath evaluate --checkpoint C --mode dynamic --vehicle quadrotor \
        --set-env robot_radius=0.065    # the rotor-level quadrotor, planned for its radius

Trials are drawn from ``--seed``: the same seed gives every policy the same layouts,
starts and goals (see learning/evaluation/harness.py). A checkpoint of any learner -- DQN,
GridNav or UAV imitation, memory policies included -- loads through
``learning.evaluation.policies.load_policy`` and brings its env id and kwargs; ``--env`` may
name another env with the same spaces (e.g. the T1 variant). Every report has the
same keys, for planners and learners alike (``learning.evaluation.harness.EvalReport``).
Exit 0 on success; 1 with one line on stderr for a corrupt or mismatched checkpoint,
an unknown env or an unavailable mode; 2 for bad arguments.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import gymnasium as gym

from learning.env_ids import make_env
from learning.evaluation.arm_baselines import ArmLatticePolicy
from learning.evaluation.arm_sampling import SAMPLING, ArmSamplingPlanner
from learning.evaluation.harness import evaluate
from learning.evaluation.planner_policies import ContinuousPlanner, LatticePlannerPolicy
from learning.evaluation.policies import ACTINGS, check_fits, load_policy
from learning.experiments.checkpoint_file import CheckpointError
from learning.imitation.gridnav.data import ExpertPolicy
from learning.imitation.gridnav.policy import ENV_ID as GRIDNAV_ID
from mjpath.parser import ArgumentParser, env_id_arg
from sim.io.atomic import write_json_atomic
from sim.io.limits import MAX_REPEATS, MAX_TRIALS, bounded_int


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--checkpoint", type=Path, help="checkpoint.safetensors of any learner")
    source.add_argument("--planner", choices=PLANNERS, metavar="|".join(PLANNERS),
                        help="baseline. UavGrid: astar = planners.astar on the occupancy lattice, "
                        "optimal = the exact lattice optimum (the path ratio's yardstick); ArmReach*: "
                        "lattice (= optimal) = the fewest-move joint-lattice path, boxes certified; "
                        "sampling planners (OMPL) are scored on their continuous path, in the "
                        "workspace (UAV) or joint space (arm)")  # fmt: skip
    parser.add_argument("--env", type=env_id_arg, help="gymnasium id (default: the checkpoint's)")
    parser.add_argument("--set-env", action="append", default=[], metavar="KEY=VALUE",
                        help="env keyword (JSON value); default: the checkpoint's env kwargs")  # fmt: skip
    parser.add_argument("--trials", type=bounded_int(MAX_TRIALS), default=1000)
    parser.add_argument("--repeats", type=bounded_int(MAX_REPEATS), default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--mode", choices=["kinematic", "dynamic"], default="kinematic")
    parser.add_argument("--vehicle", choices=["point", "quadrotor"], default="point",
                        help="what flies the paths in --mode dynamic")  # fmt: skip
    parser.add_argument("--wind", type=float, default=0.0,
                        help="--mode dynamic: gust intensity (m/s) the paths are flown in")  # fmt: skip
    parser.add_argument("--path-ratio-trials", type=bounded_int(MAX_TRIALS, minimum=0), default=None,
                        metavar="N", help="the path ratio over the first N trials of each repeat "
                        "(the arm among boxes builds its yardstick lattice in seconds a trial)")  # fmt: skip
    parser.add_argument("--acting", choices=ACTINGS, default=None,
                        help="a DQN or PQN checkpoint's acting rule: greedy, or greedy with the "
                        "episode memory (learning/dqn/episode_memory.py; ArmReach with "
                        "observe_joints, UavGrid); default: the checkpoint's")  # fmt: skip
    parser.add_argument("--json", type=Path, help="write the report here")
    args = parser.parse_args(argv)
    try:
        if args.checkpoint is not None:
            policy, payload = load_policy(args.checkpoint, args.acting)
            env_id = args.env or payload["env_id"]
            env_kwargs = dict(payload["env_kwargs"]) if env_id == payload["env_id"] else {}
        else:
            if args.acting is not None:
                raise ValueError("--acting is a checkpoint's acting rule; a planner has none")
            if args.env is None:
                raise ValueError("--planner needs --env")
            policy = planner_policy(args.planner, args.env)
            payload, env_id, env_kwargs = None, args.env, {}
        for item in args.set_env:
            key, _, value = item.partition("=")
            try:
                env_kwargs[key] = json.loads(value)
            except json.JSONDecodeError:
                env_kwargs[key] = value
        if payload is not None:
            env = make_env(env_id, env_kwargs)
            try:
                check_fits(payload, env, env_id)
            finally:
                env.close()
        report = evaluate(env_id, policy, trials=args.trials, repeats=args.repeats, seed=args.seed,
                          env_kwargs=env_kwargs, mode=args.mode, vehicle=args.vehicle,
                          path_ratio_trials=args.path_ratio_trials, wind=args.wind)  # fmt: skip
    except (ValueError, RuntimeError, CheckpointError, gym.error.Error) as exc:
        print(f"mjpath evaluate: error: {exc}", file=sys.stderr)
        return 1
    out = report.to_dict()
    if args.checkpoint is not None:
        out["checkpoint"] = str(args.checkpoint)
    if args.json is not None:
        write_json_atomic(args.json, out)
    print(
        f"{env_id} {policy.name}: found {report.found_path_rate:.1%} (std {report.found_path_rate_std:.1%}), "
        f"collisions {report.collision_rate:.1%}, path ratio {report.mean_path_ratio:.3f}, "
        f"{report.trials} x {len(report.repeats)} trials in {report.seconds:.1f} s"
    )
    if report.physics is not None:
        p = report.physics
        extra = (
            f", max tilt {p['max_max_tilt_deg']:.1f} deg, saturated {p['mean_saturation_fraction']:.2%}"
            if "max_max_tilt_deg" in p
            else ""
        )
        print(
            f"physics ({p['vehicle']}): found {p['physics_found_path_rate']:.1%}, "
            f"collisions {p['physics_collision_rate']:.1%}, "
            f"time to goal {p['mean_time_to_goal']:.2f} s{extra}"
        )
    return 0


#: --planner's choices: the UAV's, the arm's lattice and the OMPL planners of both
PLANNERS = ["astar", "optimal", "lattice", "rrt_connect", "rrt_connect_smoothed", "rrt", "rrt_star",
            "informed_rrt_star", "bit_star", "prm", "prm_star"]  # fmt: skip
#: sampling planners the UAV baselines take (sim.uav.planning.plan_uav)
UAV_SAMPLING = ("rrt_connect", "rrt", "prm")


def planner_policy(name: str, env_id: str):
    """The baseline ``--planner name`` on ``env_id``; ValueError where it does not apply."""
    smoothed, base = name.endswith("_smoothed"), name.removesuffix("_smoothed")
    if env_id == GRIDNAV_ID:  # the grid is the geometry: its own A* expert
        if name != "astar":
            raise ValueError(f"--planner {name}: mjpath/GridNav-v0 has only the astar baseline")
        return ExpertPolicy()
    if env_id.startswith("mjpath/ArmReach"):
        if name in ("optimal", "lattice"):  # the joint lattice's fewest-move path
            return ArmLatticePolicy()
        if base in SAMPLING:
            return ArmSamplingPlanner(base, smoothed=smoothed)
        raise ValueError(f"--planner {name}: on the arm envs one of lattice, optimal, "
                         f"{', '.join(SAMPLING)} (and _smoothed)")  # fmt: skip
    if name in LatticePlannerPolicy.PLANNERS:
        return LatticePlannerPolicy(name)
    if base in UAV_SAMPLING:
        return ContinuousPlanner(base, smoothed=smoothed)
    raise ValueError(f"--planner {name}: on {env_id} one of {', '.join(LatticePlannerPolicy.PLANNERS)}, "
                     f"{', '.join(UAV_SAMPLING)} (and rrt_connect_smoothed); lattice is the arm's")  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())
