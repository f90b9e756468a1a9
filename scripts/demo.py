"""`make demo`: the whole story on defaults -- train, evaluate, plan, fly, film.

1. Train a Q-learner on the thesis' D4 task (two cylinders, lambda = 3 m, delta =
   0.5 m): by default PQN's ``pqn-d4`` (:mod:`learning.pqn`), the fastest of our
   learners to 99 % (``mjpath bench time_to_99``), on a budget of 409,600 env steps
   (:data:`LEARNERS`); ``--algo dqn`` trains the DQN's ``best-d4`` instead
   (``--preset`` picks another preset of that learner, trained on its own budget).
2. Reliability table on the same random trials: the learner vs A* (planners.astar on
   the occupancy lattice; it can plan a move that clips a cylinder between two
   free waypoints, which the env refuses) vs RRT-Connect (OMPL) -- lattice
   figures on ``--trials`` trials, physics figures (every found path flown in
   MuJoCo dynamics) on ``--physics-trials``. The path ratio is over the exact
   lattice optimum of the step rule's own edges.
3. One random D4 scene planned by each, flown, and filmed side by side; a 3-D
   plot of the paths; one replay report per path; and the learner's path (A*'s if
   it found none) flown by the point mass beside the rotor-level quadrotor
   (``point_vs_quadrotor.mp4``, chase cameras, and ``replay_<name>_quadrotor.json``).
4. The arm among boxes: one random arm-boxes scene planned on the box-aware joint
   lattice and by RRT-Connect, executed by the servos in MuJoCo, filmed side by
   side (``arm_compare.mp4``, a frame in ``arm_frame.png``), its table printed.
5. ``index.html`` beside it all (:mod:`learning.experiments.report`): the table, the plots,
   the reward curve and the videos on one page, relative links only.

Everything goes to ``--out`` (default runs/demo/); the script prints where.
Exit 0 on success, 1 with one line on stderr when a step cannot run (e.g. no GL
for the videos: the table, reports and page are still written).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

from learning.dqn.presets import get_preset
from learning.dqn.train import train as train_dqn
from learning.env_ids import make_env
from learning.evaluation.harness import evaluate, run_trials, trial_seeds
from learning.evaluation.planner_policies import ContinuousPlanner, LatticePlannerPolicy
from learning.evaluation.policies import trained_policy
from learning.experiments.report import ReportError, write_report
from learning.pqn.presets import get_pqn_preset
from learning.pqn.train import train as train_pqn
from mjpath import arm_commands
from mjpath.parser import ArgumentParser
from sim.core.layouts import describe
from sim.core.world import World
from sim.flight.replay import ReplayConfig, replay
from sim.io.atomic import write_json_atomic
from sim.io.limits import MAX_TRIALS, bounded_int
from sim.render.gl import RenderError
from sim.render.plots import plot_path_3d
from sim.render.video import RenderConfig, render_compare_video, render_path_video

#: ``--algo``: (preset name -> config, train, the default preset, the demo's budget for that
#: preset; None: its own). ``pqn-d4`` on 409,600 steps, a third of its 1.2M: acting with its
#: episode memory, as its checkpoint does, it found 99.9 % on each of seeds 0-2 (1000 trials,
#: greedy 97.8-98.2 %) in 16-19 s of training; greedy >= 99 % takes the preset's budget
#: (docs/results/pqn.md, "The demo's budget")
LEARNERS = {
    "pqn": (get_pqn_preset, train_pqn, "pqn-d4", 409_600),
    "dqn": (lambda name: get_preset(name).config, train_dqn, "best-d4", None),
}


def training_config(algo: str, preset: str | None, steps: int | None, seed: int):
    """``(preset name, config)`` that ``main`` trains: ``preset`` (None: the learner's
    default) with ``seed``, on ``steps`` if given, else on the demo's budget for the default
    preset (:data:`LEARNERS`), else on the preset's own; ValueError for an unknown preset."""
    get_config, _, default_preset, demo_steps = LEARNERS[algo]
    preset = preset or default_preset
    cfg = dataclasses.replace(get_config(preset), seed=seed)
    steps = steps or (demo_steps if preset == default_preset else None)
    return preset, dataclasses.replace(cfg, total_steps=steps) if steps else cfg


def _pct(x: float | None) -> str:
    return "  n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:5.1f}"


def reliability(env_id, env_kwargs, policies, trials, physics_trials, seed) -> list[dict]:
    """One row per policy: lattice figures, then physics figures on a subset."""
    rows = []
    for name, policy in policies.items():
        lattice = evaluate(
            env_id, policy, trials=trials, repeats=1, seed=seed, env_kwargs=env_kwargs
        )
        physics = evaluate(
            env_id, policy, trials=physics_trials, repeats=1, seed=seed, env_kwargs=env_kwargs,
            mode="dynamic",
        )  # fmt: skip
        rows.append(
            {
                "policy": name,
                "trials": trials,
                "found_path_rate": lattice.found_path_rate,
                "collision_rate": lattice.collision_rate,
                "mean_path_ratio": lattice.mean_path_ratio,
                "physics_trials": physics_trials,
                "physics_found_path_rate": physics.physics["physics_found_path_rate"],
                "physics_collision_rate": physics.physics["physics_collision_rate"],
                "seconds": lattice.seconds + physics.seconds,
            }
        )
    return rows


def table(rows: list[dict]) -> str:
    lines = [
        "| policy | found % | collisions % | path / optimal | physics found % | physics collisions % |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        ratio = "n/a" if math.isnan(r["mean_path_ratio"]) else f"{r['mean_path_ratio']:.3f}"
        lines.append(
            f"| {r['policy']} | {_pct(r['found_path_rate'])} | {_pct(r['collision_rate'])} | "
            f"{ratio} | {_pct(r['physics_found_path_rate'])} | {_pct(r['physics_collision_rate'])} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("runs/demo"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--algo", choices=sorted(LEARNERS), default="pqn",
                        help="the learner (default pqn)")  # fmt: skip
    parser.add_argument("--preset", help="a preset of that learner (default pqn-d4 / best-d4)")
    parser.add_argument("--steps", type=int,
                        help=f"training env steps (default: {LEARNERS['pqn'][3]} for pqn-d4, "
                             "else the preset's)")  # fmt: skip
    parser.add_argument("--trials", type=bounded_int(MAX_TRIALS), default=1000)
    parser.add_argument("--physics-trials", type=bounded_int(MAX_TRIALS), default=50)
    args = parser.parse_args(argv)
    t_start = time.perf_counter()
    out = args.out
    out.mkdir(parents=True, exist_ok=True)

    train = LEARNERS[args.algo][1]
    try:
        preset, cfg = training_config(args.algo, args.preset, args.steps, args.seed)
    except ValueError as exc:  # an unknown preset: the message lists the known ones
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"== 1. training {args.algo} ({preset}, {cfg.total_steps} steps) on {cfg.env_id} ==")
    try:
        trained = train(cfg, out / "train", progress=True)
    except ValueError as exc:  # an impossible budget, e.g. --steps below learning_starts
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"   {trained.steps} steps, {trained.episodes} episodes in {trained.wall_time:.0f} s")

    env_id, env_kwargs = cfg.env_id, dict(cfg.env_kwargs)
    # as the checkpoint acts by default: pqn-d4 with its episode memory (learning.dqn.episode_memory)
    policies = {
        args.algo: trained_policy(
            trained.q_network, trained.normaliser, cfg.episode_memory, args.algo
        ),
        "astar": LatticePlannerPolicy("astar"),
        "rrt_connect": ContinuousPlanner("rrt_connect"),
    }
    print(
        f"== 2. reliability: {args.trials} random trials (physics: first {args.physics_trials}) =="
    )
    rows = reliability(env_id, env_kwargs, policies, args.trials, args.physics_trials, args.seed)
    text = table(rows)
    print(text)
    write_json_atomic(
        out / "reliability.json", {"env_id": env_id, "env_kwargs": env_kwargs, "rows": rows}
    )
    (out / "reliability.md").write_text(text + "\n")

    print("== 3. one random D4 scene: plan, fly, film ==")
    seed = int(trial_seeds(args.seed + 1, 0, 1)[0])
    env = make_env(env_id, env_kwargs)
    env.reset(seed=seed)
    scene = env.unwrapped.task.scene
    env.close()
    world = World(scene)
    print("\n".join(f"   {line}" for line in describe(scene, world)))
    paths, reports = {}, {}
    for name, policy in policies.items():
        (trial,) = run_trials(
            env_id, policy, np.array([seed]), env_kwargs=env_kwargs, record_waypoints=True
        )
        if not trial.found:
            print(f"   {name}: no path on this scene ({trial.steps} steps)")
            continue
        paths[name] = np.asarray(trial.waypoints, dtype=float)
        reports[name] = replay(scene, paths[name], ReplayConfig(), world=world)
        write_json_atomic(out / f"replay_{name}.json", reports[name].to_dict())
        r = reports[name]
        print(
            f"   {name}: {len(paths[name])} waypoints, reached goal {r.reached_goal}, "
            f"{len(r.contacts)} contacts, max deviation {1e3 * r.max_deviation:.1f} mm, "
            f"min clearance {r.min_clearance:.3f} m"
        )
    plot = plot_path_3d(
        scene, paths, out / "paths.png", title=f"D4 scene (seed {seed})",
        flown={k: r.qpos[:, :3] for k, r in reports.items()},
    )  # fmt: skip
    print(f"   3-D plot: {plot}")
    status = 0
    try:
        video = render_compare_video(
            scene,
            list(reports.items()),
            out / "compare.mp4",
            RenderConfig(width=480, height=360),
            world=world,
        )
        print(f"   side-by-side video: {video.path} ({video.frames} frames)")
        for name, report in reports.items():
            info = render_path_video(
                scene, paths[name], out / f"{name}.mp4", label=name, report=report, world=world
            )
            print(f"   {name} video: {info.path}")
        if reports:
            name = args.algo if args.algo in reports else next(iter(reports))
            quad = replay(scene, paths[name], ReplayConfig(), world=world, vehicle="quadrotor")
            write_json_atomic(out / f"replay_{name}_quadrotor.json", quad.summary())
            s = quad.summary()
            print(
                f"   {name} by the quadrotor: reached goal {s['reached_goal']}, "
                f"{s['n_contacts']} contacts, max tilt {s['max_tilt_deg']:.1f} deg, "
                f"max tracking error {1e3 * s['max_position_error']:.1f} mm"
            )
            video = render_compare_video(
                scene,
                [(f"{name} (point mass)", reports[name]), (f"{name} (quadrotor)", quad)],
                out / "point_vs_quadrotor.mp4",
                RenderConfig(width=480, height=360, camera="chase"),
                world=world,
            )
            print(f"   point mass vs quadrotor video: {video.path} ({video.frames} frames)")
    except RenderError as exc:
        print(f"error: videos not written: {exc}", file=sys.stderr)
        status = 1
    print("== 4. the arm: one random arm-boxes scene, lattice vs RRT-Connect, executed, filmed ==")
    status |= arm_commands.demo(out, args.seed)
    try:
        print(f"   report: {write_report(out)}")
    except ReportError as exc:
        print(f"error: report not written: {exc}", file=sys.stderr)
        status = 1
    print(f"== done in {time.perf_counter() - t_start:.0f} s; everything is in {out}/ ==")
    return status


if __name__ == "__main__":
    sys.exit(main())
