"""Issue 15's table: which paths can a real vehicle fly? Point mass vs quadrotor.

    python scripts/results_quadrotor.py --checkpoint runs/best-d4-s0/checkpoint.safetensors \\
        [--trials 1000] [--seed 0] [--out runs/issue15] [--only d4|d4t1]

Rows: the DQN of ``--checkpoint``, lattice A* and smoothed RRT-Connect, each
flown by the point mass and by the quadrotor, on ``--trials`` random D4 trials
(delta 0.5) and on as many D4 T1 trials (delta 0.1). Every env is built with
``robot_radius = 0.065``, the quadrotor's collision radius, so every planner's
clearance (and every refused DQN move) is for the real vehicle; both vehicles fly
the same paths. Columns: the lattice found rate, physics found rate (goal reached,
no contact), physics collisions, mean time to goal of the clean flights, the
quadrotor's mean / largest max tilt and mean fraction of time at thrust
saturation. One JSON per row goes to ``--out`` as soon as it is measured, and the
markdown table to ``--out/table.md``. Exit 1 with one line on stderr for a bad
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

from learning import runs
from learning.evaluate import ContinuousPlanner, LatticePlannerPolicy, QPolicy, evaluate
from sim.quadrotor import quadrotor_radius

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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, required=True)
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/issue15"))
    parser.add_argument("--only", choices=sorted(ENVS), action="append")
    args = parser.parse_args(argv)
    try:
        dqn, payload = QPolicy.from_checkpoint(str(args.checkpoint))
    except runs.CheckpointError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    t0 = time.perf_counter()
    for env_key in args.only or sorted(ENVS):
        env_id = ENVS[env_key]
        kwargs = {**payload["env_kwargs"], "robot_radius": quadrotor_radius()}
        if env_key == "d4t1":
            # the checkpoint's kwargs are D4's: delta 0.5 and 100 steps; T1's preset has 300
            kwargs.update(delta=0.1, max_steps=300)
        policies = {
            "dqn best-d4": dqn,
            "astar": LatticePlannerPolicy("optimal"),
            "rrt_connect_smoothed": ContinuousPlanner("rrt_connect", smoothed=True),
        }
        for name, policy in policies.items():
            for vehicle in ("point", "quadrotor"):
                report = evaluate(
                    env_id, policy, trials=args.trials, repeats=1, seed=args.seed,
                    env_kwargs=kwargs, mode="dynamic", vehicle=vehicle,
                )  # fmt: skip
                row = _row(env_key, name, vehicle, report)
                rows.append(row)
                slug = f"{env_key}__{name.replace(' ', '_')}__{vehicle}.json"
                runs.write_json_atomic(args.out / slug, {**row, "report": report.to_dict()})
                print(json.dumps(row), flush=True)
    text = table(rows)
    (args.out / "table.md").write_text(
        f"{text}\n\nload average {os.getloadavg()[0]:.1f}; {time.perf_counter() - t0:.0f} s\n"
    )
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
