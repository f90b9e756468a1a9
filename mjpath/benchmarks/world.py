"""World query speed beside the raw MuJoCo loop it wraps, in one run.

Raw loop: the compiled single-probe model, ``qpos[:3] = p; mj_kinematics;
mj_collision`` in a Python loop -- the most a Python caller can get out of MuJoCo
per point. ``World.collides`` should keep >= 25 % of it; a full 31^3 occupancy
lattice should take <= 100 ms; ``set_obstacles`` <= 1 ms.
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
import numpy as np

from sim.core.layouts import Layout, LayoutConfig, random_scene
from sim.core.world import World


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def run(n_points: int = 100_000, repeats: int = 5) -> dict:
    rng = np.random.default_rng(0)
    cfg = LayoutConfig(delta=0.1)
    scene = random_scene(Layout.D4, rng, cfg)
    world = World(scene)
    points = [tuple(p) for p in rng.uniform(0, 3, size=(n_points, 3))]

    probe = world.probe  # the very model World.collides uses
    model, data = probe.model, probe.data
    qpos = data.qpos

    def raw() -> None:
        for p in points:
            qpos[:3] = p
            mujoco.mj_kinematics(model, data)
            mujoco.mj_collision(model, data)

    collides = world.collides

    def ours() -> None:
        for p in points:
            collides(p)

    raw_s, ours_s = [], []
    for _ in range(repeats):  # interleaved, so both see the same machine load
        raw_s.append(_median_time(raw, 1))
        ours_s.append(_median_time(ours, 1))
    raw_rate = n_points / statistics.median(raw_s)
    ours_rate = n_points / statistics.median(ours_s)

    a = np.array(points[:20_000])
    b = a + rng.normal(scale=0.1, size=a.shape)
    seg_s = _median_time(lambda: [world.segment_free(x, y) for x, y in zip(a, b, strict=True)], 3)
    batch_seg_s = _median_time(lambda: world.segments_free(a, b), 3)

    occupancy = {}
    for layout in (Layout.D3, Layout.D4, Layout.CLUTTER):
        layout_scenes = [random_scene(layout, rng, cfg) for _ in range(repeats)]
        layout_world = World(layout_scenes[0], capacity=(16, 16))
        times = []
        for layout_scene in layout_scenes:  # a new layout each time: nothing cached
            layout_world.set_obstacles(layout_scene)
            t0 = time.perf_counter()
            layout_world.occupancy()
            times.append(time.perf_counter() - t0)
        occupancy[layout.value] = 1e3 * statistics.median(times)

    scenes = [random_scene(Layout.D4, rng, cfg) for _ in range(20)]
    set_s = _median_time(lambda: [world.set_obstacles(s) for s in scenes], repeats) / len(scenes)
    return {
        "raw_mujoco_points_per_s": raw_rate,
        "world_collides_points_per_s": ours_rate,
        "collides_over_raw": ours_rate / raw_rate,
        "segment_free_per_s": len(a) / seg_s,
        "segments_free_batched_per_s": len(a) / batch_seg_s,
        "occupancy_31cubed_ms": occupancy,
        "set_obstacles_ms": 1e3 * set_s,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=100_000,
                        help="random points per collision round (the first 20000 also give the segments)")  # fmt: skip
    parser.add_argument("--repeats", type=int, default=5, help="rounds and layouts per median")
    args = parser.parse_args([] if argv is None else argv)
    result = run(args.points, args.repeats)
    print("World queries (one run, medians; MuJoCo", mujoco.__version__ + ")")
    print(f"  raw MuJoCo loop         {result['raw_mujoco_points_per_s']:>12,.0f} points/s")
    print(
        f"  World.collides          {result['world_collides_points_per_s']:>12,.0f} points/s"
        f"  ({100 * result['collides_over_raw']:.0f} % of raw; target >= 25 %)"
    )
    print(f"  World.segment_free      {result['segment_free_per_s']:>12,.0f} segments/s")
    print(
        f"  World.segments_free     {result['segments_free_batched_per_s']:>12,.0f} segments/s (batched)"
    )
    for layout, ms in result["occupancy_31cubed_ms"].items():
        print(f"  occupancy 31^3 {layout:<8} {ms:>10.2f} ms (target <= 100 ms)")
    print(f"  set_obstacles           {result['set_obstacles_ms']:>10.3f} ms (target <= 1 ms)")
    return result


if __name__ == "__main__":
    main()
