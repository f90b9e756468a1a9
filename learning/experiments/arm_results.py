"""The arm-boxes planner table (docs/results/arm_boxes.md): kinematic and physics figures per planner.

Random arm-boxes scenes, each planned by the box-aware joint lattice and by RRT-Connect
(and optionally a learned policy), kinematic and physics figures side by side.

    mjpath results arm --scenes 1000 --seed 0 --json arm_table.json

Per planner and scene:

* kinematic *found*: the planner returned a joint path ending within sigma of the
  target; kinematic *collision*: a configuration on one of its straight joint
  segments, sampled every ``FINE_STEP`` rad (MuJoCo ``mj_collision``), touches a box
  or the floor -- the independent check of what the planner certified (lattice:
  swept-motion certificate; RRT-Connect: OMPL's motion check every 0.01 rad);
* physics *found* / *collision*: the path executed by the servos in MuJoCo
  (:func:`sim.arm.reliability.evaluate_arm_paths`: reached within sigma and settled,
  no contact and no warning / any contact).

Scenes come from ``mjpath scene random --layout arm-boxes`` with seeds
``seed, seed + 1, ...`` (3 boxes, delta 0.1 rad, sigma 0.05 m).

``--checkpoint NAME=C`` adds a learned row: the greedy joint path of the arm policy in
checkpoint ``C`` on each scene (:class:`learning.evaluation.arm_baselines.ArmSceneAgent`, at the
policy's own delta; ``--acting memory`` for its episode memory), scored by the same checks.

    mjpath results arm --scenes 100 --checkpoint best-c-boxes=runs/x/checkpoint.safetensors
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from sim.arm.planning import plan_arm_scene
from sim.arm.reliability import evaluate_arm_paths
from sim.arm.scene import check_arm_scene, random_arm_scene

FINE_STEP = 0.002  #: rad between the configurations of the kinematic collision check
PLANNERS = ("lattice", "rrt_connect")


def segments_collide(arm, path: np.ndarray) -> bool:
    """Any configuration on the straight joint segments, every FINE_STEP rad, in contact."""
    for a, b in itertools.pairwise(path):
        n = max(1, int(np.ceil(np.abs(b - a).max() / FINE_STEP)))
        if any(arm.collides_arm(a + s * (b - a)) for s in np.arange(n + 1) / n):
            return True
    return False


def run(
    scenes: int,
    seed: int,
    checkpoints: dict[str, str] | None = None,
    planners: tuple[str, ...] = PLANNERS,
    acting: str | None = None,
) -> dict:
    """The table's rows over ``scenes`` scenes from ``seed``: ``planners``, then one row per
    ``checkpoints`` entry (row name -> checkpoint path), acting by ``acting``
    (:func:`learning.evaluation.policies.load_policy`; None: as each checkpoint says)."""
    from learning.evaluation.arm_baselines import ArmSceneAgent

    agents = {name: ArmSceneAgent(path, acting) for name, path in (checkpoints or {}).items()}
    rows = {
        p: {"found": 0, "collided": 0, "plan_s": 0.0, "pairs": []} for p in (*planners, *agents)
    }
    t0 = time.perf_counter()
    for k in range(scenes):
        scene = random_arm_scene(np.random.default_rng(seed + k))
        arm = check_arm_scene(scene)
        for planner in rows:
            row = rows[planner]
            if planner in agents:
                t1 = time.perf_counter()
                path = agents[planner].path(scene)
                row["plan_s"] += time.perf_counter() - t1
            else:
                result = plan_arm_scene(scene, arm, planner, seed=seed + k)
                row["plan_s"] += result.time_s
                path = result.path if result.success else None
            if path is not None:
                end = arm.ee_position(path[-1])
                row["found"] += float(np.linalg.norm(end - np.asarray(scene.target))) < scene.sigma
                row["collided"] += segments_collide(arm, path)
            row["pairs"].append((scene, path))
    out = {"scenes": scenes, "seed": seed, "seconds": 0.0, "rows": {}}
    for planner, row in rows.items():
        physics = evaluate_arm_paths(row["pairs"]).to_dict()
        out["rows"][planner] = {
            "found_path_rate": row["found"] / scenes,
            "collision_rate": row["collided"] / scenes,
            "physics_found_path_rate": physics["physics_found_path_rate"],
            "physics_collision_rate": physics["physics_collision_rate"],
            "mean_plan_s": row["plan_s"] / scenes,
            "mean_min_clearance": physics["mean_min_clearance"],
        }
    out["seconds"] = time.perf_counter() - t0
    return out


def table(result: dict) -> str:
    lines = [
        "| planner | found | collisions | physics found | physics collisions | plan s |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in result["rows"].items():
        lines.append(
            f"| {name} | {100 * r['found_path_rate']:.1f} % | {100 * r['collision_rate']:.1f} % | "
            f"{100 * r['physics_found_path_rate']:.1f} % | {100 * r['physics_collision_rate']:.1f} % | "
            f"{r['mean_plan_s']:.2f} |"
        )
    return "\n".join(lines)
