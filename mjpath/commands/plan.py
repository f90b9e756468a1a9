"""Plan a path on a scene file and write path.json.

    mjpath plan --scene s.json --planner astar|astar26|rrt|rrt_connect|rrt_star|
                           informed_rrt_star|bit_star|prm|prm_star [--seed N] [--smooth]
                           [--resolution R] [--max-iterations N] --out path.json
    mjpath plan --scene arm.json --planner lattice|rrt_connect|rrt_star|prm|... --out p.json

On an arm scene ("robot": "arm3") the waypoints are joint angles (rad) and the file
also holds the end-effector polyline (ee_path, m); sampling planners plan in joint
space to a collision-free IK goal.

path.json: waypoints (m), planner, success, cost (m), time_s, expanded, settings,
scene_sha256 -- what mjpath replay and mjpath render read. Exit 0 on a
path; 1 with one line on stderr for a bad scene, an unknown planner or no path
found (and no output file is written).
"""

from __future__ import annotations

import sys

from mjpath import arm_commands
from mjpath.parser import ArgumentParser
from sim.arm.scene import ArmScene, load_any_scene
from sim.core.pathfile import path_file
from sim.core.scene import SceneError
from sim.core.world import check_scene
from sim.io.atomic import write_json_atomic
from sim.uav.planning import PlanningError, UavPlanner, plan_uav


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", required=True)
    parser.add_argument("--planner", required=True, help=", ".join(p.value for p in UavPlanner))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--smooth", action="store_true", help="greedy shortcuts (exact checks)")
    parser.add_argument("--resolution", type=float, help="sampling motion checks (m)")
    parser.add_argument("--max-iterations", type=int, help="sampling iteration budget")
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    try:
        scene = load_any_scene(args.scene)
        extra = {}
        if args.resolution is not None:
            extra["resolution"] = args.resolution
        if args.max_iterations is not None:
            extra["max_iterations"] = args.max_iterations
        if isinstance(scene, ArmScene):
            payload, line = arm_commands.plan(scene, args, extra)
            write_json_atomic(args.out, payload)
            print(line)
            return 0
        world = check_scene(scene)
        if extra and args.planner in (UavPlanner.ASTAR, UavPlanner.ASTAR26):
            raise PlanningError("--resolution/--max-iterations apply to sampling planners only")
        result = plan_uav(world, args.planner, seed=args.seed, smoothed=args.smooth, **extra)
        if not result.success:
            raise PlanningError(f"{args.planner} found no path from start to goal")
    except (SceneError, PlanningError, ValueError) as exc:
        print(f"mjpath plan: error: {exc}", file=sys.stderr)
        return 1
    write_json_atomic(args.out, path_file(scene, result))
    print(
        f"{result.planner}: {len(result.path)} waypoints, length {result.cost:.3f} m, "
        f"{1e3 * result.time_s:.1f} ms -> {args.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
