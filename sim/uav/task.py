"""The UAV waypoint task's rules (thesis experiment D), shared by every adapter.

This module is the *Task* of dm_control's Physics / Task / Environment split: the
step rule (kinematic lattice moves, or a flight through
:class:`sim.uav.control.UavController` in ``mode="dynamic"``), the reward and the
episode end; its configuration is :mod:`sim.uav.config`. :class:`sim.envs.uav_grid.UavGridEnv` (gymnasium) and
:mod:`sim.suite` (dm_control) are thin adapters over :class:`UavGridTask`; the
observation vectors are :mod:`sim.uav.obs`. The spec a user reads is the
docstring of :class:`sim.envs.uav_grid.UavGridEnv`.

Every collision question is answered by MuJoCo through :class:`sim.core.world.World`;
layouts come from :func:`sim.core.layouts.random_layout`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

from sim.core import lattice_graph
from sim.core.lattice import THESIS_MOVES
from sim.core.layouts import Layout, components, draw_endpoints, random_layout
from sim.core.mjutil import raise_on_warnings
from sim.core.scene import Scene
from sim.core.world import World, check_scene
from sim.uav.config import ObsMode, RewardMode, StepMode, UavGridConfig
from sim.uav.control import Trajectory, UavControlConfig, UavController
from sim.uav.planning import forward_edges

#: action -> (axis, sign, column of the +axis edge table); edge columns are +z, +y, +x
ACTION_AXES: tuple[tuple[int, int, int], ...] = tuple(
    (int(np.flatnonzero(m)[0]), int(m.sum()), 2 - int(np.flatnonzero(m)[0])) for m in THESIS_MOVES
)


def blocked_table(plus: np.ndarray) -> np.ndarray:
    """Refused-move flags of every waypoint, float32 ``(nx, ny, nz, 6)`` in action order.

    ``plus`` is the forward edge table (:func:`sim.uav.planning.forward_edges`), or a
    stack of them ``(..., nx, ny, nz, 3)`` (then ``(..., nx, ny, nz, 6)``); a move off
    the lattice is refused too.
    """
    free = np.zeros((*plus.shape[:-1], 6), bool)
    lead = (slice(None),) * (plus.ndim - 4)
    for action, (axis, sign, column) in enumerate(ACTION_AXES):
        edge = plus[..., column]
        low = [slice(None)] * 3
        high = [slice(None)] * 3
        low[axis], high[axis] = slice(0, -1), slice(1, None)
        # a +axis move from i is edge[i]; a -axis move from i is edge[i - e_axis]
        target = (*lead, *low) if sign > 0 else (*lead, *high)
        free[(*target, action)] = edge[(*lead, *low)]
    return (~free).astype(np.float32)


def keeps_layout(layout_uses: int, layout_episodes: int, *, new_layout: bool) -> bool:
    """Does a reset without a scene keep the current obstacles (``layout_episodes``)?

    Only while they have served fewer than ``layout_episodes`` episodes, never before the
    first layout (``layout_uses`` 0) and never when a new one is asked for (a seeded reset).
    """
    return not new_layout and 0 < layout_uses < layout_episodes


#: The names of the reward terms, in the order :func:`reward_terms` returns them.
REWARD_TERMS = ("step", "distance", "progress", "collision", "goal")


def reward_terms(
    config: UavGridConfig, previous: float, distance: float, success: bool, collision: bool
) -> tuple[float, float, float, float, float]:
    """Eq. 3.4 (``reward_mode="thesis"``) or the potential-based ``progress`` reward.

    ``previous`` and ``distance`` are the goal distances (m) before and after the
    action. Returns the terms in :data:`REWARD_TERMS` order (a plain tuple: this runs
    on every training step); the reward is their sum, in that order.
    """
    if config.reward_mode is RewardMode.THESIS:
        if success:
            return (0.0, 0.0, 0.0, 0.0, config.goal_reward)
        return (-config.step_penalty, -config.distance_weight * distance, 0.0, 0.0, 0.0)
    return (
        -config.progress_step_cost,
        0.0,
        (previous - distance) / config.delta,
        -config.collision_penalty if collision else 0.0,
        config.goal_reward if success else 0.0,
    )


class UavStep(NamedTuple):
    """What one action did: the outcome of :meth:`UavGridTask.step`.

    Attributes:
        collision: the move was refused by an obstacle (kinematic: the swept segment
            is not free; dynamic: a UAV contact during the flight).
        out_of_bounds: the move was refused by the workspace wall.
        distance: goal distance (m) after the action.
        success: ``distance <= sigma`` (the episode terminates).
        truncated: not ``success`` and ``max_steps`` actions taken.
        reward: the sum of ``terms``.
        terms: the reward terms in :data:`REWARD_TERMS` order.
    """

    collision: bool
    out_of_bounds: bool
    distance: float
    success: bool
    truncated: bool
    reward: float
    terms: tuple[float, float, float, float, float]


class UavGridTask:
    """The task state on a :class:`World`: layout, waypoint index, goal, edge table.

    Args:
        config: the task parameters.

    Kinematic moves are index arithmetic plus one lookup in the cached edge table
    of the current layout; nothing is recomputed per step. ``world.model`` and
    ``world.data`` are the physics a dm_control adapter wraps (:mod:`sim.suite`).
    """

    def __init__(self, config: UavGridConfig) -> None:
        self.config = config
        self.layout_config = config.layout_config()
        lam = config.side
        empty = Scene((lam,) * 3, config.delta, (0.0, lam / 2, lam / 2), (lam, lam / 2, lam / 2))
        capacity = {
            Layout.EMPTY: (0, 0),
            Layout.D3: (1, 0),
            Layout.D4: (0, config.n_cylinders),
            Layout.CLUTTER: (32, 32),
        }[config.layout]
        self.world = World(empty, batch=128, capacity=capacity)
        self.shape = self.world.lattice.shape
        self._strides = (self.shape[1] * self.shape[2], self.shape[2], 1)
        self.scene = empty
        self.layout_uses = 0  # episodes the current obstacles have served (0: none drawn yet)
        self._labels: np.ndarray | None = None  # their components(), once known
        self.sigma = config.tolerance
        self.steps = 0
        self.distance = math.nan
        model = self.world.model
        mass = float(model.body("uav").subtreemass[0])
        # the PD the dynamic mode has always flown: kp from the config, damping
        # critical for the UAV mass, no speed limit (a one-step reference is not a
        # trajectory to pace), forces clipped only by the motors' ctrlrange
        self.control = UavControlConfig(
            kp=config.kp,
            kd=2.0 * math.sqrt(config.kp * mass),
            speed_limit=math.inf,
            max_force=math.inf,
        )
        self._n_substeps = max(1, round(config.flight_time / model.opt.timestep))
        self._hop = None  # the quadrotor's move, when it flies (sim.uav.quadrotor_move)
        if config.vehicle == "quadrotor":
            from sim.uav.quadrotor_move import QuadrotorHop

            self._hop = QuadrotorHop(self.world, config.flight_time)
        self._uav_geom = model.geom("uav_collision").id
        self.qpos_adr = tuple(int(model.joint(n).qposadr[0]) for n in ("x", "y", "z"))
        self.qvel_adr = tuple(int(model.joint(n).dofadr[0]) for n in ("x", "y", "z"))
        self._fz = model.actuator("fz").id
        self._hover = mass * -float(model.opt.gravity[2])

    def reset(
        self, rng: np.random.Generator, scene: Scene | None = None, *, new_layout: bool = False
    ) -> None:
        """Start an episode on ``scene``, or on random endpoints; UAV to the start.

        Without ``scene``, the current obstacles are kept and only a new start and goal
        drawn from ``rng`` while they have served fewer than ``config.layout_episodes``
        episodes (never when ``new_layout``, and never when the drawn start reaches no
        goal); otherwise a new solvable layout, start and goal are drawn.
        """
        endpoints = None
        if scene is None and keeps_layout(
            self.layout_uses, self.config.layout_episodes, new_layout=new_layout
        ):
            if self._labels is None:  # obstacles that came from options["scene"]
                self._labels = components(self.world)
            endpoints = draw_endpoints(self._labels, self.layout_config, rng)
        if endpoints is not None:
            # same obstacles: set_obstacles keeps the World's caches, and the edge and
            # blocked tables below depend on the obstacles only
            self.scene = self.scene.with_endpoints(*endpoints)
            self.world.set_obstacles(self.scene)
            self.layout_uses += 1
        else:
            if scene is None:
                self.scene, self._labels = random_layout(
                    self.config.layout, rng, self.layout_config, world=self.world
                )
                self.layout_uses = 1
            else:
                same = scene.obstacles == self.scene.obstacles
                self.scene = self._check_scene(scene)
                self.layout_uses = self.layout_uses + 1 if same else 1
                if not same:
                    self._labels = None
            # the edge table random_layout just computed (World caches it)
            plus = forward_edges(self.world)
            self.plus = plus
            self._edges = plus.reshape(-1).tobytes()
            self._blocked: np.ndarray | None = None
        d = self.config.delta
        self.index = [round(c / d) for c in self.scene.start]
        self.goal_index = tuple(round(c / d) for c in self.scene.goal)
        self.start_index = tuple(self.index)
        self.collisions = 0
        self.moves = 0
        self.steps = 0
        self.distance = math.dist(self.position, self.scene.goal)
        self._optimal: int | None = None
        if self._hop is not None:
            self._hop.reset(self.scene, self.scene.start)
        elif self.config.mode is StepMode.DYNAMIC:
            self.world.reset_physics(self.scene.start)
            self._hold()

    def _check_scene(self, scene: Scene) -> Scene:
        cfg = self.config
        if (
            tuple(scene.workspace) != (cfg.side,) * 3
            or scene.delta != cfg.delta
            or scene.robot_radius != cfg.robot_radius
        ):
            raise ValueError(
                f"options['scene']: workspace {list(scene.workspace)}, delta {scene.delta}, "
                f"robot radius {scene.robot_radius} do not match this env's lambda {cfg.side}, "
                f"delta {cfg.delta}, robot_radius {cfg.robot_radius}"
            )
        need = {Layout.EMPTY: (0, 0), Layout.D3: (1, 0), Layout.D4: (0, cfg.n_cylinders)}
        counts = (len(scene.boxes), len(scene.cylinders))
        if cfg.obs_mode is not ObsMode.SENSOR and counts != need[cfg.layout]:
            raise ValueError(
                f"options['scene']: {counts[0]} boxes and {counts[1]} cylinders do not fit "
                f"the {cfg.layout.value} layout's observation (needs {need[cfg.layout]})"
            )
        for name in ("start", "goal"):
            point = np.asarray(getattr(scene, name))
            if not np.allclose(self.world.lattice.position(self.world.lattice.index(point)), point):
                raise ValueError(f"options['scene'].{name}: {point.tolist()} is not a waypoint")
        self.world.set_obstacles(scene)
        check_scene(scene, self.world)  # start and goal must be free
        return scene

    @property
    def position(self) -> tuple[float, float, float]:
        """The current waypoint (m)."""
        d = self.config.delta
        i, j, k = self.index
        return (d * i, d * j, d * k)

    def flown_position(self) -> np.ndarray:
        """``(3,)`` the UAV's position (m) in ``world.data`` (the flown one in dynamic mode)."""
        if self._hop is not None:
            return self._hop.position
        return self.world.data.qpos[list(self.qpos_adr)].copy()

    def blocked(self) -> np.ndarray:
        """1.0 for every action whose move would be refused now (kinematic rule), else 0.0."""
        if self._blocked is None:
            self._blocked = blocked_table(self.plus)
        i, j, k = self.index
        return self._blocked[i, j, k]

    def step(self, action: int) -> UavStep:
        """Apply one thesis action (0..5) and score it: the whole rule of one env step."""
        if not 0 <= action < 6:
            raise ValueError(f"action: expected 0..5, got {action!r}")
        collision, out_of_bounds = self.move(action)
        self.steps += 1
        previous = self.distance
        d = self.distance = math.dist(self.position, self.scene.goal)
        success = d <= self.sigma
        truncated = not success and self.steps >= self.config.max_steps
        terms = step, dist, progress, crash, goal = reward_terms(
            self.config, previous, d, success, collision
        )
        reward = step + dist + progress + crash + goal
        return UavStep(collision, out_of_bounds, d, success, truncated, reward, terms)

    def move(self, action: int) -> tuple[bool, bool]:
        """Move by one thesis action (no scoring); returns ``(collision, out_of_bounds)``."""
        axis, sign, column = ACTION_AXES[action]
        index = self.index
        target = index[axis] + sign
        if not 0 <= target < self.shape[axis]:
            return False, True
        i, j, k = index
        flat = i * self._strides[0] + j * self._strides[1] + k
        if sign < 0:
            flat -= self._strides[axis]  # the same segment, seen from its low end
        if self.config.mode is StepMode.KINEMATIC:
            free = self._edges[3 * flat + column]
        else:
            new = list(index)
            new[axis] = target
            if self._hop is not None:
                d = self.config.delta
                free = self._hop.fly(self.position, (d * new[0], d * new[1], d * new[2]))
            else:
                free = self._fly(new)
        if not free:
            self.collisions += 1
            return True, False
        index[axis] = target
        self.moves += 1
        return False, False

    def _hold(self) -> None:
        """Controls that hold the UAV at rest where it is: hover thrust only."""
        ctrl = self.world.data.ctrl
        ctrl[:] = 0.0
        ctrl[self._fz] = self._hover

    def _fly(self, target_index: list[int]) -> bool:
        """Fly to a waypoint for ``flight_time``; False (and back at rest) on any UAV contact.

        The reference is the target waypoint held from the start (a step), tracked
        by :class:`sim.uav.control.UavController` with :attr:`control`.
        """
        world = self.world
        model, data = world.model, world.data
        target = np.array([self.config.delta * i for i in target_index], dtype=np.float64)
        controller = UavController(model, Trajectory.through(target[None], 1.0, 1.0), self.control)
        held = tuple(target.tolist())
        (ax, ay, az), uav = controller.actuator_ids.tolist(), self._uav_geom
        q0, v0 = self.qpos_adr[0], self.qvel_adr[0]
        qpos_of, qvel_of = slice(q0, q0 + 3), slice(v0, v0 + 3)  # x, y, z are consecutive
        ctrl = data.ctrl
        for _ in range(self._n_substeps):
            ctrl[ax], ctrl[ay], ctrl[az] = controller.hold_forces(
                held, data.qpos[qpos_of], data.qvel[qvel_of]
            )
            mujoco.mj_step(model, data)
            ncon = data.ncon
            if (
                ncon
                and ((data.contact.geom1[:ncon] == uav) | (data.contact.geom2[:ncon] == uav)).any()
            ):
                world.reset_physics(np.asarray(self.position))
                self._hold()
                return False
        raise_on_warnings(data, "UavGrid dynamic step")
        return True

    def optimal_steps(self) -> int:
        """Fewest moves from this episode's start to its goal (computed once)."""
        if self._optimal is None:
            self._optimal = lattice_graph.steps(self.plus, self.start_index, self.goal_index)
        return self._optimal
