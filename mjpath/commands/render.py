"""Render a flown path to an mp4/gif video (headless), or several side by side.

    mjpath render --scene s.json --path p.json --out v.mp4
        [--fps 30 --width 640 --height 480 --camera three_quarter|chase
         --quality fast|high --speed 1.0 --label NAME]
    mjpath render --scene s.json --compare astar,rrt_connect --out cmp.mp4
    mjpath render --checkpoint C [--env ID] [--episodes N] [--seed S] --out v.mp4
    mjpath render ... [--vehicle point|quadrotor|both]

``--vehicle quadrotor`` flies the rotor-level quadrotor (models/quadrotor) instead of
the point mass, with a closer chase camera; ``both`` puts the point mass and the
quadrotor side by side (with ``--path`` or ``--compare``).

The path is flown in MuJoCo dynamics first (sim.flight.replay) and the video shows the
planned path, the flown trail, start/goal and a caption. ``--compare`` plans the
scene with each named planner (any of mjpath plan's: astar = the thesis'
lattice moves, astar26, the OMPL planners; seed 0), flies each and puts the videos
side by side. Exit status 0 on success; 1 with one line on stderr for a bad
input, a failed plan or no GL (no video written); 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import numpy as np

from mjpath.parser import ArgumentParser, env_id_arg
from sim.arm.scene import ArmScene, load_any_scene
from sim.core.mjutil import MujocoWarning
from sim.core.pathfile import load_path_file
from sim.core.scene import Scene, SceneError
from sim.core.world import World, check_scene
from sim.flight.loop import ReplayError
from sim.flight.replay import ReplayConfig, replay
from sim.io.limits import MAX_EPISODES, MAX_VIDEO_FPS, MAX_VIDEO_SIDE, bounded_int
from sim.render.cameras import CameraMode
from sim.render.frames import Quality
from sim.render.gl import RenderError
from sim.render.video import RenderConfig


def plan_for_compare(name: str, scene: Scene, world: World, seed: int = 0) -> np.ndarray:
    """Waypoints (m) from planner ``name`` on ``scene``; raises ReplayError on failure."""
    from sim.uav.planning import PlanningError, plan_uav

    try:
        result = plan_uav(world, name, seed=seed)
    except PlanningError as exc:
        raise ReplayError(f"--compare: {exc}") from None
    if not result.success:
        raise ReplayError(f"--compare: {name} found no path on this scene")
    return result.path


def record_env_frames(policy: Any, env_id: str, env_kwargs: dict, args: argparse.Namespace) -> str:
    """Greedy episodes of ``policy`` filmed through the env's own ``render()`` (rgb_array).

    For envs without a UAV scene: the Cubli rolling, the arm reaching, the cart-pole.
    Frames come at the env's own render size and camera (``--width``/``--height``
    apply to UAV flights). One caption per frame names the episode, step and return.
    Returns a summary line.
    """
    from learning.env_ids import make_env
    from learning.evaluation.harness import trial_seeds
    from sim.render.captions import draw_caption
    from sim.render.video import VideoWriter

    env = make_env(env_id, {**env_kwargs, "render_mode": "rgb_array"})
    writer = VideoWriter(args.out, args.fps)
    try:
        for k, seed in enumerate(trial_seeds(args.seed, 0, args.episodes)):
            obs, info = env.reset(seed=int(seed))
            policy.reset(0, env, obs, info)
            done, step, ret = False, 0, 0.0
            while not done:
                frame = np.ascontiguousarray(env.render())
                draw_caption(frame, f"{policy.name} ep {k}  step {step}  return {ret:.1f}")
                writer.append(frame)
                action = int(policy.act(np.asarray(obs, np.float32)[None], np.array([0]))[0])
                obs, reward, terminated, truncated, info = env.step(action)
                ret += float(reward)
                done, step = terminated or truncated, step + 1
            verdict = "success" if info.get("is_success") else "no success"
            print(f"episode {k}: {step} steps, return {ret:.1f}, {verdict}", file=sys.stderr)
    finally:
        env.close()
    out = writer.close()
    return f"{out}: {writer.frames} frames @ {args.fps} fps"


def record_policy(args: argparse.Namespace) -> int:
    """``--checkpoint``: fly ``--episodes`` greedy episodes of a trained policy into one video."""
    import gymnasium as gym

    from learning.env_ids import make_env
    from learning.evaluation.harness import run_trials, trial_seeds
    from learning.evaluation.policies import check_fits, load_policy
    from learning.experiments.checkpoint_file import CheckpointError
    from sim.render.video import render_episodes_video

    try:
        policy, payload = load_policy(args.checkpoint)  # any learner, memory policies included
        env_id = args.env or payload["env_id"]
        env_kwargs = dict(payload["env_kwargs"]) if env_id == payload["env_id"] else {}
        env = make_env(env_id, env_kwargs)
        check_fits(payload, env, env_id)
        arm = env_id.startswith("mjpath/ArmReach")  # the arm's own film (arm_commands)
        if not arm and not hasattr(getattr(env.unwrapped, "task", None), "scene"):
            env.close()  # not a UAV scene to fly: film the env's own frames (Cubli, cart-pole)
            info = record_env_frames(policy, env_id, env_kwargs, args)
            print(f"wrote {info}")
            return 0
        seeds = trial_seeds(args.seed, 0, args.episodes)
        trials = run_trials(env_id, policy, seeds, env_kwargs=env_kwargs, record_waypoints=True)
        if arm:
            from mjpath import arm_commands

            env.close()
            cfg = RenderConfig(width=args.width, height=args.height, fps=args.fps, speed=args.speed,
                               camera=CameraMode(args.camera), quality=Quality(args.quality))  # fmt: skip
            info = arm_commands.record_policy(args, policy, trials, env_id, env_kwargs, cfg)
            print(f"wrote {info.path}: {len(trials)} episodes "
                  f"({sum(t.found for t in trials)} reached the target), {info.frames} frames")  # fmt: skip
            return 0
        episodes, world = [], None
        for k, trial in enumerate(trials):
            env.reset(seed=int(trial.seed))
            scene = env.unwrapped.task.scene
            world = world or World(scene)
            world.set_obstacles(scene)
            path = np.asarray(trial.waypoints, dtype=float)
            if len(path) < 2:
                path = np.vstack([path, path])  # never moved: hover at the start
            report = replay(scene, path, ReplayConfig(), world=world, vehicle=args.vehicle)
            verdict = "reached goal" if trial.found else "no goal"
            episodes.append((f"{policy.name} ep {k} ({verdict})", scene, report))
        env.close()
        cfg = RenderConfig(width=args.width, height=args.height, fps=args.fps, speed=args.speed,
                           camera=CameraMode(args.camera), quality=Quality(args.quality))  # fmt: skip
        info = render_episodes_video(episodes, args.out, cfg, world=world)
    except (CheckpointError, ReplayError, RenderError, MujocoWarning, ValueError, OSError,
            gym.error.Error) as exc:  # fmt: skip
        print(f"mjpath render: error: {exc}", file=sys.stderr)
        return 1
    found = sum(t.found for t in trials)
    print(
        f"wrote {info.path}: {len(trials)} episodes ({found} reached the goal), {info.frames} frames"
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", help="scene JSON")
    parser.add_argument("--path", help="path JSON (mjpath plan)")
    parser.add_argument("--compare", help="comma-separated planners, e.g. astar,rrt_connect")
    parser.add_argument("--checkpoint", help="record a trained policy (checkpoint.safetensors)")
    parser.add_argument(
        "--env", type=env_id_arg, help="env id for --checkpoint (default: the checkpoint's)"
    )
    parser.add_argument(
        "--episodes", type=bounded_int(MAX_EPISODES), default=1, help="episodes for --checkpoint"
    )
    parser.add_argument("--seed", type=int, default=0, help="episode seeds for --checkpoint")
    parser.add_argument("--out", required=True, help=".mp4 or .gif")
    parser.add_argument("--fps", type=bounded_int(MAX_VIDEO_FPS), default=30)
    parser.add_argument("--width", type=bounded_int(MAX_VIDEO_SIDE), default=640)
    parser.add_argument("--height", type=bounded_int(MAX_VIDEO_SIDE), default=480)
    parser.add_argument("--camera", choices=[c.value for c in CameraMode], default=None,
                        help="default: three_quarter; chase for the quadrotor")  # fmt: skip
    parser.add_argument("--quality", choices=[q.value for q in Quality], default="fast")
    parser.add_argument("--speed", type=float, default=1.0, help="sim seconds per video second")
    parser.add_argument("--label", help="caption label (default: the path's planner)")
    parser.add_argument("--vehicle", choices=["point", "quadrotor", "both"], default="point",
                        help="what flies the path (both: side by side)")  # fmt: skip
    args = parser.parse_args(argv)
    if args.camera is None:
        args.camera = "three_quarter" if args.vehicle == "point" else "chase"
    if args.checkpoint:
        if args.vehicle == "both":
            parser.error("--vehicle both needs --path or --compare")
        return record_policy(args)
    if not args.scene or bool(args.path) == bool(args.compare):
        parser.error("give --scene and exactly one of --path or --compare")
    from sim.render.video import render_compare_video, render_path_video

    t0 = time.perf_counter()
    try:
        cfg = RenderConfig(
            width=args.width,
            height=args.height,
            fps=args.fps,
            speed=args.speed,
            camera=CameraMode(args.camera),
            quality=Quality(args.quality),
        )
        scene = load_any_scene(args.scene)
        vehicles = ["point", "quadrotor"] if args.vehicle == "both" else [args.vehicle]
        if isinstance(scene, ArmScene):  # the arm's film
            from mjpath import arm_commands

            info = arm_commands.render(scene, args, cfg)
        elif args.path and len(vehicles) == 1:
            world = check_scene(scene)
            plan = load_path_file(args.path, scene)
            info = render_path_video(
                scene,
                plan.waypoints,
                args.out,
                cfg,
                label=args.label or plan.planner,
                world=world,
                vehicle=args.vehicle,
            )
        else:
            world = check_scene(scene)
            if args.path:
                plan = load_path_file(args.path, scene)
                paths = [(args.label or plan.planner or "path", plan.waypoints)]
            else:
                names = [n.strip() for n in args.compare.split(",") if n.strip()]
                paths = [(name, plan_for_compare(name, scene, world)) for name in names]
            runs = []
            for name, path in paths:
                for vehicle in vehicles:
                    label = f"{name} ({vehicle})" if len(vehicles) > 1 else name
                    flown = replay(scene, path, ReplayConfig(), world=world, vehicle=vehicle)
                    runs.append((label, flown))
            info = render_compare_video(scene, runs, args.out, cfg, world=world)
    except (SceneError, ReplayError, RenderError, MujocoWarning, ValueError, OSError,
            RuntimeError) as exc:  # fmt: skip
        print(f"mjpath render: error: {exc}", file=sys.stderr)
        return 1
    print(
        f"wrote {info.path}: {info.frames} frames {info.width}x{info.height} @ {info.fps} fps "
        f"({info.seconds:.1f} s video; render {info.render_s:.2f} s, encode {info.encode_s:.2f} s, "
        f"total {time.perf_counter() - t0:.2f} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
