"""UAV planning on MuJoCo worlds: lattice searches and OMPL with MuJoCo validity checks.

Random D4 scenes (two cylinders, lambda = 3 m) at delta 0.5 and 0.1; per planner
the median planning time over the scenes (first call, which loads OMPL and JITs
the grid A*, excluded). Target: RRT-Connect first solution <= 5 ms median.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from sim.core.layouts import Layout, LayoutConfig, random_scene
from sim.core.world import World
from sim.uav.planning import plan_uav

PLANNERS = ("astar", "astar26", "rrt_connect", "rrt", "prm")


def run(scenes: int = 30) -> dict:
    out: dict = {}
    for delta in (0.5, 0.1):
        rng = np.random.default_rng(0)
        cfg = LayoutConfig(delta=delta)
        world = World(random_scene(Layout.D4, rng, cfg))
        for planner in PLANNERS:
            plan_uav(world, planner)  # warm-up
        times: dict[str, list[float]] = {p: [] for p in PLANNERS}
        found = dict.fromkeys(PLANNERS, 0)
        for seed in range(scenes):
            random_scene(Layout.D4, rng, cfg, world=world)
            for planner in PLANNERS:
                t0 = time.perf_counter()
                result = plan_uav(world, planner, seed=seed)
                times[planner].append(time.perf_counter() - t0)
                found[planner] += result.success
        out[f"delta_{delta}"] = {
            p: {"median_ms": 1e3 * statistics.median(times[p]), "found": found[p] / scenes}
            for p in PLANNERS
        }
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=30, help="random scenes per delta")
    args = parser.parse_args([] if argv is None else argv)
    result = run(args.scenes)
    print(
        f"UAV planners on random D4 scenes (median ms over {args.scenes} scenes; lattice times include"
    )
    print("the MuJoCo edge table when not cached)")
    for key, rows in result.items():
        for planner, row in rows.items():
            print(
                f"  {key:<10} {planner:<12} {row['median_ms']:>8.2f} ms  found {row['found']:.0%}"
            )
    return result


if __name__ == "__main__":
    main()
