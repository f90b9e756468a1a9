"""Make, check and describe scene files.

    mjpath scene random --layout d4 --seed 3 [--delta 0.5] --out s.json
    mjpath scene random --layout arm-boxes --seed 3 [--boxes 3] --out arm.json
    mjpath scene validate s.json
    mjpath scene info s.json

Exit status 0 on success; 1 with one line on stderr for a bad scene or
unsolvable layout (no traceback, no output file written); 2 for bad arguments.
"""

from __future__ import annotations

import sys

import numpy as np

from mjpath import arm_commands
from mjpath.parser import ArgumentParser
from sim.arm.scene import ArmScene, load_any_scene
from sim.core.layouts import Layout, LayoutConfig, LayoutError, describe, random_scene, solvable
from sim.core.scene import SceneError, save_scene
from sim.core.world import check_scene


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rnd = sub.add_parser("random", help="write a seeded random solvable scene")
    rnd.add_argument("--layout", choices=[*(x.value for x in Layout), "arm-boxes"], required=True)
    rnd.add_argument("--seed", type=int, required=True)
    rnd.add_argument("--side", type=float, default=3.0, help="workspace edge lambda (m)")
    rnd.add_argument("--delta", type=float, default=0.1,
                     help="lattice step (m; default 0.1, D4 T1's; the thesis' D4 T2 is 0.5)")  # fmt: skip
    rnd.add_argument("--density", type=float, default=0.1, help="clutter volume fraction")
    rnd.add_argument("--out", required=True)
    arm = rnd.add_argument_group("arm-boxes scenes")
    arm.add_argument("--boxes", type=int, default=3, help="boxes among which the arm reaches")
    arm.add_argument("--arm-delta", type=float, default=0.1, help="joint lattice step (rad)")
    arm.add_argument("--sigma", type=float, default=0.05, help="reach tolerance (m)")
    for name in ("validate", "info"):
        cmd = sub.add_parser(name, help=f"{name} a scene file")
        cmd.add_argument("scene")
    args = parser.parse_args(argv)
    try:
        if args.command == "random" and args.layout == "arm-boxes":
            print(arm_commands.scene_random(args))
            return 0
        if args.command == "random":
            cfg = LayoutConfig(side=args.side, delta=args.delta, density=args.density)
            scene = random_scene(args.layout, np.random.default_rng(args.seed), cfg)
            save_scene(scene, args.out)
            print(
                f"wrote {args.out}: {args.layout}, {len(scene.obstacles)} obstacles, seed {args.seed}"
            )
            return 0
        scene = load_any_scene(args.scene)
        if isinstance(scene, ArmScene):
            print(arm_commands.scene_check(scene, args.command, args.scene))
            return 0
        world = check_scene(scene)
        if args.command == "validate":
            if not solvable(world, scene.start, scene.goal):
                raise SceneError("goal: not reachable from start by legal lattice moves")
            print(f"{args.scene}: valid")
        else:
            print("\n".join(describe(scene, world)))
        return 0
    except (SceneError, LayoutError, OSError) as exc:
        print(f"mjpath scene: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
