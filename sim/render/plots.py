"""A 3-D plot of one scene's obstacles with any number of paths (matplotlib, Agg).

Planner-agnostic: paths are ``(N, 3)`` arrays in metres, by label. Obstacles are
drawn from the :class:`~sim.core.scene.Scene` (plain data, no collision question is
asked here). The PNG is written atomically.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from sim.core.scene import Box, Cylinder, Scene

_COLOURS = ("#e6a700", "#0077bb", "#cc3311", "#009988", "#ee3377", "#33bbee", "#555555")


def _box_faces(box: Box) -> list[np.ndarray]:
    c, h = np.asarray(box.center), np.asarray(box.half_extents)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    v = c + corners * h
    faces = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [v[list(f)] for f in faces]


def plot_path_3d(
    scene: Scene,
    paths: Mapping[str, np.ndarray],
    out_png: str | os.PathLike[str],
    *,
    title: str | None = None,
    flown: Mapping[str, np.ndarray] | None = None,
    dpi: int = 120,
) -> Path:
    """Plot ``paths`` (label -> ``(N, 3)`` m) among ``scene``'s obstacles to ``out_png``.

    ``flown`` (label -> ``(T, 3)``) adds the replayed trajectories as dashed lines.
    Returns the written path.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure(figsize=(7, 6))
    try:
        ax = fig.add_subplot(projection="3d")
        for obstacle in scene.obstacles:
            if isinstance(obstacle, Box):
                ax.add_collection3d(
                    Poly3DCollection(
                        _box_faces(obstacle), facecolor="0.35", edgecolor="0.2", alpha=0.35
                    )
                )
            elif isinstance(obstacle, Cylinder):
                theta = np.linspace(0, 2 * np.pi, 40)
                cx, cy, cz = obstacle.center
                z = np.array([cz - obstacle.height / 2, cz + obstacle.height / 2])
                th, zz = np.meshgrid(theta, z)
                ax.plot_surface(
                    cx + obstacle.radius * np.cos(th),
                    cy + obstacle.radius * np.sin(th),
                    zz,
                    color="0.35",
                    alpha=0.35,
                    linewidth=0,
                )
        for i, (label, path) in enumerate(paths.items()):
            p = np.asarray(path, dtype=np.float64).reshape(-1, 3)
            colour = _COLOURS[i % len(_COLOURS)]
            ax.plot(p[:, 0], p[:, 1], p[:, 2], "-o", color=colour, markersize=2.5, label=label)
            if flown and label in flown:
                q = np.asarray(flown[label]).reshape(-1, 3)
                ax.plot(q[:, 0], q[:, 1], q[:, 2], "--", color=colour, linewidth=1)
        ax.scatter(*scene.start, color="#2255ff", s=50, label="start", depthshade=False)
        ax.scatter(*scene.goal, color="#22bb33", s=50, label="goal", depthshade=False)
        wx, wy, wz = scene.workspace
        ax.set_xlim(0, wx)
        ax.set_ylim(0, wy)
        ax.set_zlim(0, wz)
        ax.set_box_aspect((wx, wy, wz))
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.set_title(title or (scene.name or "scene"))
        ax.legend(loc="upper left", fontsize=8)
        out = Path(out_png)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(f".{out.stem}.{os.getpid()}.tmp{out.suffix or '.png'}")
        try:
            fig.savefig(tmp, dpi=dpi, format="png")
            os.replace(tmp, out)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    finally:
        plt.close(fig)
    return out
