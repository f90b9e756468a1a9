"""Random clutter layouts for the clutter task, always solvable for the vehicle.

A layout is a :class:`sim.core.scene.Scene` over the task's workspace with lattice step
``cell``: trees (vertical cylinders of the full workspace height, radius uniform in
``tree_radius``) and boxes standing on the floor (footprint edges uniform in
``box_edge``, height uniform in ``box_height``), each a fair coin, ``n_obstacles`` of
them (``density`` per m^2 of floor), centres uniform where the obstacle fits inside the
workspace. Start is lattice index ``(1, j, k)`` and goal ``(nx - 2, j', k')`` with j, k
uniform over the interior indices; no obstacle comes closer than ``clear_radius``
(horizontally) to either.

*Solvable*: the scene's ``robot_radius`` is the vehicle's radius plus ``edge_margin``,
and start and goal lie in one component of the lattice graph whose edges are the six
moves with a free swept capsule, as MuJoCo collision answers on
:class:`sim.core.world.World` (:func:`sim.core.layouts.components`). A layout that
fails is redrawn, up to ``max_tries`` times.
"""

from __future__ import annotations

import math

import numpy as np

from sim.clutter.config import ClutterConfig
from sim.core.lattice import Lattice
from sim.core.layouts import LayoutError, components
from sim.core.scene import Box, Cylinder, Obstacle, Scene
from sim.core.world import World


def task_lattice(cfg: ClutterConfig) -> Lattice:
    """The task's lattice: step ``cell`` over ``[0, workspace]``, faces included."""
    return Lattice.over(cfg.workspace, cfg.cell)


def _clear_of(obstacle: Obstacle, points: np.ndarray, clear: float) -> bool:
    """Is the obstacle's footprint at least ``clear`` (m) from every point's (x, y)?"""
    cx, cy = obstacle.center[0], obstacle.center[1]
    for px, py in points[:, :2]:
        if isinstance(obstacle, Cylinder):
            gap = math.hypot(px - cx, py - cy) - obstacle.radius
        else:
            hx, hy = obstacle.size[0] / 2, obstacle.size[1] / 2
            gap = math.hypot(max(abs(px - cx) - hx, 0.0), max(abs(py - cy) - hy, 0.0))
        if gap < clear:
            return False
    return True


def draw_obstacle(cfg: ClutterConfig, rng: np.random.Generator) -> Obstacle:
    """One tree or box, uniform where it fits inside the workspace."""
    wx, wy, wz = cfg.workspace
    if rng.random() < 0.5:
        r = float(rng.uniform(*cfg.tree_radius))
        x, y = rng.uniform((r, r), (wx - r, wy - r))
        return Cylinder((float(x), float(y), wz / 2), r, wz)
    sx, sy = rng.uniform(cfg.box_edge[0], cfg.box_edge[1], size=2)
    h = float(rng.uniform(*cfg.box_height))
    x, y = rng.uniform((sx / 2, sy / 2), (wx - sx / 2, wy - sy / 2))
    return Box((float(x), float(y), h / 2), (float(sx), float(sy), h))


def draw_scene(cfg: ClutterConfig, radius: float, rng: np.random.Generator) -> Scene:
    """Endpoints then obstacles of one layout (not yet checked for solvability)."""
    lattice = task_lattice(cfg)
    nx, ny, nz = lattice.shape
    start_index = (1, int(rng.integers(1, ny - 1)), int(rng.integers(1, nz - 1)))
    goal_index = (nx - 2, int(rng.integers(1, ny - 1)), int(rng.integers(1, nz - 1)))
    ends = lattice.position(np.array([start_index, goal_index]))
    obstacles: list[Obstacle] = []
    for _ in range(cfg.n_obstacles):
        for _attempt in range(100):  # rejection: the clear zones are a small share of the floor
            obstacle = draw_obstacle(cfg, rng)
            if _clear_of(obstacle, ends, cfg.clear_radius):
                obstacles.append(obstacle)
                break
    return Scene(
        workspace=tuple(cfg.workspace),
        delta=cfg.cell,
        start=tuple(float(v) for v in ends[0]),
        goal=tuple(float(v) for v in ends[1]),
        obstacles=tuple(obstacles),
        robot_radius=radius + cfg.edge_margin,
        name="clutter",
    )


def is_solvable(world: World) -> bool:
    """Are the world's scene's start and goal in one component of the free lattice graph?"""
    labels = components(world)
    si = tuple(world.lattice.index(world.scene.start))
    gi = tuple(world.lattice.index(world.scene.goal))
    return bool(labels[si] >= 0 and labels[si] == labels[gi])


def draw_solvable(
    cfg: ClutterConfig, radius: float, rng: np.random.Generator, world: World | None
) -> tuple[Scene, World]:
    """A solvable layout and the World (created, or ``world`` re-placed) that holds it.

    Raises :class:`sim.core.layouts.LayoutError` after ``cfg.max_tries`` failures.
    """
    capacity = (cfg.n_obstacles, cfg.n_obstacles)
    for _ in range(cfg.max_tries):
        scene = draw_scene(cfg, radius, rng)
        if world is None:
            world = World(scene, capacity=capacity)
        else:
            world.set_obstacles(scene)
        if is_solvable(world):
            return scene, world
    raise LayoutError(
        f"density: no solvable clutter layout in {cfg.max_tries} tries at "
        f"{cfg.obstacles_per_m2} obstacles per m^2"
    )
