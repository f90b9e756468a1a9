"""Replay and rendering speed, in one run: replay real-time factor, frames per
second at 640x480 (fast and high quality, overlays and caption included),
H.264 encoding speed against real time.

Targets (the rendering targets): default-quality rendering >= 100 fps at 640x480; encoding
faster than real time; replay >= 50x real time. The machine is shared and its GL
is software (llvmpipe): the load average is printed beside the numbers.
"""

from __future__ import annotations

import argparse
import itertools
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from sim.core.layouts import Layout, LayoutConfig, random_scene
from sim.core.world import World
from sim.flight.replay import replay
from sim.render.cameras import three_quarter_camera
from sim.render.frames import FrameRenderer, Quality
from sim.render.gl import gl_available
from sim.render.overlays import Overlay
from sim.render.video import RenderConfig, VideoWriter, replay_frames
from sim.uav.planning import plan_lattice


def d4_case():
    """A seeded D4 scene and its lattice-optimal path (the thesis' six moves)."""
    scene = random_scene(Layout.D4, np.random.default_rng(0), LayoutConfig(delta=0.1))
    world = World(scene)
    return scene, world, plan_lattice(world, 6).path


def run(frames: int = 120, video_frames: int | None = None) -> dict:
    """``frames`` timed single frames (a quarter of them at high quality); the video is the
    whole replay, or its first ``video_frames``."""
    scene, world, path = d4_case()
    out: dict = {"load_average_1min": os.getloadavg()[0], "path_waypoints": len(path)}
    reports = [replay(scene, path, world=world) for _ in range(3)]
    report = min(reports, key=lambda r: r.wall_s)
    out["replay_sim_s"] = report.sim_time
    out["replay_wall_s"] = report.wall_s
    out["replay_realtime_factor"] = report.realtime_factor
    out["replay_contacts"] = len(report.contacts)
    ok, why = gl_available()
    out["gl"] = why
    if not ok:
        return out
    cam = three_quarter_camera(scene.workspace)
    trail = report.qpos[:: max(1, len(report.qpos) // 200)]
    overlay = Overlay(report.planned, trail, scene.start, scene.goal, scene.workspace)
    world.reset_physics()
    for quality in (Quality.FAST, Quality.HIGH):
        with FrameRenderer(world.model, 640, 480, quality) as rd:
            rd.frame(world.data, cam, overlay, "warm-up")
            times = []
            for k in range(frames if quality is Quality.FAST else max(1, frames // 4)):
                t0 = time.perf_counter()
                rd.frame(world.data, cam, overlay, f"bench | t = {k / 30:5.2f} s")
                times.append(time.perf_counter() - t0)
        out[f"render_{quality.value}_fps_median"] = 1.0 / statistics.median(times)
        out[f"render_{quality.value}_fps_mean"] = len(times) / sum(times)
    # a whole replay video: frames (render) and H.264 (encode) timed apart
    cfg = RenderConfig()
    with tempfile.TemporaryDirectory() as tmp:
        writer = VideoWriter(Path(tmp) / "bench.mp4", cfg.fps)
        t0 = time.perf_counter()
        film = replay_frames(world.model, scene, report, cfg, label="bench")
        for frame in itertools.islice(film, video_frames):
            writer.append(frame)
        writer.close()
        total = time.perf_counter() - t0
    video_s = writer.frames / cfg.fps
    out["video_frames"] = writer.frames
    out["video_seconds"] = video_s
    out["video_render_fps"] = writer.frames / (total - writer.encode_s)
    out["video_encode_s"] = writer.encode_s
    out["encode_x_realtime"] = video_s / writer.encode_s
    out["video_total_x_realtime"] = video_s / total
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=120,
                        help="single frames timed at fast quality (a quarter of them at high)")  # fmt: skip
    parser.add_argument("--video-frames", type=int, default=None,
                        help="render and encode only the video's first N frames (default: all)")  # fmt: skip
    args = parser.parse_args([] if argv is None else argv)
    r = run(args.frames, args.video_frames)
    print(
        f"Replay and render (one run; load average {r['load_average_1min']:.2f}, GL: {r['gl'][:60]})"
    )
    print(
        f"  replay            {r['replay_realtime_factor']:8.0f}x real time "
        f"({r['replay_sim_s']:.1f} s flown in {r['replay_wall_s'] * 1e3:.0f} ms, "
        f"{r['path_waypoints']} waypoints; target >= 50x)"
    )
    if "render_fast_fps_median" not in r:
        print("  rendering skipped: no GL context")
        return r
    print(
        f"  render fast       {r['render_fast_fps_median']:8.0f} fps median "
        f"({r['render_fast_fps_mean']:.0f} mean) at 640x480 with overlays + caption; target >= 100"
    )
    print(f"  render high       {r['render_high_fps_median']:8.0f} fps median")
    print(
        f"  video             {r['video_frames']} frames ({r['video_seconds']:.1f} s): render "
        f"{r['video_render_fps']:.0f} fps, encode {r['encode_x_realtime']:.1f}x real time, "
        f"whole video {r['video_total_x_realtime']:.1f}x real time"
    )
    return r


if __name__ == "__main__":
    main()
