"""Fly a planned path in MuJoCo dynamics and report contacts, deviation, clearance.

    mjpath replay --scene s.json --path p.json --json report.json
        [--max-speed 1.0 --max-accel 2.0 --kp 40 --kd 6] [--trajectory]
    mjpath replay --scene arm.json --path p.json [--max-joint-speed 1 --max-joint-accel 4]

Prints one summary line. Exit status 0 when the flight was clean (goal reached,
no contact); 3 when it was flown but reached no goal or touched an obstacle;
1 with one line on stderr for a bad scene/path file (no report written);
2 for bad arguments.
"""

from __future__ import annotations

import sys

from mjpath import arm_commands
from mjpath.parser import ArgumentParser
from sim.arm_replay import ArmReplayConfig
from sim.arm_scene import ArmScene, load_any_scene
from sim.atomic import write_json_atomic
from sim.control import UavControlConfig
from sim.mjutil import MujocoWarning
from sim.pathfile import load_path_file
from sim.replay import ReplayConfig, ReplayError, replay
from sim.scene import SceneError
from sim.world import check_scene


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", required=True, help="scene JSON (mjpath scene)")
    parser.add_argument("--path", required=True, help="path JSON (mjpath plan)")
    parser.add_argument("--json", help="write the report here (atomically)")
    parser.add_argument("--trajectory", action="store_true", help="include t/qpos/qvel/ctrl")
    defaults = UavControlConfig()
    parser.add_argument("--max-speed", type=float, default=defaults.max_speed, help="m/s")
    parser.add_argument("--max-accel", type=float, default=defaults.max_accel, help="m/s^2")
    parser.add_argument("--kp", type=float, default=defaults.kp, help="N/m")
    parser.add_argument("--kd", type=float, default=defaults.kd, help="N s/m")
    arm = ArmReplayConfig()
    parser.add_argument(
        "--max-joint-speed", type=float, default=arm.max_joint_speed, help="arm: rad/s"
    )
    parser.add_argument(
        "--max-joint-accel", type=float, default=arm.max_joint_accel, help="arm: rad/s^2"
    )
    args = parser.parse_args(argv)
    try:
        scene = load_any_scene(args.scene)
        if isinstance(scene, ArmScene):
            return arm_commands.replay(scene, args)
        world = check_scene(scene)
        plan = load_path_file(args.path, scene)
        control = UavControlConfig(
            kp=args.kp, kd=args.kd, max_speed=args.max_speed, max_accel=args.max_accel
        )
        report = replay(scene, plan.waypoints, ReplayConfig(control=control), world=world)
    except (SceneError, ReplayError, MujocoWarning, ValueError, OSError) as exc:
        print(f"mjpath replay: error: {exc}", file=sys.stderr)
        return 1
    payload = report.to_dict() if args.trajectory else {**report.summary()}
    payload["contacts"] = [c.to_dict() for c in report.contacts]
    payload.update(
        planner=plan.planner, scene=str(args.scene), path=str(args.path), settings=plan.settings
    )
    if args.json:
        try:
            write_json_atomic(args.json, payload)
        except OSError as exc:
            print(f"mjpath replay: error: {args.json}: {exc.strerror}", file=sys.stderr)
            return 1
    s = report.summary()
    ttg = "never" if s["time_to_goal"] is None else f"{s['time_to_goal']:.2f} s"
    print(
        f"{plan.planner or 'path'}: reached_goal={s['reached_goal']} time_to_goal={ttg} "
        f"contacts={s['n_contacts']} rms_dev={s['rms_deviation'] * 1e3:.1f} mm "
        f"max_dev={s['max_deviation'] * 1e3:.1f} mm min_clearance={s['min_clearance']:.3f} m "
        f"({s['realtime_factor']:.0f}x real time)"
    )
    return 0 if report.reached_goal and not report.collided else 3


if __name__ == "__main__":
    sys.exit(main())
