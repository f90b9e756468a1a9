"""The quadrotor table: which paths can a real vehicle fly? Point mass vs quadrotor.

    python scripts/results_quadrotor.py --checkpoint runs/best-d4-s0/checkpoint.safetensors \\
        --checkpoint-t1 runs/best-d4-t1-s0/checkpoint.safetensors \\
        [--trials 1000] [--seed 0] [--out runs/issue15] [--only d4|d4t1] [--rows dqn,astar,...]

Rows: the DQN (``--checkpoint``, a ``best-d4`` run, on D4; ``--checkpoint-t1``, a
``best-d4-t1`` run, on T1, each with the env settings it was trained with), lattice
A* and smoothed RRT-Connect, each flown by the point mass and by the quadrotor, on
``--trials`` random D4 trials (delta 0.5) and on as many D4 T1 trials (delta 0.1). Every env is built with
``robot_radius = 0.065``, the quadrotor's collision radius, so every planner's
clearance (and every refused DQN move) is for the real vehicle; both vehicles fly
the same paths. Columns: the lattice found rate, physics found rate (goal reached,
no contact), physics collisions, mean time to goal of the clean flights, the
quadrotor's mean / largest max tilt and mean fraction of time at thrust
saturation. One JSON per row goes to ``--out`` as soon as it is measured, and the
markdown table of every row JSON in ``--out`` (so ``--rows``/``--only`` runs add
to earlier ones) to ``--out/table.md``. Exit 1 with one line on stderr for a bad
checkpoint.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

from learning.dqn.presets import get_preset
from learning.evaluation.harness import ContinuousPlanner, LatticePlannerPolicy, QPolicy, evaluate
from learning.experiments import runs
from sim.quadrotor.model import quadrotor_radius

ENVS = {"d4": "mjpath/UavGrid-D4-v0", "d4t1": "mjpath/UavGrid-D4T1-v0"}


def _row(env_key: str, policy_name: str, vehicle: str, report) -> dict:
    p = report.physics
    return {
        "env": env_key,
        "policy": policy_name,
        "vehicle": vehicle,
        "trials": report.trials,
        "found_path_rate": report.found_path_rate,
        "physics_found_path_rate": p["physics_found_path_rate"],
        "physics_collision_rate": p["physics_collision_rate"],
        "mean_time_to_goal": p["mean_time_to_goal"],
        "mean_max_tilt_deg": p.get("mean_max_tilt_deg"),
        "max_max_tilt_deg": p.get("max_max_tilt_deg"),
        "mean_saturation_fraction": p.get("mean_saturation_fraction"),
        "max_position_error": p.get("max_position_error"),
        "seconds": report.seconds,
    }


def table(rows: list[dict]) -> str:
    def pct(x):
        return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.1f}"

    def num(x, fmt):
        return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)

    lines = [
        "| trials | policy | vehicle | lattice found % | physics found % | collisions % | "
        "time to goal (s) | max tilt mean / max (deg) | saturation % |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        tilt = (
            "-"
            if r["mean_max_tilt_deg"] is None
            else f"{r['mean_max_tilt_deg']:.1f} / {r['max_max_tilt_deg']:.1f}"
        )
        sat = "-" if r["mean_saturation_fraction"] is None else pct(r["mean_saturation_fraction"])
        label = {"d4": "D4 (delta 0.5)", "d4t1": "D4 T1 (delta 0.1)"}[r["env"]]
        lines.append(
            f"| {r['trials']} {label} | {r['policy']} | {r['vehicle']} | {pct(r['found_path_rate'])} | "
            f"{pct(r['physics_found_path_rate'])} | {pct(r['physics_collision_rate'])} | "
            f"{num(r['mean_time_to_goal'], '.2f')} | {tilt} | {sat} |"
        )
    return "\n".join(lines)


ROWS = ("dqn", "astar", "rrt_connect_smoothed")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, help="the best-d4 DQN (D4 rows)")
    parser.add_argument("--checkpoint-t1", type=Path, help="the best-d4-t1 DQN (T1 rows)")
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/issue15"))
    parser.add_argument("--only", choices=sorted(ENVS), action="append")
    parser.add_argument("--rows", default=",".join(ROWS), help=f"comma-separated subset of {ROWS}")
    args = parser.parse_args(argv)
    names = args.rows.split(",")
    if not set(names) <= set(ROWS):
        print(
            f"error: --rows: unknown {sorted(set(names) - set(ROWS))}; known {ROWS}",
            file=sys.stderr,
        )
        return 1
    envs = args.only or sorted(ENVS)
    dqns = {}
    for env_key, path, preset in (
        ("d4", args.checkpoint, "best-d4"),
        ("d4t1", args.checkpoint_t1, "best-d4-t1"),
    ):
        if env_key not in envs or "dqn" not in names:
            continue
        if path is None:
            print(f"error: the {env_key} DQN rows need --{'checkpoint' if env_key == 'd4' else 'checkpoint-t1'}",
                  file=sys.stderr)  # fmt: skip
            return 1
        try:
            dqns[env_key] = (f"dqn {preset}", *QPolicy.from_checkpoint(str(path)))
        except runs.CheckpointError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    for env_key in envs:
        env_id = ENVS[env_key]
        # the planners fly the env the DQN of this row set was trained on, else the preset's
        kwargs = dict(dqns[env_key][2]["env_kwargs"]) if env_key in dqns else dict(get_preset(
            "best-d4" if env_key == "d4" else "best-d4-t1").config.env_kwargs)  # fmt: skip
        kwargs["robot_radius"] = quadrotor_radius()
        policies = {
            "astar": LatticePlannerPolicy("optimal"),
            "rrt_connect_smoothed": ContinuousPlanner("rrt_connect", smoothed=True),
        }
        if env_key in dqns:
            policies = {dqns[env_key][0]: dqns[env_key][1], **policies}
        for name, policy in policies.items():
            if name.split()[0] not in names:
                continue
            for vehicle in ("point", "quadrotor"):
                report = evaluate(
                    env_id, policy, trials=args.trials, repeats=1, seed=args.seed,
                    env_kwargs=kwargs, mode="dynamic", vehicle=vehicle,
                )  # fmt: skip
                row = _row(env_key, name, vehicle, report)
                slug = f"{env_key}__{name.replace(' ', '_')}__{vehicle}.json"
                runs.write_json_atomic(args.out / slug, {**row, "report": report.to_dict()})
                print(json.dumps(row), flush=True)
    rows = [json.loads(p.read_text()) for p in sorted(args.out.glob("d4*__*.json"))]
    order = {"d4": 0, "d4t1": 1}
    rows.sort(
        key=lambda r: (
            order[r["env"]],
            ROWS.index(r["policy"].split()[0]),
            r["policy"],
            r["vehicle"],
        )
    )
    text = table(rows)
    (args.out / "table.md").write_text(
        f"{text}\n\nload average {os.getloadavg()[0]:.1f}; {time.perf_counter() - t0:.0f} s\n"
    )
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
