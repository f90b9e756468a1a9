"""Seeded random scenes that are guaranteed solvable on their lattice.

Layouts (thesis chapter 3.4):

* ``empty`` -- D1/D2: no obstacles.
* ``d3`` -- one axis-aligned cube of edge 1.5 m whose low corner is uniform in
  ``[0, lambda - 1.5]^3`` (table 3.10).
* ``d4`` -- two vertical cylinders of height lambda and radius Theta, centres
  uniform in ``[Theta, lambda - Theta]^2`` (table 3.11). The thesis gives no
  Theta; we use 0.3 m.
* ``clutter`` -- boxes and cylinders of random size and place until the summed
  obstacle volume reaches ``density`` of the workspace (overlaps allowed).

Start is a free lattice point on the face x = 0, goal one on the face x = lambda
(the thesis' figure 3.5), both drawn by :func:`draw_endpoints` -- which also draws new
endpoints on a kept layout (the UAV env's ``layout_episodes``). *Solvable* means start and goal lie in one connected
component of the lattice graph whose edges are the six thesis moves with a free
swept segment (``World.edges_free``) -- the same rule the envs apply to a step.
Everything random comes from the ``np.random.Generator`` passed in.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numba
import numpy as np

from sim.core.lattice import THESIS_MOVES
from sim.core.lattice_graph import component_labels
from sim.core.scene import Box, Cylinder, Obstacle, Scene
from sim.core.world import World


class Layout(StrEnum):
    EMPTY = "empty"
    D3 = "d3"
    D4 = "d4"
    CLUTTER = "clutter"


@dataclass(frozen=True)
class LayoutConfig:
    """Parameters of the random layouts (lengths in m).

    Attributes:
        side: workspace edge lambda (the workspace is a cube).
        delta: lattice step.
        robot_radius: UAV sphere radius.
        cube_edge: D3 cube edge.
        cylinder_radius: D4 cylinder radius Theta.
        n_cylinders: D4 cylinder count.
        density: clutter: target summed obstacle volume / workspace volume.
        clutter_box_edge: clutter: range of box edges.
        clutter_cylinder_radius: clutter: range of cylinder radii.
        max_tries: layouts drawn before giving up.
    """

    side: float = 3.0
    delta: float = 0.1
    robot_radius: float = 0.05
    cube_edge: float = 1.5
    cylinder_radius: float = 0.3
    n_cylinders: int = 2
    density: float = 0.1
    clutter_box_edge: tuple[float, float] = (0.2, 0.8)
    clutter_cylinder_radius: tuple[float, float] = (0.05, 0.3)
    max_tries: int = 200


class LayoutError(RuntimeError):
    """No solvable layout was found within ``max_tries``."""


def draw_obstacles(layout: Layout, cfg: LayoutConfig, rng: np.random.Generator) -> list[Obstacle]:
    """Obstacles of one random layout (not yet checked for solvability)."""
    lam = cfg.side
    if layout is Layout.EMPTY:
        return []
    if layout is Layout.D3:
        low = rng.uniform(0.0, lam - cfg.cube_edge, size=3)
        return [Box(tuple(low + cfg.cube_edge / 2), (cfg.cube_edge,) * 3)]
    if layout is Layout.D4:
        theta = cfg.cylinder_radius
        centres = rng.uniform(theta, lam - theta, size=(cfg.n_cylinders, 2)).tolist()
        return [Cylinder((x, y, lam / 2), theta, lam) for x, y in centres]
    obstacles: list[Obstacle] = []
    volume, target = 0.0, cfg.density * lam**3
    while volume < target:
        if rng.random() < 0.5:
            size = rng.uniform(*cfg.clutter_box_edge, size=3)
            centre = rng.uniform(size / 2, lam - size / 2)
            obstacles.append(Box(tuple(centre), tuple(size)))
            volume += float(np.prod(size))
        else:
            radius = float(rng.uniform(*cfg.clutter_cylinder_radius))
            height = float(rng.uniform(0.3 * lam, lam))
            x, y = rng.uniform(radius, lam - radius, size=2)
            z = float(rng.uniform(height / 2, lam - height / 2))
            obstacles.append(Cylinder((float(x), float(y), z), radius, height))
            volume += np.pi * radius**2 * height
    return obstacles


def components(world: World) -> np.ndarray:
    """Connected-component label of every lattice point under the thesis moves.

    Returns an int array of ``world.lattice.shape``; occupied points get -1.
    Labels are numbered by each component's smallest flat index (C order),
    counting occupied points as components of their own (they have no legal
    move) -- the numbering of ``scipy.sparse.csgraph.connected_components``.
    """
    legal = world.edges_free(THESIS_MOVES[[0, 2, 4]])  # +z, +y, +x: edges are symmetric
    labels = component_labels(legal)
    labels[world.occupancy()] = -1
    return labels


def solvable(world: World, start: tuple[float, ...], goal: tuple[float, ...]) -> bool:
    """Are ``start`` and ``goal`` (m, lattice points) joined by legal thesis moves?"""
    labels = components(world)
    si, gi = world.lattice.index(start), world.lattice.index(goal)
    return labels[tuple(si)] >= 0 and labels[tuple(si)] == labels[tuple(gi)]


@numba.njit(cache=True)
def _endpoint_tables(start_faces, goal_faces):
    """Per layout ``b`` (faces: component labels, int64 ``(B, W)``, C order): the free
    start cells in C order (``free[b, :count[b]]``), and for the ``i``-th of them the goal
    cells in its component, in C order: ``goals[b, first[b, i] : first[b, i] + reach[b, i]]``."""
    n_layouts, width = start_faces.shape
    free = np.zeros((n_layouts, width), np.int64)
    count = np.zeros(n_layouts, np.int64)
    goals = np.zeros((n_layouts, width), np.int64)
    first = np.zeros((n_layouts, width), np.int64)
    reach = np.zeros((n_layouts, width), np.int64)
    for b in range(n_layouts):
        # the goal face's cells grouped by label, C order within a label (a counting sort:
        # offsets[label] .. offsets[label + 1])
        top = -1
        for c in range(width):
            top = max(top, goal_faces[b, c])
        offsets = np.zeros(top + 2, np.int64)
        for c in range(width):
            if goal_faces[b, c] >= 0:
                offsets[goal_faces[b, c] + 1] += 1
        for label in range(top + 1):
            offsets[label + 1] += offsets[label]
        fill = offsets.copy()
        for c in range(width):
            label = goal_faces[b, c]
            if label >= 0:
                goals[b, fill[label]] = c
                fill[label] += 1
        k = 0
        for c in range(width):
            label = start_faces[b, c]
            if label < 0:
                continue
            free[b, k] = c
            if label <= top:
                first[b, k], reach[b, k] = offsets[label], offsets[label + 1] - offsets[label]
            k += 1
        count[b] = k
    return free, count, goals, first, reach


class Endpoints:
    """:func:`draw_endpoints` for many layouts, their candidate cells found in one compiled
    call (a batched env draws hundreds of layouts a fill; a kept layout draws again from
    the same table).

    ``labels`` is int ``(B, nx, ny, nz)``, each layout's :func:`components`;
    :meth:`draw` ``(b, ...)`` is ``draw_endpoints(labels[b], ...)``, draw for draw.
    """

    def __init__(self, labels: np.ndarray, cfg: LayoutConfig) -> None:
        n = round(cfg.side / cfg.delta)
        labels = np.asarray(labels, dtype=np.int64)
        self.width = labels.shape[3]
        faces = labels.reshape(len(labels), labels.shape[1], -1)
        self._tables = _endpoint_tables(
            np.ascontiguousarray(faces[:, 0]), np.ascontiguousarray(faces[:, n])
        )
        self.delta, self.side = cfg.delta, cfg.side

    def draw(
        self, b: int, rng: np.random.Generator
    ) -> tuple[tuple[float, float, float], tuple[float, float, float]] | None:
        """Layout ``b``'s start and goal (m), or None (see :func:`draw_endpoints`)."""
        free, count, goals, first, reach = self._tables
        n_free = int(count[b])
        if n_free == 0:
            return None
        i = int(rng.integers(n_free))
        n_goals = int(reach[b, i])
        if n_goals == 0:
            return None
        sy, sz = divmod(int(free[b, i]), self.width)
        gy, gz = divmod(int(goals[b, first[b, i] + int(rng.integers(n_goals))]), self.width)
        d = self.delta
        start = (0.0, round(sy * d, 9), round(sz * d, 9))
        goal = (self.side, round(gy * d, 9), round(gz * d, 9))
        return start, goal


def draw_endpoints(
    labels: np.ndarray, cfg: LayoutConfig, rng: np.random.Generator
) -> tuple[tuple[float, float, float], tuple[float, float, float]] | None:
    """A random solvable start and goal (m) on a layout's lattice, or None if it has none.

    ``labels`` is :func:`components` of the layout. The start is uniform over the free
    waypoints of the face x = 0 (in C order), the goal uniform over the waypoints of x =
    lambda in the start's component (in C order): one ``rng.integers`` draw each. None when
    the start face has no free waypoint or the drawn start reaches no goal (the layout is
    then redrawn).
    """
    return Endpoints(np.asarray(labels)[None], cfg).draw(0, rng)


def random_layout(
    layout: Layout | str,
    rng: np.random.Generator,
    cfg: LayoutConfig = LayoutConfig(),
    *,
    world: World | None = None,
) -> tuple[Scene, np.ndarray]:
    """:func:`random_scene` and the :func:`components` labels of its lattice.

    The labels let a caller draw further endpoints on the same obstacles
    (:func:`draw_endpoints`) without recomputing them.
    """
    layout = Layout(layout)
    lam = cfg.side
    centre = (0.0, lam / 2, lam / 2)
    for _ in range(cfg.max_tries):
        obstacles = tuple(draw_obstacles(layout, cfg, rng))
        scene = Scene(
            (lam,) * 3,
            cfg.delta,
            centre,
            (lam, lam / 2, lam / 2),
            obstacles,
            cfg.robot_radius,
            name=layout.value,
        )
        if world is None:
            world = World(scene)
        else:
            world.set_obstacles(scene)
        labels = components(world)
        endpoints = draw_endpoints(labels, cfg, rng)
        if endpoints is None:
            continue
        scene = scene.with_endpoints(*endpoints)
        world.set_obstacles(scene)
        return scene, labels
    raise LayoutError(f"no solvable {layout.value} layout in {cfg.max_tries} tries")


def random_scene(
    layout: Layout | str,
    rng: np.random.Generator,
    cfg: LayoutConfig = LayoutConfig(),
    *,
    world: World | None = None,
) -> Scene:
    """Draw a solvable scene; ``world``, if given, is left holding it.

    Obstacles from :func:`draw_obstacles`, start and goal from :func:`draw_endpoints`;
    a layout without endpoints is redrawn. Raises :class:`LayoutError` when
    ``cfg.max_tries`` layouts all fail.
    """
    return random_layout(layout, rng, cfg, world=world)[0]


def describe(scene: Scene, world: World) -> list[str]:
    """Human-readable summary lines: obstacles, lattice occupancy, solvability."""
    occupancy = world.occupancy()
    labels = components(world)
    si, gi = world.lattice.index(scene.start), world.lattice.index(scene.goal)
    connected = labels[tuple(si)] >= 0 and labels[tuple(si)] == labels[tuple(gi)]
    lines = [
        f"scene {scene.name or '(unnamed)'}  sha256 {scene.digest()[:12]}",
        f"workspace {list(scene.workspace)} m, lattice delta {scene.delta} m "
        f"-> {'x'.join(map(str, world.lattice.shape))} = {world.lattice.size} points",
        f"robot radius {scene.robot_radius} m; start {list(scene.start)}  goal {list(scene.goal)}",
        f"obstacles: {len(scene.obstacles)}",
    ]
    for i, o in enumerate(scene.obstacles):
        if isinstance(o, Box):
            lines.append(
                f"  [{i}] box      centre {np.round(o.center, 3).tolist()} size {list(o.size)}"
            )
        else:
            lines.append(
                f"  [{i}] cylinder centre {np.round(o.center, 3).tolist()} "
                f"radius {o.radius:.3f} height {o.height:.3f}"
            )
    lines += [
        f"occupied lattice points: {int(occupancy.sum())} "
        f"(free fraction {1 - occupancy.mean():.3f})",
        f"components of the free lattice (thesis moves): {int(labels.max()) + 1}",
        f"solvable (start and goal connected): {'yes' if connected else 'NO'}",
    ]
    return lines
