"""The quadrotor table: which paths can a real vehicle fly? Point mass vs quadrotor.

    mjpath results quadrotor --checkpoint runs/best-d4-s0/checkpoint.safetensors \\
        --checkpoint-t1 runs/best-d4-t1-s0/checkpoint.safetensors \\
        [--trials 1000] [--seed 0] [--out runs/quadrotor] [--only d4|d4t1] [--rows dqn,astar,...]

Rows: the DQN (``checkpoint``, a ``best-d4`` run, on D4; ``checkpoint_t1``, a
``best-d4-t1`` run, on T1, each with the env settings it was trained with), lattice
A* and smoothed RRT-Connect, each flown by the point mass and by the quadrotor, on
``trials`` random D4 trials (delta 0.5) and on as many D4 T1 trials (delta 0.1). Every env is
built with ``robot_radius = 0.065``, the quadrotor's collision radius, so every planner's
clearance (and every refused DQN move) is for the real vehicle; both vehicles fly
the same paths. Columns: the lattice found rate, physics found rate (goal reached,
no contact), physics collisions, mean time to goal of the clean flights, the
quadrotor's mean / largest max tilt and mean fraction of time at thrust
saturation. One JSON per row goes to ``out`` as soon as it is measured, and the
markdown table of every row JSON in ``out`` (so ``rows``/``only`` runs add
to earlier ones) to ``out/table.md``.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path

from learning.dqn.presets import get_preset
from learning.evaluation.harness import QPolicy, evaluate
from learning.evaluation.planner_policies import ContinuousPlanner, LatticePlannerPolicy
from sim.io.atomic import write_bytes_atomic, write_json_atomic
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


def run(checkpoint: Path | None, checkpoint_t1: Path | None, trials: int, seed: int, out: Path,
        only: list[str] | None = None, names: tuple[str, ...] = ROWS,
        on_row: Callable[[dict], None] | None = None) -> str:  # fmt: skip
    """Measure the rows (module docstring) into ``out``; the table of every row there.

    Raises:
        ValueError: an unknown row, a DQN row without its checkpoint.
        CheckpointError: an unusable checkpoint (before anything is flown).
    """
    if not set(names) <= set(ROWS):
        raise ValueError(f"--rows: unknown {sorted(set(names) - set(ROWS))}; known {ROWS}")
    envs = only or sorted(ENVS)
    dqns = {}
    for env_key, path, preset in (
        ("d4", checkpoint, "best-d4"),
        ("d4t1", checkpoint_t1, "best-d4-t1"),
    ):
        if env_key not in envs or "dqn" not in names:
            continue
        if path is None:
            flag = "checkpoint" if env_key == "d4" else "checkpoint-t1"
            raise ValueError(f"--{flag}: the {env_key} DQN rows need it")
        dqns[env_key] = (f"dqn {preset}", *QPolicy.from_checkpoint(str(path)))
    out.mkdir(parents=True, exist_ok=True)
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
                    env_id, policy, trials=trials, repeats=1, seed=seed,
                    env_kwargs=kwargs, mode="dynamic", vehicle=vehicle,
                )  # fmt: skip
                row = _row(env_key, name, vehicle, report)
                slug = f"{env_key}__{name.replace(' ', '_')}__{vehicle}.json"
                write_json_atomic(out / slug, {**row, "report": report.to_dict()})
                if on_row is not None:
                    on_row(row)
    rows = [json.loads(p.read_text()) for p in sorted(out.glob("d4*__*.json"))]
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
    note = f"load average {os.getloadavg()[0]:.1f}; {time.perf_counter() - t0:.0f} s"
    write_bytes_atomic(out / "table.md", f"{text}\n\n{note}\n".encode())
    return text
