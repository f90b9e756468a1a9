"""The sensing task's classical baselines on a fake task over real MuJoCo scenes.

``FakeClutterTask`` carries the lead's task contract (see
:mod:`learning.evaluation.clutter_baselines`) over a :class:`sim.core.world.World`: scans
are ``mj_multiRay`` on its model, the true edge table is ``World.edges_free`` (swept
capsules, ``mj_collision``). It flies kinematically: the vehicle sits on its setpoint, and a
move the true table refuses is a collision that ends the flight.
"""

from __future__ import annotations

from collections import deque
from types import SimpleNamespace

import numpy as np
import pytest

from learning.evaluation.clutter_baselines import (
    PrivilegedAStar,
    SensePlanAct,
    forward_table,
    scan_fields,
    task_of,
)
from sim.core.lattice import THESIS_MOVES
from sim.core.scene import Box, Cylinder, Scene
from sim.core.world import World
from sim.sensing.occupancy import OccupancyMap
from tests.test_occupancy import mujoco_scan, sphere_directions

RADIUS = 0.05  # the scenes' robot radius, the sense-plan-act inflation


class FakeClutterTask:
    """The task contract over a MuJoCo World, flown kinematically on its lattice."""

    def __init__(
        self, scene: Scene, max_range: float = 0.5, rays: int = 500, record: bool = False
    ) -> None:
        self.record = record  # last_scan as a record with four attributes, not a tuple
        self.world = World(scene)
        lattice = self.world.lattice
        self.lattice = lattice
        self.lattice_shape = lattice.shape
        self.cell = lattice.delta
        self.origin = np.asarray(lattice.origin, np.float64)
        self.setpoint_index = lattice.index(scene.start)
        self.goal_index = lattice.index(scene.goal)
        self.max_range = max_range
        self.directions = sphere_directions(rays)
        self.true_edges = self.world.edges_free(THESIS_MOVES)
        self.collided = False

    @property
    def position(self) -> np.ndarray:
        return self.lattice.position(self.setpoint_index)

    def edge_free(self) -> np.ndarray:
        return self.true_edges.copy()

    @property
    def last_scan(self):
        scan = mujoco_scan(self.world, self.position, self.directions, self.max_range)
        if self.record:
            origin, directions, distances, hit = scan
            return SimpleNamespace(
                origin=origin, directions=directions, distances=distances, hit=hit
            )
        return scan

    def step(self, action: int) -> None:
        if not self.true_edges[(*self.setpoint_index, int(action))]:
            self.collided = True  # the swept move touches an obstacle: contact ends the flight
            return
        self.setpoint_index = self.setpoint_index + THESIS_MOVES[int(action)]


class BlindTask(FakeClutterTask):
    """A task whose true table is off limits: a sensing policy must not need it."""

    def edge_free(self) -> np.ndarray:
        raise AssertionError("a sensing policy read the privileged edge table")


class LyingTask(FakeClutterTask):
    """Reports an empty world: every in-grid move free (flies against the truth)."""

    def edge_free(self) -> np.ndarray:
        return OccupancyMap(self.lattice_shape, self.cell, self.origin).edge_free(0.0)


def env_of(task) -> SimpleNamespace:
    return SimpleNamespace(unwrapped=SimpleNamespace(task=task))


def fly(policy, task, limit: int = 400):
    """Run ``policy`` on ``task`` to the goal, a collision or ``limit`` moves.

    Returns the setpoints visited (start first) and the moves commanded into a cell that a
    map fed with the same scans holds occupied at that moment.
    """
    policy.reset(0, env_of(task), np.zeros((1, 1)), {})
    seen = OccupancyMap(task.lattice_shape, task.cell, task.origin)
    path, into_occupied = [tuple(task.setpoint_index)], []
    while len(path) <= limit and not task.collided:
        if tuple(task.setpoint_index) == tuple(task.goal_index):
            break
        seen.update(*scan_fields(task.last_scan), task.max_range)
        action = int(policy.act(np.zeros((1, 1)), np.array([0]))[0])
        target = tuple(np.add(task.setpoint_index, THESIS_MOVES[action]))
        inside = all(0 <= t < n for t, n in zip(target, task.lattice_shape, strict=True))
        if inside and seen.occupied[target]:
            into_occupied.append(target)
        task.step(action)
        if not task.collided:
            path.append(tuple(task.setpoint_index))
    return path, into_occupied


def bfs_moves(edges: np.ndarray, start: tuple, goal: tuple) -> int:
    """Fewest moves on a 6-move edge table, by a plain queue (independent of the policies)."""
    dist = {start: 0}
    queue = deque([start])
    while queue:
        here = queue.popleft()
        if here == goal:
            return dist[here]
        for k, move in enumerate(THESIS_MOVES):
            there = tuple(int(v) for v in np.add(here, move))
            if edges[(*here, k)] and there not in dist:
                dist[there] = dist[here] + 1
                queue.append(there)
    return -1


def _scene(obstacles, workspace=(1.6, 1.0, 0.4), start=(0.2, 0.2, 0.2), goal=(1.4, 0.2, 0.2)):
    return Scene(workspace, 0.1, start, goal, tuple(obstacles), robot_radius=RADIUS)


#: a wall across the corridor, floor to ceiling, with a gap at y > 0.75 only
WALL = Box(center=(0.8, 0.375, 0.2), size=(0.1, 0.75, 0.4))
CORRIDOR = _scene([WALL])
OPEN = _scene([])
CLUTTER = Scene(
    workspace=(2.0, 2.0, 1.0),
    delta=0.1,
    start=(0.2, 0.5, 0.5),
    goal=(1.8, 1.5, 0.5),
    obstacles=(
        Box(center=(1.23, 0.61, 0.47), size=(0.34, 0.42, 0.56)),
        Box(center=(1.0, 1.2, 0.5), size=(0.16, 0.9, 1.0)),
        Cylinder(center=(0.58, 1.37, 0.5), radius=0.17, height=1.0),
        Cylinder(center=(0.6, 0.6, 0.5), radius=0.12, height=1.0),
    ),
    robot_radius=RADIUS,
)
SCENES = {"corridor": CORRIDOR, "clutter": CLUTTER, "open": OPEN}


def _manhattan(scene: Scene) -> int:
    return round(np.abs(np.subtract(scene.goal, scene.start)).sum() / scene.delta)


# -- the privileged planner ----------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(SCENES))
def test_privileged_astar_reaches_the_goal_in_the_optimal_number_of_moves(name):
    task = FakeClutterTask(SCENES[name])
    optimum = bfs_moves(task.true_edges, tuple(task.setpoint_index), tuple(task.goal_index))
    path, _ = fly(PrivilegedAStar(), task)
    assert not task.collided
    assert path[-1] == tuple(task.goal_index)
    assert len(path) - 1 == optimum > 0


def test_a_blocked_corridor_forces_the_privileged_planner_round_the_wall():
    manhattan = _manhattan(CORRIDOR)
    open_path, _ = fly(PrivilegedAStar(), FakeClutterTask(OPEN))
    assert len(open_path) - 1 == manhattan  # nothing in the way: straight down the corridor
    task = FakeClutterTask(CORRIDOR)
    path, _ = fly(PrivilegedAStar(), task)
    assert path[-1] == tuple(task.goal_index) and not task.collided
    # through the gap: y up to 0.8 m (cell 8, touching the wall's top face is free) and
    # back, 2 * 6 extra moves
    assert len(path) - 1 == manhattan + 12
    crossing = [p for p in path if p[0] == 8]  # the wall's x cell
    assert crossing and all(p[1] >= 8 for p in crossing)


def test_a_planner_on_a_wrong_table_collides_with_the_wall():
    # the fake's collision check bites: planning on an empty world runs into the wall
    task = LyingTask(CORRIDOR)
    path, _ = fly(PrivilegedAStar(), task)
    assert task.collided
    assert len(path) - 1 < _manhattan(CORRIDOR)


# -- sense-plan-act --------------------------------------------------------------------------
@pytest.mark.parametrize("record", [False, True], ids=["tuple scan", "record scan"])
@pytest.mark.parametrize("name", sorted(SCENES))
def test_sense_plan_act_reaches_the_goal_and_never_steps_into_a_seen_obstacle(name, record):
    task = BlindTask(SCENES[name], record=record)
    policy = SensePlanAct(radius=RADIUS)
    path, into_occupied = fly(policy, task)
    assert into_occupied == []
    assert not task.collided
    assert path[-1] == tuple(task.goal_index)
    optimum = bfs_moves(task.true_edges, path[0], path[-1])
    assert len(path) - 1 >= optimum
    assert policy.modes["plan"] == len(path) - 1  # no fallback was needed here
    # the policy's map is the one the scans give
    reference = OccupancyMap(task.lattice_shape, task.cell, task.origin)
    for cell in path[:-1]:
        task.setpoint_index = np.array(cell)
        reference.update(*scan_fields(task.last_scan), task.max_range)
    np.testing.assert_array_equal(policy.maps[0].hits, reference.hits)


@pytest.mark.parametrize("max_range", [0.3, 2.0])
def test_sense_plan_act_discovers_the_wall_and_detours(max_range):
    task = BlindTask(CORRIDOR, max_range=max_range)
    path, into_occupied = fly(SensePlanAct(radius=RADIUS), task)
    assert path[-1] == tuple(task.goal_index) and not task.collided and into_occupied == []
    # inflation closes y = 0.8 m beside the wall's top face: through at 0.9 m, 2 * 7 extra
    assert len(path) - 1 >= _manhattan(CORRIDOR) + 14
    step = np.subtract(path[1], path[0]).tolist()
    if max_range < 0.55:  # the wall is 0.55 m away: unseen, so it sets off straight at it
        assert step == [1, 0, 0]
    else:  # in range: the wall's face is in the map, straight on is no longer a route
        assert step != [1, 0, 0]


def test_a_policy_that_ignores_its_map_is_caught_stepping_into_a_seen_obstacle():
    forward = SimpleNamespace(
        name="forward",
        reset=lambda *args: None,
        act=lambda obs, slots: np.full(len(slots), 4),  # always x+
    )
    task = FakeClutterTask(CORRIDOR)
    _, into_occupied = fly(forward, task)
    assert into_occupied and task.collided


def test_sense_plan_act_escapes_a_cell_its_inflation_blocks():
    # an obstacle seen right beside the setpoint blocks the setpoint's own cell: the first
    # move may still leave it, for a neighbour on a route
    task = BlindTask(_scene([Box(center=(0.2, 0.33, 0.2), size=(0.1, 0.06, 0.1))]))
    policy = SensePlanAct(radius=0.08)
    policy.reset(0, env_of(task), np.zeros((1, 1)), {})
    action = int(policy.act(np.zeros((1, 1)), np.array([0]))[0])
    omap = policy.maps[0]
    here = tuple(task.setpoint_index)
    assert omap.inflated(0.08)[here] and not omap.edge_free(0.08)[here].any()
    target = tuple(np.add(here, THESIS_MOVES[action]))
    assert not omap.inflated(0.08)[target]
    assert policy.modes == {"plan": 1}


# -- the task contract ----------------------------------------------------------------------
def test_an_asymmetric_edge_table_is_refused():
    edges = FakeClutterTask(OPEN).edge_free()
    forward_table(edges, edges.shape[:3])
    edges[3, 2, 1, 4] = False  # x+ from (3, 2, 1) blocked, x- from (4, 2, 1) still free
    with pytest.raises(ValueError, match=r"^edge_free: columns 4 and 5"):
        forward_table(edges, edges.shape[:3])
    with pytest.raises(ValueError, match=r"^edge_free: expected a bool table of shape"):
        forward_table(edges[..., :5], edges.shape[:3])


def test_a_task_missing_a_field_is_named():
    task = SimpleNamespace(lattice_shape=(2, 2, 2), cell=0.1)
    with pytest.raises(ValueError, match=r"^task: missing origin, setpoint_index"):
        task_of(env_of(task))
    with pytest.raises(ValueError, match=r"^radius"):
        SensePlanAct(radius=-0.1)
    with pytest.raises(ValueError, match=r"^last_scan: expected"):
        scan_fields((np.zeros(3), np.zeros((1, 3))))
