"""Quadrotor replay speed against real time and against the point-mass replay, one core.

For each of a handful of seeded D4 scenes (delta 0.5 and 0.1, the quadrotor's
radius) the lattice A* path is flown by the point mass and by the quadrotor,
``repeats`` times each, interleaved so both see the same machine load. Figures are
medians over all flights:

* loop real-time factor: simulated seconds per wall second of the ``mj_step``
  loop (``ReplayReport.wall_s``), the figure sim.flight.replay reports;
* end-to-end real-time factor: the same with everything ``replay`` does before the
  loop (the quadrotor's minimum-snap solve, time allocation and refinement);
* ratio: point-mass wall time over quadrotor wall time for the same path.

Target (the quadrotor's speed target): quadrotor replay >= 20x real time on one core. The process is
pinned to one CPU while it runs (``os.sched_setaffinity``) where the OS allows it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from sim.core.layouts import Layout, LayoutConfig, random_scene
from sim.core.world import World
from sim.flight.replay import replay
from sim.quadrotor.model import quadrotor_radius
from sim.uav.planning import plan_lattice


def _cases(seeds: range) -> list[tuple]:
    out = []
    for delta in (0.5, 0.1):
        cfg = LayoutConfig(delta=delta, robot_radius=quadrotor_radius())
        for seed in seeds:
            scene = random_scene(Layout.D4, np.random.default_rng(seed), cfg)
            world = World(scene)
            out.append((f"d{delta}-s{seed}", scene, world, plan_lattice(world, 6).path))
    return out


def run(seeds: range = range(4), repeats: int = 3) -> dict:
    pinned = None
    if hasattr(os, "sched_setaffinity"):
        before = os.sched_getaffinity(0)
        os.sched_setaffinity(0, {min(before)})
        pinned = before
    try:
        cases = _cases(seeds)
        replay(cases[0][1], cases[0][3], world=cases[0][2], vehicle="quadrotor")  # JIT warm-up
        loop = {"point": [], "quadrotor": []}
        total = {"point": [], "quadrotor": []}
        ratio, contacts = [], 0
        for _ in range(repeats):
            for _name, scene, world, path in cases:
                walls = {}
                for vehicle in ("point", "quadrotor"):
                    t0 = time.perf_counter()
                    report = replay(scene, path, world=world, vehicle=vehicle)
                    walls[vehicle] = time.perf_counter() - t0
                    loop[vehicle].append(report.realtime_factor)
                    total[vehicle].append(report.sim_time / walls[vehicle])
                    if vehicle == "quadrotor":
                        contacts += len(report.contacts) > 0
                ratio.append(walls["point"] / walls["quadrotor"])
    finally:
        if pinned is not None:
            os.sched_setaffinity(0, pinned)
    return {
        "load_average_1min": os.getloadavg()[0],
        "one_core": pinned is not None,
        "flights_per_vehicle": len(ratio),
        "quadrotor_loop_x_realtime": statistics.median(loop["quadrotor"]),
        "quadrotor_total_x_realtime": statistics.median(total["quadrotor"]),
        "point_loop_x_realtime": statistics.median(loop["point"]),
        "point_total_x_realtime": statistics.median(total["point"]),
        "point_over_quadrotor_wall": statistics.median(ratio),
        "quadrotor_flights_with_contact": contacts,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seeds", type=int, default=4, help="seeded scenes per delta (seeds 0..N-1)"
    )
    parser.add_argument("--repeats", type=int, default=3, help="flights of each path per vehicle")
    args = parser.parse_args([] if argv is None else argv)
    r = run(range(args.seeds), args.repeats)
    core = "one core" if r["one_core"] else "unpinned"
    print(
        f"Quadrotor replay ({r['flights_per_vehicle']} flights per vehicle, {core}, "
        f"load average {r['load_average_1min']:.2f}; medians)"
    )
    print(
        f"  quadrotor   loop {r['quadrotor_loop_x_realtime']:7.0f}x real time, "
        f"end to end {r['quadrotor_total_x_realtime']:7.0f}x (target >= 20x)"
    )
    print(
        f"  point mass  loop {r['point_loop_x_realtime']:7.0f}x real time, "
        f"end to end {r['point_total_x_realtime']:7.0f}x"
    )
    print(
        f"  point-mass wall / quadrotor wall, same path: {r['point_over_quadrotor_wall']:.2f} "
        f"({r['quadrotor_flights_with_contact']} quadrotor flights touched an obstacle)"
    )
    return r
