"""Arm execution and film speed (issue 14): replay real-time factor of a box-aware lattice
path and of a too-fast one, fps of arm frames at 640x480 (fast quality, overlays and
caption), and the box-aware joint lattice's build time.

Targets: arm replay >= 50x real time; arm rendering at the UAV's floor (>= 100 fps
default quality at 640x480 on an idle machine). The machine is shared and its GL is
software (llvmpipe): the load average is printed beside the numbers, and
``mjpath bench render`` run just before or after gives the UAV's figure at that load.
"""

from __future__ import annotations

import os
import statistics
import time

import mujoco
import numpy as np

from sim.arm import ARM_JOINTS
from sim.arm_lattice import ArmLattice
from sim.arm_replay import replay_arm
from sim.arm_scene import random_arm_scene
from sim.arm_video import ARM_STYLE, MAX_PATH_POINTS, arm_three_quarter_camera
from sim.gl import gl_available
from sim.overlays import Overlay
from sim.render import FrameRenderer, Quality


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
    data = mujoco.MjData(arm.model)
    qadr = [arm.model.joint(n).qposadr[0] for n in ARM_JOINTS]
    step = max(1, len(report.planned_ee) // MAX_PATH_POINTS)
    overlay = Overlay(report.planned_ee[::step], report.ee[::10], report.ee[0], scene.target,
                      None, ARM_STYLE)  # fmt: skip
    cam = arm_three_quarter_camera()
    with FrameRenderer(arm.model, 640, 480, Quality.FAST, far=20.0) as rd:
        times = []
        for k in range(frames + 1):
            data.qpos[qadr] = report.qpos[k * len(report.qpos) // (frames + 1)]
            mujoco.mj_kinematics(arm.model, data)
            t0 = time.perf_counter()
            rd.frame(data, cam, overlay, f"bench | t = {k / 30:5.2f} s")
            if k:  # the first frame warms the context up
                times.append(time.perf_counter() - t0)
    out["render_fast_fps_median"] = 1.0 / statistics.median(times)
    out["render_fast_fps_mean"] = len(times) / sum(times)
    return out


def main() -> dict:
    r = run()
    print(f"Arm execution and film (load average {r['load_average_1min']:.2f}, GL: {r['gl'][:60]})")
    print(
        f"  lattice build     {r['lattice_build_s']:8.2f} s for {r['lattice_points']} points (3 boxes)"
    )
    print(
        f"  arm replay        {r['replay_realtime_factor']:8.0f}x real time "
        f"({r['replay_sim_s']:.2f} s executed in {r['replay_wall_s'] * 1e3:.0f} ms, "
        f"{r['path_waypoints']} joint waypoints, {r['replay_contacts']} contacts; target >= 50x)"
    )
    if "render_fast_fps_median" in r:
        print(
            f"  arm render fast   {r['render_fast_fps_median']:8.0f} fps median "
            f"({r['render_fast_fps_mean']:.0f} mean) at 640x480 with overlays + caption; target >= 100"
        )
    return r


if __name__ == "__main__":
    main()
