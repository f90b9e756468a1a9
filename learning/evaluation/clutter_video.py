"""A film of one policy flying one ``mjpath/UavClutter-v0`` layout, its rays drawn.

:func:`film_clutter_episode` steps the env with the policy (slot 0), and after every
control interval draws the vehicle's model from the scene's ``chase`` or ``overview``
camera with the start, goal, the flown trail (:class:`sim.render.overlays.Overlay`)
and the interval's scan (:func:`sim.render.rays.ray_geoms`), captioned with the
step, the distance to the goal and the outcome; the frames go to an ``.mp4`` (or
``.gif``), written atomically, and the frame with the most ray returns to a PNG.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from learning.env_ids import make_env
from learning.evaluation.clutter import ENV_ID
from learning.evaluation.harness import Policy
from sim.io.atomic import write_bytes_atomic
from sim.render.cameras import as_camera
from sim.render.frames import FrameRenderer
from sim.render.overlays import Overlay
from sim.render.rays import ray_geoms
from sim.render.video import VideoWriter


def film_clutter_episode(policy: Policy, env_kwargs: Mapping[str, Any], seed: int,
                         out: str | Path, frame_png: str | Path | None = None,
                         camera: str = "overview", width: int = 640,
                         height: int = 480) -> dict[str, Any]:  # fmt: skip
    """Fly and film one episode (see the module); returns its outcome and the files."""
    import imageio.v2 as iio

    env = make_env(ENV_ID, dict(env_kwargs))
    obs, info = env.reset(seed=int(seed))
    task = env.unwrapped.task
    policy.reset(0, env, obs, info)
    v = task.vehicle
    renderer = FrameRenderer(v.model, width, height)
    cam = as_camera(v.model, camera)
    trail = [np.array(task.position)]
    best, best_hits, steps, outcome = None, -1, 0, "timeout"
    try:
        with VideoWriter(out, fps=round(1.0 / task.cfg.control_dt)) as video:
            while True:
                action = int(policy.act(obs[None, :], np.zeros(1, np.int64))[0])
                obs, _, terminated, truncated, info = env.step(action)
                steps += 1
                trail.append(np.array(task.position))
                if terminated or truncated:
                    outcome = ("goal" if info["is_success"]
                               else "contact" if info["collided"] else "timeout")  # fmt: skip
                overlay = Overlay(trail=np.array(trail), start=trail[0], goal=task.goal_position,
                                  workspace=task.cfg.workspace)  # fmt: skip
                renderer.update(v.data, cam, overlay)
                scan = task.last_scan
                ray_geoms(scan, task.max_range).write(renderer.scene)
                gone = float(np.linalg.norm(task.goal_position - task.position))
                label = f"{getattr(policy, 'name', 'policy')}  step {steps}  to goal {gone:.2f} m"
                frame = renderer.render(label + ("" if outcome == "timeout" else f"  {outcome}"))
                video.append(frame)
                hits = int(np.count_nonzero(scan.hit))
                if hits > best_hits:
                    best, best_hits = frame, hits
                if terminated or truncated:
                    break
    finally:
        renderer.close()
        env.close()
    if frame_png is not None and best is not None:
        import io

        buffer = io.BytesIO()
        iio.imwrite(buffer, best, format="png")
        write_bytes_atomic(frame_png, buffer.getvalue())
    return {"seed": int(seed), "steps": steps, "outcome": outcome, "video": str(out),
            "frame": None if frame_png is None else str(frame_png)}  # fmt: skip
