"""The arm's side of ``mjpath scene | plan | replay`` (arm-boxes scenes), kept out of the UAV verbs.

Each verb module reads its arguments, sees an arm scene (``"robot": "arm3"``) and calls
one function here. Errors a user can cause raise :class:`ArmInputError` (or the
library's own SceneError/PathFileError/ReplayError/PlanningError), which the verb
prints as one line, exit 1, with no output file written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from sim.arm.planning import plan_arm_scene
from sim.arm.replay import ArmReplayConfig, ee_polyline, replay_arm
from sim.arm.scene import (
    ArmScene,
    check_arm_scene,
    describe_arm,
    random_arm_scene,
    save_arm_scene,
)
from sim.core.pathfile import load_path_file, path_file
from sim.core.scene import SceneError
from sim.io.atomic import write_json_atomic
from sim.uav.planning import PlanningError


def scene_random(args: argparse.Namespace) -> str:
    """``mjpath scene random --layout arm-boxes``: write the scene, return the summary line."""
    scene = random_arm_scene(
        np.random.default_rng(args.seed), args.boxes, delta=args.arm_delta, sigma=args.sigma
    )
    save_arm_scene(scene, args.out)
    return f"wrote {args.out}: arm-boxes, {len(scene.boxes)} boxes, seed {args.seed}"


def scene_check(scene: ArmScene, command: str, name: str) -> str:
    """``validate`` / ``info`` of an arm scene."""
    arm = check_arm_scene(scene)
    if command == "validate":
        from sim.arm.lattice import ArmLattice

        lattice = ArmLattice(arm, scene.delta, origin=np.asarray(scene.start_q))
        start, target = np.asarray(scene.start_q), np.asarray(scene.target)
        if lattice.steps_to_goal(start, target, scene.sigma) < 0:
            raise SceneError("target: not reachable from start_q by legal joint-lattice moves")
        return f"{name}: valid"
    return "\n".join(describe_arm(scene, arm))


def plan(scene: ArmScene, args: argparse.Namespace, extra: dict) -> tuple[dict, str]:
    """``mjpath plan`` on an arm scene: (path-file payload, summary line)."""
    arm = check_arm_scene(scene)
    result = plan_arm_scene(scene, arm, args.planner, seed=args.seed, smoothed=args.smooth, **extra)
    if not result.success:
        raise PlanningError(f"{args.planner} found no path from start_q to the target")
    ee = ee_polyline(arm, result.path)
    line = (
        f"{result.planner}: {len(result.path)} joint waypoints, {result.cost:.3f} rad, "
        f"end-effector path {float(np.linalg.norm(np.diff(ee, axis=0), axis=1).sum()):.3f} m, "
        f"{1e3 * result.time_s:.1f} ms -> {args.out}"
    )
    return path_file(scene, result, ee_path=ee), line


def replay(scene: ArmScene, args: argparse.Namespace) -> int:
    """``mjpath replay`` on an arm scene; returns the exit status (0 clean, 3 not)."""
    arm = check_arm_scene(scene)
    record = load_path_file(args.path, scene)
    cfg = ArmReplayConfig(
        max_joint_speed=args.max_joint_speed, max_joint_accel=args.max_joint_accel
    )
    report = replay_arm(scene, record.waypoints, cfg, arm=arm)
    payload = report.to_dict() if args.trajectory else {**report.summary()}
    payload["contacts"] = [c.to_dict() for c in report.contacts]
    payload.update(
        planner=record.planner, scene=str(args.scene), path=str(args.path), settings=record.settings
    )
    if args.json:
        write_json_atomic(args.json, payload)
    s = report.summary()
    ttg = "never" if s["time_to_goal"] is None else f"{s['time_to_goal']:.2f} s"
    print(
        f"{record.planner or 'path'}: reached_goal={s['reached_goal']} time_to_goal={ttg} "
        f"contacts={s['n_contacts']} tracking_rms={s['tracking_rms'] * 1e3:.1f} mrad "
        f"tracking_max={s['tracking_max'] * 1e3:.1f} mrad ee_dev_max={s['max_deviation'] * 1e3:.1f} mm "
        f"min_clearance={s['min_clearance']:.3f} m force_limited={100 * s['force_limited_fraction']:.1f} % "
        f"({s['realtime_factor']:.0f}x real time)"
    )
    return 0 if report.reached_goal and not report.collided else 3


# -- render -------------------------------------------------------------------------
def _compare_run(name: str, scene: ArmScene, arm, cfg_replay: ArmReplayConfig):
    """(label, joint path) of one ``--compare`` entry: a planner, or ``dqn:CKPT``."""
    if name.startswith("dqn:"):
        return f"dqn {Path(name[4:]).parent.name or name[4:]}", policy_path(name[4:], scene)
    result = plan_arm_scene(scene, arm, name)
    if not result.success:
        raise PlanningError(f"--compare: {name} found no path on this scene")
    return name, result.path


def policy_path(checkpoint: str, scene: ArmScene) -> np.ndarray:
    """The greedy joint path (rad) of an arm policy checkpoint on ``scene`` (kinematic steps)."""
    from learning.evaluation.arm_baselines import ArmSceneAgent

    agent = ArmSceneAgent(checkpoint)
    try:
        return agent.path(scene)
    finally:
        agent.close()


def render(scene: ArmScene, args: argparse.Namespace, cfg) -> object:
    """``mjpath render`` on an arm scene (``--path`` or ``--compare``): the VideoInfo."""
    from sim.arm.video import render_arm_video

    arm = check_arm_scene(scene)
    replay_cfg = ArmReplayConfig()
    if args.path:
        record = load_path_file(args.path, scene)
        report = replay_arm(scene, record.waypoints, replay_cfg, arm=arm)
        runs = [(args.label or record.planner, scene, report)]
        return render_arm_video(arm, runs, args.out, cfg)
    runs = []
    for name in [n.strip() for n in args.compare.split(",") if n.strip()]:
        label, path = _compare_run(name, scene, arm, replay_cfg)
        runs.append((label, scene, replay_arm(scene, path, replay_cfg, arm=arm)))
    return render_arm_video(arm, runs, args.out, cfg, side_by_side=True)


def record_policy(args: argparse.Namespace, policy, trials, env_id: str, env_kwargs: dict, cfg):
    """``mjpath render --checkpoint`` for an arm policy: each greedy episode's joint path
    executed by the servos among its boxes, one episode after another."""
    from learning.env_ids import make_env
    from sim.arm.video import render_arm_video

    env = make_env(env_id, env_kwargs)
    task = env.unwrapped.task
    runs = []
    for k, trial in enumerate(trials):
        env.reset(seed=int(trial.seed))
        scene = ArmScene(task.arm.boxes, tuple(float(v) for v in task.goal),
                         tuple(float(v) for v in task.home), sigma=task.config.sigma,
                         delta=task.config.delta)  # fmt: skip
        path = np.asarray(trial.waypoints, dtype=float)
        if len(path) < 2:
            path = np.vstack([task.home, task.home])
        report = replay_arm(scene, path, arm=task.arm)
        verdict = "reached target" if trial.found else "no target"
        runs.append((f"{policy.name} ep {k} ({verdict})", scene, report))
    info = render_arm_video(task.arm, runs, args.out, cfg)
    env.close()
    return info


# -- the demo's arm part (scripts/demo.py) --------------------------------------------
def demo(out: Path, seed: int) -> int:
    """One random arm-boxes scene planned by the lattice and RRT-Connect, executed in
    dynamics, filmed side by side, its table printed; returns the exit status."""
    import imageio.v3 as iio

    from sim.arm.video import arm_replay_frames, render_arm_video
    from sim.render.gl import RenderError
    from sim.render.video import RenderConfig

    scene = random_arm_scene(np.random.default_rng(seed))
    save_arm_scene(scene, out / "arm_scene.json")
    arm = check_arm_scene(scene)
    print("\n".join(f"   {line}" for line in describe_arm(scene, arm)))
    rows, runs = [], []
    for planner in ("lattice", "rrt_connect"):
        result = plan_arm_scene(scene, arm, planner, seed=seed)
        if not result.success:
            print(f"   {planner}: no path on this scene")
            continue
        report = replay_arm(scene, result.path, arm=arm)
        write_json_atomic(out / f"arm_replay_{planner}.json", report.summary())
        runs.append((planner, scene, report))
        s = report.summary()
        rows.append(
            f"| {planner:<11} | {len(result.path):>4} | {1e3 * result.time_s:>8.0f} | "
            f"{'yes' if s['reached_goal'] else 'no':>7} | {s['n_contacts']:>8} | "
            f"{s['time_to_goal'] or float('nan'):>6.2f} | {1e3 * s['tracking_max']:>8.1f} | "
            f"{1e3 * s['max_deviation']:>8.1f} | {s['min_clearance']:>9.3f} | "
            f"{s['realtime_factor']:>6.0f} |"
        )
    header = (
        "| planner     | wpts | plan ms | reached | contacts | t_goal | track mrad | "
        "ee dev mm | clear m | x real |\n|---|---|---|---|---|---|---|---|---|---|"
    )
    table = "\n".join([header, *rows])
    (out / "arm_table.md").write_text(table + "\n")
    print(table)
    print(
        "   a learned arm among boxes (~20 min on one core, beyond this demo's budget): "
        "mjpath train --preset best-c-boxes --seed 1, then mjpath render --checkpoint "
        "runs/<that run>/checkpoint.safetensors --episodes 3 --out arm_dqn.mp4"
    )
    if not runs:
        return 1
    cfg = RenderConfig(width=480, height=360)
    try:
        info = render_arm_video(arm, runs, out / "arm_compare.mp4", cfg, side_by_side=True)
        frames = list(arm_replay_frames(arm, *runs[0][1:], cfg, label=runs[0][0]))
        iio.imwrite(out / "arm_frame.png", frames[len(frames) // 2])
    except RenderError as exc:
        print(f"error: arm video not written: {exc}")
        return 1
    print(f"   arm side-by-side video: {info.path} ({info.frames} frames); frame: arm_frame.png")
    return 0
