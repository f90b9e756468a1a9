"""Fly a planned path in MuJoCo dynamics and report contacts, deviation, clearance.

    mjpath replay --scene s.json --path p.json --json report.json
        [--max-speed 1.0 --max-accel 2.0 --kp 40 --kd 6] [--trajectory]
        [--vehicle point|quadrotor [--takeoff]] [--wind 2 --wind-seed 0]

``--vehicle quadrotor`` flies the rotor-level quadrotor (models/quadrotor: minimum-
snap reference, SE(3) control; the speed/accel/gain flags are the point mass's) and
adds max tilt, saturation, tracking error, peak speed and thrust integral; it starts
hovering at the start, or with ``--takeoff`` at rest on the floor below it.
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
from sim.arm.replay import ArmReplayConfig
from sim.arm.scene import ArmScene, load_any_scene
from sim.core.mjutil import MujocoWarning
from sim.core.pathfile import load_path_file
from sim.core.scene import SceneError
from sim.core.world import check_scene
from sim.flight.loop import ReplayError
from sim.flight.replay import ReplayConfig, Vehicle, replay
from sim.io.atomic import write_json_atomic
from sim.uav.control import UavControlConfig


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
    parser.add_argument(
        "--vehicle", choices=[v.value for v in Vehicle], default="point", help="what flies"
    )
    parser.add_argument("--takeoff", action="store_true", help="quadrotor: start on the floor")
    parser.add_argument("--wind", type=float, default=0.0,
                        help="gust intensity (m/s) of the sensing task's wind; 0 = still air")  # fmt: skip
    parser.add_argument("--wind-seed", type=int, default=0, help="the wind's random stream")
    arm = ArmReplayConfig()
    parser.add_argument(
        "--max-joint-speed", type=float, default=arm.max_joint_speed, help="arm: rad/s"
    )
    parser.add_argument(
        "--max-joint-accel", type=float, default=arm.max_joint_accel, help="arm: rad/s^2"
    )
    args = parser.parse_args(argv)
    if args.takeoff and args.vehicle != "quadrotor":
        parser.error("--takeoff needs --vehicle quadrotor")
    try:
        scene = load_any_scene(args.scene)
        if isinstance(scene, ArmScene):
            return arm_commands.replay(scene, args)
        world = check_scene(scene)
        plan = load_path_file(args.path, scene)
        control = UavControlConfig(
            kp=args.kp, kd=args.kd, max_speed=args.max_speed, max_accel=args.max_accel
        )
        cfg = ReplayConfig(control=control, wind=args.wind, wind_seed=args.wind_seed)
        if args.takeoff:
            from dataclasses import replace

            from sim.flight.replay_quadrotor import QuadrotorReplayConfig

            cfg = replace(QuadrotorReplayConfig.like(cfg), takeoff=True)
        report = replay(scene, plan.waypoints, cfg, world=world, vehicle=args.vehicle)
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
        + (
            f" max_tilt={s['max_tilt_deg']:.1f} deg saturated={s['saturation_fraction']:.1%} "
            f"max_err={s['max_position_error'] * 1e3:.1f} mm peak_speed={s['peak_speed']:.2f} m/s"
            if "max_tilt_deg" in s
            else ""
        )
    )
    return 0 if report.reached_goal and not report.collided else 3


if __name__ == "__main__":
    sys.exit(main())
