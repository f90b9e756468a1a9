"""Arm execution and film speed among boxes: replay real-time factor of a box-aware lattice
path, fps of arm frames at 640x480 (default quality, overlays and caption) against the
UAV's in the same run, and the box-aware joint lattice's build time.

Targets: arm replay >= 50x real time; arm frames at least as fast as the UAV's
(``arm / UAV >= 1``). The machine is shared and its GL is software (llvmpipe), so
the two are timed interleaved, frame for frame, in one process -- the ratio, not the
absolute fps, is the figure -- and the load average is printed beside them. Two
pairs: the films' own frames (:func:`sim.arm.video.arm_replay_frames` against
:func:`sim.render.video.replay_frames`, the trail growing) and single frames with the
whole flown trail drawn (the worst case, the figures of ``mjpath bench render``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable, Iterator

import mujoco
import numpy as np

from mjpath.benchmarks.render import d4_case
from sim.arm.lattice import ArmLattice
from sim.arm.replay import replay_arm
from sim.arm.scene import random_arm_scene
from sim.arm.video import ARM_STYLE, MAX_PATH_POINTS, arm_replay_frames, arm_three_quarter_camera
from sim.arm.world import ARM_JOINTS
from sim.flight.replay import replay
from sim.render.cameras import three_quarter_camera
from sim.render.frames import FrameRenderer
from sim.render.gl import gl_available
from sim.render.overlays import Overlay
from sim.render.video import RenderConfig, replay_frames


def _interleaved(arm: Callable[[int], object], uav: Callable[[int], object], n: int) -> dict:
    """Time ``arm(k)`` and ``uav(k)`` alternately for k = 0..n (k = 0 warms up) -> fps."""
    times: dict[str, list[float]] = {"arm": [], "uav": []}
    for k in range(n + 1):
        for name, draw in (("arm", arm), ("uav", uav)) if k % 2 else (("uav", uav), ("arm", arm)):
            t0 = time.perf_counter()
            draw(k)
            if k:
                times[name].append(time.perf_counter() - t0)
    out = {f"{name}_fps_median": 1.0 / statistics.median(t) for name, t in times.items()}
    out.update({f"{name}_fps_mean": len(t) / sum(t) for name, t in times.items()})
    out["ratio"] = out["arm_fps_median"] / out["uav_fps_median"]
    out["frames"] = n
    return out


def _film_step(frames: Iterator[np.ndarray]) -> Callable[[int], object]:
    return lambda _k: next(frames)


def run(frames: int = 120) -> dict:
    scene = random_arm_scene(np.random.default_rng(0), 3)
    arm = scene.world()
    t0 = time.perf_counter()
    lattice = ArmLattice(arm, scene.delta, origin=np.asarray(scene.start_q))
    out: dict = {"load_average_1min": os.getloadavg()[0],
                 "lattice_build_s": time.perf_counter() - t0, "lattice_points": lattice.free.size}  # fmt: skip
    path = lattice.path_to_goal(np.asarray(scene.start_q), np.asarray(scene.target), scene.sigma)
    reports = [replay_arm(scene, path, arm=arm) for _ in range(3)]
    report = min(reports, key=lambda r: r.wall_s)
    out.update(replay_sim_s=report.sim_time, replay_wall_s=report.wall_s,
               replay_realtime_factor=report.realtime_factor, replay_contacts=len(report.contacts),
               path_waypoints=len(path))  # fmt: skip
    ok, why = gl_available()
    out["gl"] = why
    if not ok:
        return out
    uav_scene, world, uav_path = d4_case()
    uav_report = replay(uav_scene, uav_path, world=world)
    world.reset_physics()
    cfg = RenderConfig()  # the default: 640x480, fast quality, caption on
    with (
        FrameRenderer(arm.model, cfg.width, cfg.height, cfg.quality, far=20.0) as arm_rd,
        FrameRenderer(world.model, cfg.width, cfg.height, cfg.quality) as uav_rd,
    ):
        # the films' own frames, the trail growing frame by frame
        arm_film = arm_replay_frames(arm, scene, report, cfg, label="bench", renderer=arm_rd)
        uav_film = replay_frames(world.model, uav_scene, uav_report, cfg, label="bench",
                                 renderer=uav_rd)  # fmt: skip
        n_film = min(frames, int(report.t[-1] * cfg.fps))
        out["film"] = _interleaved(_film_step(iter(arm_film)), _film_step(iter(uav_film)), n_film)
        arm_film.close()  # type: ignore[attr-defined]
        uav_film.close()  # type: ignore[attr-defined]
        # single frames with the whole flown trail: what `mjpath bench render` times
        data = mujoco.MjData(arm.model)
        qadr = [arm.model.joint(n).qposadr[0] for n in ARM_JOINTS]
        step = max(1, len(report.planned_ee) // MAX_PATH_POINTS)
        arm_ov = Overlay(report.planned_ee[::step], report.ee[::10], report.ee[0], scene.target,
                         None, ARM_STYLE)  # fmt: skip
        arm_cam = arm_three_quarter_camera()
        trail = uav_report.qpos[:: max(1, len(uav_report.qpos) // 200)]
        uav_ov = Overlay(uav_report.planned, trail, uav_scene.start, uav_scene.goal,
                         uav_scene.workspace)  # fmt: skip
        uav_cam = three_quarter_camera(uav_scene.workspace)

        def arm_frame(k: int) -> None:
            data.qpos[qadr] = report.qpos[k * len(report.qpos) // (frames + 1)]
            mujoco.mj_kinematics(arm.model, data)
            mujoco.mj_camlight(arm.model, data)  # the light follows its body, as in the film
            arm_rd.frame(data, arm_cam, arm_ov, f"bench | t = {k / 30:5.2f} s")

        def uav_frame(k: int) -> None:
            uav_rd.frame(world.data, uav_cam, uav_ov, f"bench | t = {k / 30:5.2f} s")

        out["full"] = _interleaved(arm_frame, uav_frame, frames)
    out["load_average_1min_after"] = os.getloadavg()[0]
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=120,
                        help="frames timed per vehicle in each pair (default 120; 2 for a smoke run)")  # fmt: skip
    args = parser.parse_args([] if argv is None else argv)
    r = run(args.frames)
    print(f"Arm execution and film (load average {r['load_average_1min']:.2f}, GL: {r['gl'][:60]})")
    print(
        f"  lattice build     {r['lattice_build_s']:8.2f} s for {r['lattice_points']} points (3 boxes)"
    )
    print(
        f"  arm replay        {r['replay_realtime_factor']:8.0f}x real time "
        f"({r['replay_sim_s']:.2f} s executed in {r['replay_wall_s'] * 1e3:.0f} ms, "
        f"{r['path_waypoints']} joint waypoints, {r['replay_contacts']} contacts; target >= 50x)"
    )
    if "film" not in r:
        print("  rendering skipped: no GL context")
        return r
    for key, what in (("film", "film frames"), ("full", "whole trail")):
        f = r[key]
        print(
            f"  {what:<17} arm {f['arm_fps_median']:4.0f} fps, UAV {f['uav_fps_median']:4.0f} fps "
            f"median, arm/UAV {f['ratio']:.2f} ({f['frames']} frames each, interleaved, "
            f"640x480 default quality; target >= 1)"
        )
    print(f"  load average after {r['load_average_1min_after']:.2f}")
    return r


if __name__ == "__main__":
    main()
