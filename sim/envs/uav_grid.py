"""``mjpath/UavGrid-D1-v0`` .. ``UavGrid-D4-v0``: the thesis' UAV waypoint task (experiment D).

A point-mass UAV (a sphere of radius ``robot_radius``) moves on a waypoint lattice of
step ``delta`` inside the cube ``[0, lambda]^3`` among obstacles, one lattice step per
action, from a start on the face x = 0 to a goal on the face x = lambda (thesis
section 3.4, figure 3.5). Every collision question is answered by MuJoCo through
:class:`sim.world.World`; layouts come from :func:`sim.layouts.random_scene`.

Presets (thesis table 3.6; ids registered in :mod:`sim.envs`):

=========  ==============================  ======  ======  ==============================  =====
preset     id                              lambda  delta   obstacles                       steps
=========  ==============================  ======  ======  ==============================  =====
D1         mjpath/UavGrid-D1-v0            0.5     0.125   none                            100
D2         mjpath/UavGrid-D2-v0            2.0     0.1     none                            300
D3         mjpath/UavGrid-D3-v0            3.0     0.1     one 1.5 m cube                  300
D4         mjpath/UavGrid-D4-v0            3.0     0.5     two cylinders, height lambda    300
D4T1       mjpath/UavGrid-D4T1-v0          3.0     0.1     two cylinders (training T1)     300
=========  ==============================  ======  ======  ==============================  =====

D4's default is the thesis' training T2 (delta 0.5, table 3.12); T1 (delta 0.1) is
its own id, or ``gymnasium.make("mjpath/UavGrid-D4-v0", delta=0.1)``.

Actions (``Discrete(6)``, thesis table 3.7, :class:`sim.lattice.Move`):

==  ========  ==================
id  name      waypoint change
==  ========  ==================
0   up        z + delta
1   down      z - delta
2   left      y + delta
3   right     y - delta
4   forward   x + delta
5   backward  x - delta
==  ========  ==================

Observation, ``obs_mode="thesis"`` (default; ``Box``, float32, metres) -- the thesis
tables 3.7 (D1, D2), 3.10 (D3) and 3.11 (D4), in their order:

=====  ==========================  ===============================================  ============
index  D1 / D2 (6)                 D3 (12)                                          D4 (12)
=====  ==========================  ===============================================  ============
0-2    agent a_x, a_y, a_z         same                                             same
3-5    goal g_x, g_y, g_z          same                                             same
6-8                                low corner O_i (x, y, z), in [0, lambda - e]     O_1x, O_1y, d_O1
9-11                               high corner O_f (x, y, z), in [e, lambda]        O_2x, O_2y, d_O2
=====  ==========================  ===============================================  ============

Positions lie in [0, lambda] (table 3.7 pins g_x = lambda, which the drawn goals
keep; the space says [0, lambda] because gymnasium rejects zero-width bounds and
``options["scene"]`` may put the goal elsewhere); cylinder centres in [Theta, lambda - Theta]; the edge
distance d_O = sqrt((a_x - O_x)^2 + (a_y - O_y)^2) - Theta (m). Table 3.11 bounds
d_O by [Theta, sqrt(2) (lambda - Theta)], which its own formula contradicts; the
space uses the reachable range [0, sqrt(2) (lambda - Theta) - Theta]. With
``n_cylinders`` other than 2, D4 has 6 + 3 n entries.

``obs_mode="relative"``: the same entries from the agent's point of view, divided by
lambda: ``a / lambda`` (3), ``(g - a) / lambda`` (3), then D3 ``(O_i - a) / lambda``,
``(O_f - a) / lambda``, or per cylinder ``(O_xy - a_xy) / lambda`` (2) and
``d_O / lambda`` (1). ``obs_mode="sensor"``: see :mod:`sim.envs.uav_sensor`.

``observe_blocked=True`` (thesis and relative modes) appends a bump sensor: six
entries in action order, 1.0 where that action's move would be refused right now
(the swept segment hits an obstacle or leaves the workspace), else 0.0 -- the
same edge-table lookup the step rule makes (in ``mode="dynamic"`` too, where it
is the kinematic prediction of the flight).

Reward, ``reward_mode="thesis"`` (eq. 3.4), with d the distance (m) to the goal
after the action: ``10`` if d <= sigma, else ``-1 - d / 10``. Weights are arguments
(``goal_reward``, ``step_penalty``, ``distance_weight``). ``reward_mode="progress"``
(potential-based, Phi = -d / delta): ``(d_prev - d) / delta`` (in [-1, 1] per move)
``- progress_step_cost`` ``- collision_penalty`` on an obstacle collision, plus
``goal_reward`` at the goal. The terms are in ``info`` as ``reward_step``,
``reward_distance``, ``reward_progress``, ``reward_collision``, ``reward_goal``
(zero where unused) and sum to the reward.

Step rule (``mode="kinematic"``, default): the UAV jumps to the next waypoint if
the target is inside the lattice and the sphere swept along the segment is free
(``World.segment_free``; the lattice's edge table ``World.edges_free`` caches the same
MuJoCo answers, and the undirected edge set is the one :mod:`sim.layouts` uses to
guarantee solvability). Otherwise the move is refused: the UAV stays, the step is
charged, ``info["collision"]`` is True for an obstacle (counted in
``info["collisions"]``) and ``info["out_of_bounds"]`` for the workspace wall.
``mode="dynamic"``: a PD controller on the ``fx, fy, fz`` motors (gravity fed
forward) flies to the waypoint for ``flight_time`` s with ``mj_step``; any contact
of the UAV geom is a collision, and then the UAV is put back at rest at the
waypoint it left. The observation keeps the waypoint; ``info["position"]`` is the
flown one. ``vehicle="quadrotor"`` (dynamic mode only) flies each move with the
rotor-level quadrotor instead (:mod:`sim.envs.uav_grid_quadrotor`: a min-snap hop
and SE(3) control for at least ``flight_time``; a contact refuses the move); give it
``robot_radius=0.065``, the quadrotor's own, so the lattice is checked for it.

Start distribution: ``reset(options={"scene": Scene})`` uses that scene (same
lambda, delta and robot radius; start and goal free waypoints; obstacles that fit
the observation); otherwise each ``reset`` draws a new solvable layout from
``self.np_random``: obstacles uniform (D3 cube corner in [0, lambda - e]^3, D4
centres in [Theta, lambda - Theta]^2), start uniform over the free waypoints of
x = 0, goal uniform over the waypoints of x = lambda joined to the start.

Layout reuse, ``layout_episodes=k`` (default 1: the above on every reset), a
training-speed option: drawing and checking a layout is most of a reset's cost.
With k > 1, a reset without ``seed`` (and without ``options["scene"]``) keeps the
current obstacles while they have served fewer than k episodes in a row and draws
only a new start and goal from ``self.np_random`` by the same rule
(:func:`sim.layouts.draw_endpoints`; a new layout if the drawn start reaches no
goal); the k-th such episode is followed by a new layout. A reset with ``seed``
always draws a new layout, so seeded episodes are the same for every k; a scene
given in ``options`` counts as an episode of its obstacles. Evaluation
(:mod:`learning.evaluate`) seeds every trial, so k does not change it.

Episode end: terminated when d <= sigma (``info["is_success"]``); truncated after
``max_steps`` actions. ``info`` on every step: ``distance`` (m), ``collision``,
``out_of_bounds``, ``collisions``, ``path_length`` (m flown so far),
``is_success`` and the reward terms; on the last step of an episode also
``optimal_steps`` and ``optimal_length`` (m): the shortest path on the same lattice
under the same step rule (breadth-first search, exact), computed once per episode
and also available as :meth:`UavGridEnv.optimal_steps`.

Arguments: every field of :class:`UavGridConfig` as a keyword (overriding the
preset; e.g. ``layout_episodes``, an integer >= 1), plus ``preset`` and
``render_mode`` (None or ``"rgb_array"``).
Choices where the thesis is silent: Theta = 0.3 m, robot radius 0.05 m,
sigma = delta / 2 (the goal waypoint itself: waypoints are delta apart).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from enum import StrEnum
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np

from sim.envs._common import RenderHook
from sim.lattice import THESIS_MOVES
from sim.layouts import Layout, LayoutConfig, components, draw_endpoints, random_layout
from sim.mjutil import raise_on_warnings
from sim.planning import forward_edges, lattice_steps
from sim.scene import Scene
from sim.world import World, check_scene


class ObsMode(StrEnum):
    THESIS = "thesis"
    RELATIVE = "relative"
    SENSOR = "sensor"


class RewardMode(StrEnum):
    THESIS = "thesis"
    PROGRESS = "progress"


class StepMode(StrEnum):
    KINEMATIC = "kinematic"
    DYNAMIC = "dynamic"


@dataclass(frozen=True)
class UavGridConfig:
    """Every parameter of the UAV task (lengths m, times s).

    Attributes:
        side: workspace edge lambda.
        delta: waypoint lattice step; must divide ``side``.
        layout: obstacle layout (:class:`sim.layouts.Layout`).
        cube_edge: D3 cube edge e (thesis: 1.5).
        cylinder_radius: D4 cylinder radius Theta (thesis: not given; 0.3).
        n_cylinders: D4 cylinder count (thesis: 2).
        density: clutter layouts: obstacle volume / workspace volume.
        robot_radius: UAV sphere radius (thesis: not given; 0.05).
        sigma: success tolerance on the goal distance; None = delta / 2.
        max_steps: actions per episode before truncation (thesis: 100 D1, 300 D2-D4).
        goal_reward: reward at the goal (eq. 3.4: 10).
        step_penalty: per-step penalty away from the goal (eq. 3.4: 1).
        distance_weight: weight of the distance penalty (eq. 3.4: 1/10).
        obs_mode: ``thesis``, ``relative`` or ``sensor``.
        reward_mode: ``thesis`` or ``progress``.
        progress_step_cost: ``progress`` mode: cost of every step.
        collision_penalty: ``progress`` mode: extra cost of an obstacle collision.
        mode: ``kinematic`` or ``dynamic``.
        flight_time: ``dynamic`` mode: seconds flown per action.
        kp: ``dynamic`` mode: PD stiffness (N/m); damping is critical for the UAV mass.
        vehicle: ``dynamic`` mode: ``point`` (the PD above) or ``quadrotor``.
        ray_range: ``sensor`` mode: rangefinder range.
        observe_blocked: append the six refused-move flags to the observation.
        max_tries: layouts drawn per reset before giving up (:class:`LayoutError`).
        layout_episodes: episodes one drawn layout serves (a training-speed option;
            1 = a new layout every reset). Unseeded resets keep the obstacles for up
            to this many episodes and draw only a new start and goal.
    """

    side: float = 3.0
    delta: float = 0.5
    layout: Layout = Layout.D4
    cube_edge: float = 1.5
    cylinder_radius: float = 0.3
    n_cylinders: int = 2
    density: float = 0.1
    robot_radius: float = 0.05
    sigma: float | None = None
    max_steps: int = 300
    goal_reward: float = 10.0
    step_penalty: float = 1.0
    distance_weight: float = 0.1
    obs_mode: ObsMode = ObsMode.THESIS
    reward_mode: RewardMode = RewardMode.THESIS
    progress_step_cost: float = 0.01
    collision_penalty: float = 0.1
    mode: StepMode = StepMode.KINEMATIC
    flight_time: float = 1.0
    kp: float = 30.0
    vehicle: str = "point"
    ray_range: float = 1.0
    observe_blocked: bool = False
    max_tries: int = 200
    layout_episodes: int = 1

    def __post_init__(self) -> None:
        for name, enum in (
            ("layout", Layout),
            ("obs_mode", ObsMode),
            ("reward_mode", RewardMode),
            ("mode", StepMode),
        ):
            try:
                object.__setattr__(self, name, enum(getattr(self, name)))
            except ValueError:
                choices = [e.value for e in enum]
                raise ValueError(
                    f"{name}: expected one of {choices}, got {getattr(self, name)!r}"
                ) from None
        for name in ("side", "delta", "robot_radius", "flight_time", "kp", "ray_range"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        if self.max_steps < 1:
            raise ValueError(f"max_steps: must be >= 1, got {self.max_steps}")
        if self.vehicle not in ("point", "quadrotor"):
            raise ValueError(f"vehicle: expected 'point' or 'quadrotor', got {self.vehicle!r}")
        if self.vehicle == "quadrotor" and self.mode is not StepMode.DYNAMIC:
            raise ValueError("vehicle: 'quadrotor' flies moves only in mode='dynamic'")
        episodes = self.layout_episodes
        if isinstance(episodes, bool) or not isinstance(episodes, int | np.integer) or episodes < 1:
            raise ValueError(f"layout_episodes: must be an integer >= 1, got {episodes!r}")
        if self.sigma is not None and not self.sigma >= 0:
            raise ValueError(f"sigma: must be >= 0, got {self.sigma}")
        if self.layout is Layout.CLUTTER and self.obs_mode is not ObsMode.SENSOR:
            raise ValueError(
                "obs_mode: the clutter layout has a varying obstacle count; "
                "only obs_mode='sensor' describes it"
            )
        if self.observe_blocked and self.obs_mode is ObsMode.SENSOR:
            raise ValueError("observe_blocked: only for obs_mode 'thesis' or 'relative'")

    @property
    def tolerance(self) -> float:
        """sigma (m): the given one, or delta / 2."""
        return self.delta / 2 if self.sigma is None else self.sigma

    def layout_config(self) -> LayoutConfig:
        return LayoutConfig(
            side=self.side,
            delta=self.delta,
            robot_radius=self.robot_radius,
            cube_edge=self.cube_edge,
            cylinder_radius=self.cylinder_radius,
            n_cylinders=self.n_cylinders,
            density=self.density,
            max_tries=self.max_tries,
        )


PRESETS: dict[str, UavGridConfig] = {
    "D1": UavGridConfig(side=0.5, delta=0.125, layout=Layout.EMPTY, max_steps=100),
    "D2": UavGridConfig(side=2.0, delta=0.1, layout=Layout.EMPTY),
    "D3": UavGridConfig(side=3.0, delta=0.1, layout=Layout.D3),
    "D4": UavGridConfig(side=3.0, delta=0.5, layout=Layout.D4),
    "D4T1": UavGridConfig(side=3.0, delta=0.1, layout=Layout.D4),
    "SENSOR": UavGridConfig(
        side=3.0, delta=0.2, layout=Layout.CLUTTER, obs_mode=ObsMode.SENSOR, density=0.1
    ),
}

# action -> (axis, sign, column of the +axis edge table); edge columns are +z, +y, +x
_ACTIONS = tuple(
    (int(np.flatnonzero(m)[0]), int(m.sum()), 2 - int(np.flatnonzero(m)[0])) for m in THESIS_MOVES
)


def blocked_table(plus: np.ndarray) -> np.ndarray:
    """Refused-move flags of every waypoint, float32 ``(nx, ny, nz, 6)`` in action order.

    ``plus`` is the forward edge table (:func:`sim.planning.forward_edges`); a move off
    the lattice is refused too.
    """
    free = np.zeros((*plus.shape[:3], 6), bool)
    for action, (axis, sign, column) in enumerate(_ACTIONS):
        edge = plus[..., column]
        low = [slice(None)] * 3
        high = [slice(None)] * 3
        low[axis], high[axis] = slice(0, -1), slice(1, None)
        # a +axis move from i is edge[i]; a -axis move from i is edge[i - e_axis]
        target = tuple(low) if sign > 0 else tuple(high)
        free[(*target, action)] = edge[tuple(low)]
    return (~free).astype(np.float32)


class UavGridTask:
    """The task state on a :class:`World`: layout, waypoint index, goal, edge table.

    Args:
        config: the task parameters.

    Kinematic moves are index arithmetic plus one lookup in the cached edge table
    of the current layout; nothing is recomputed per step.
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
        mass = float(self.world.model.body("uav").subtreemass[0])
        self._hover = mass * -float(self.world.model.opt.gravity[2])
        self._kd = 2.0 * math.sqrt(config.kp * mass)
        self._n_substeps = max(1, round(config.flight_time / self.world.model.opt.timestep))
        model = self.world.model
        self._uav_geom = model.geom("uav_collision").id
        self._qadr = tuple(int(model.joint(n).qposadr[0]) for n in ("x", "y", "z"))
        self._dadr = tuple(int(model.joint(n).dofadr[0]) for n in ("x", "y", "z"))
        self._act = tuple(model.actuator(n).id for n in ("fx", "fy", "fz"))
        self._hop = None
        if config.vehicle == "quadrotor":
            from sim.envs.uav_grid_quadrotor import QuadrotorHop

            self._hop = QuadrotorHop(self.world, config.flight_time)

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
        if scene is None and not new_layout and 0 < self.layout_uses < self.config.layout_episodes:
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
        self._optimal: int | None = None
        if self._hop is not None:
            self._hop.reset(self.scene, self.scene.start)
        elif self.config.mode is StepMode.DYNAMIC:
            self.world.reset_physics(self.scene.start)
            self.world.data.ctrl[:] = 0.0
            self.world.data.ctrl[self._act[2]] = self._hover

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

    def blocked(self) -> np.ndarray:
        """1.0 for every action whose move would be refused now (kinematic rule), else 0.0."""
        if self._blocked is None:
            self._blocked = blocked_table(self.plus)
        i, j, k = self.index
        return self._blocked[i, j, k]

    def move(self, action: int) -> tuple[bool, bool]:
        """Apply one thesis action; returns ``(collision, out_of_bounds)``."""
        axis, sign, column = _ACTIONS[action]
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
        elif self._hop is not None:
            d = self.config.delta
            new = list(index)
            new[axis] = target
            free = self._hop.fly(self.position, (d * new[0], d * new[1], d * new[2]))
        else:
            new = list(index)
            new[axis] = target
            free = self._fly(new)
        if not free:
            self.collisions += 1
            return True, False
        index[axis] = target
        self.moves += 1
        return False, False

    def flown_position(self) -> np.ndarray:
        """Dynamic mode: where the vehicle really is (m), ``(3,)``."""
        if self._hop is not None:
            return self._hop.position
        return self.world.data.qpos[list(self._qadr)].copy()

    def _fly(self, target_index: list[int]) -> bool:
        """Fly to a waypoint with the PD; False (and back at rest) on any UAV contact."""
        world, cfg = self.world, self.config
        model, data = world.model, world.data
        qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
        tx, ty, tz = (cfg.delta * i for i in target_index)
        kp, kd, hover, uav = cfg.kp, self._kd, self._hover, self._uav_geom
        (ix, iy, iz), (vx, vy, vz), (ux, uy, uz) = self._qadr, self._dadr, self._act
        for _ in range(self._n_substeps):
            # plain floats: at 500 Hz the PD's numpy overhead would dominate mj_step
            ctrl[ux] = kp * (tx - qpos[ix]) - kd * qvel[vx]
            ctrl[uy] = kp * (ty - qpos[iy]) - kd * qvel[vy]
            ctrl[uz] = kp * (tz - qpos[iz]) - kd * qvel[vz] + hover
            mujoco.mj_step(model, data)
            ncon = data.ncon
            if (
                ncon
                and ((data.contact.geom1[:ncon] == uav) | (data.contact.geom2[:ncon] == uav)).any()
            ):
                world.reset_physics(np.asarray(self.position))
                ctrl[:] = 0.0
                ctrl[uz] = hover
                return False
        raise_on_warnings(data, "UavGrid dynamic step")
        return True

    def optimal_steps(self) -> int:
        """Fewest moves from this episode's start to its goal (computed once)."""
        if self._optimal is None:
            self._optimal = lattice_steps(self.plus, self.start_index, self.goal_index)
        return self._optimal


class UavGridEnv(gym.Env):
    """See the module docstring (the spec)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        preset: str = "D4",
        render_mode: str | None = None,
        config: UavGridConfig | None = None,
        **overrides: Any,
    ) -> None:
        if config is None:
            if preset not in PRESETS:
                raise ValueError(f"preset: expected one of {sorted(PRESETS)}, got {preset!r}")
            config = PRESETS[preset]
        known = {f.name for f in fields(UavGridConfig)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise TypeError(f"unknown UavGrid argument(s) {unknown}; see UavGridConfig")
        self.config = replace(config, **overrides)
        self.task = UavGridTask(self.config)
        self._render = RenderHook(render_mode, camera="three_quarter")
        self.render_mode = render_mode
        self.action_space = gym.spaces.Discrete(6)
        low, high = self._bounds()
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self._sigma = self.config.tolerance
        self._steps = 0

    # -- observation --------------------------------------------------------------
    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.config
        lam = cfg.side
        lo, hi = [0.0] * 6, [lam] * 6
        rel = cfg.obs_mode is ObsMode.RELATIVE
        if rel:
            lo, hi = [0.0, 0.0, 0.0, -lam, -lam, -lam], [lam] * 6
        if cfg.layout is Layout.D3:
            e = cfg.cube_edge
            if rel:
                lo += [-lam] * 3 + [e - lam] * 3
                hi += [lam - e] * 3 + [lam] * 3
            else:
                lo += [0.0] * 3 + [e] * 3
                hi += [lam - e] * 3 + [lam] * 3
        elif cfg.layout is Layout.D4:
            t = cfg.cylinder_radius
            dmax = math.sqrt(2.0) * (lam - t) - t
            for _ in range(cfg.n_cylinders):
                lo += [t - lam, t - lam, 0.0] if rel else [t, t, 0.0]
                hi += [lam - t, lam - t, dmax]
        low, high = np.array(lo), np.array(hi)
        if rel:
            low, high = low / lam, high / lam
        if cfg.observe_blocked:
            low, high = np.concatenate([low, np.zeros(6)]), np.concatenate([high, np.ones(6)])
        return low.astype(np.float32), high.astype(np.float32)

    def _static_obs(self) -> None:
        """Per-episode parts of the observation: goal and obstacle parameters."""
        scene = self.task.scene
        self._goal = scene.goal
        self._boxes = [(b.center, b.half_extents) for b in scene.boxes]
        self._cyls = [(c.center[0], c.center[1], c.radius) for c in scene.cylinders]

    def _obs(self) -> np.ndarray:
        ax, ay, az = a = self.task.position
        gx, gy, gz = self._goal
        if self.config.obs_mode is ObsMode.THESIS:
            out = [ax, ay, az, gx, gy, gz]
            for (cx, cy, cz), (hx, hy, hz) in self._boxes:
                out += [cx - hx, cy - hy, cz - hz, cx + hx, cy + hy, cz + hz]
            for ox, oy, r in self._cyls:
                out += [ox, oy, math.hypot(ax - ox, ay - oy) - r]
            if self.config.observe_blocked:
                out += self.task.blocked().tolist()
            return np.array(out, dtype=np.float32)
        lam = self.config.side
        out = [ax, ay, az, gx - ax, gy - ay, gz - az]
        for (cx, cy, cz), (hx, hy, hz) in self._boxes:
            low, high = (cx - hx, cy - hy, cz - hz), (cx + hx, cy + hy, cz + hz)
            out += [p - q for p, q in zip(low, a, strict=True)]
            out += [p - q for p, q in zip(high, a, strict=True)]
        for ox, oy, r in self._cyls:
            out += [ox - ax, oy - ay, math.hypot(ax - ox, ay - oy) - r]
        # divide in float64, then round once: the bounds are rounded the same way
        obs = np.array(out) / lam
        if self.config.observe_blocked:
            obs = np.concatenate([obs, self.task.blocked()])
        return obs.astype(np.float32)

    # -- gymnasium API ------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        scene = (options or {}).get("scene")
        # a seeded reset is a fresh layout whatever layout_episodes says
        self.task.reset(self.np_random, scene, new_layout=seed is not None)
        self._static_obs()
        self._steps = 0
        self._distance = math.dist(self.task.position, self._goal)
        obs = self._obs()
        if scene is not None and not self.observation_space.contains(obs):
            raise ValueError(
                "options['scene']: its obstacles do not fit this env's observation "
                f"({self.config.layout.value} layout, obs_mode {self.config.obs_mode.value})"
            )
        return obs, {"distance": self._distance, "collisions": 0}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = int(action)
        if not 0 <= a < 6:
            raise ValueError(f"action: expected 0..5, got {action!r}")
        cfg, task = self.config, self.task
        collision, out_of_bounds = task.move(a)
        self._steps += 1
        previous = self._distance
        d = self._distance = math.dist(task.position, self._goal)
        success = d <= self._sigma
        step = distance = progress = crash = goal = 0.0
        if cfg.reward_mode is RewardMode.THESIS:
            if success:
                goal = cfg.goal_reward
            else:
                step = -cfg.step_penalty
                distance = -cfg.distance_weight * d
        else:
            progress = (previous - d) / cfg.delta
            step = -cfg.progress_step_cost
            crash = -cfg.collision_penalty if collision else 0.0
            goal = cfg.goal_reward if success else 0.0
        reward = step + distance + progress + crash + goal
        truncated = not success and self._steps >= cfg.max_steps
        info = {
            "distance": d,
            "collision": collision,
            "out_of_bounds": out_of_bounds,
            "collisions": task.collisions,
            "path_length": task.moves * cfg.delta,
            "is_success": success,
            "reward_step": step,
            "reward_distance": distance,
            "reward_progress": progress,
            "reward_collision": crash,
            "reward_goal": goal,
        }
        if cfg.mode is StepMode.DYNAMIC:
            info["position"] = task.flown_position()
        if success or truncated:
            info["optimal_steps"] = task.optimal_steps()
            info["optimal_length"] = info["optimal_steps"] * cfg.delta
        return self._obs(), reward, success, truncated, info

    def optimal_steps(self) -> int:
        """Shortest path (moves) from this episode's start to its goal; -1 if none."""
        return self.task.optimal_steps()

    def render(self) -> np.ndarray | None:
        world = self.task.world
        if self.config.mode is StepMode.KINEMATIC and self.render_mode is not None:
            world.data.qpos[:3] = self.task.position
            mujoco.mj_forward(world.model, world.data)
        return self._render.frame(world.model, world.data)

    def close(self) -> None:
        self._render.close()
        super().close()
