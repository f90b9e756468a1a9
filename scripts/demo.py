"""`make demo`: the main job as it stands -- a seeded random D4 scene, described.

It draws the thesis' D4 layout (two cylinders, lambda = 3 m, delta = 0.5 m),
compiles it into MuJoCo, and prints the obstacles, the occupancy lattice MuJoCo
computed, and whether the start reaches the goal. Later stages (train, evaluate,
replay, video) extend this script.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from sim.layouts import LayoutConfig, describe, random_scene
from sim.world import World


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--delta", type=float, default=0.5)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    scene = random_scene("d4", np.random.default_rng(args.seed), LayoutConfig(delta=args.delta))
    world = World(scene)
    print(f"== mjpath demo: random D4 scene (seed {args.seed}) ==")
    print("\n".join(describe(scene, world)))
    print(f"done in {time.perf_counter() - t0:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
