"""The clutter task's rules: :class:`ClutterTask`, shared by the gymnasium env, its
dm_control twin and the batched form.

One step: the action moves the setpoint one lattice cell (a move that would leave the
lattice keeps it); the vehicle flies toward the (possibly delayed) setpoint for one
control interval under the wind; the rays are read; reward and episode end follow.
The observation (:meth:`ClutterTask.observation`; table in
:class:`sim.envs.uav_clutter.UavClutterEnv`) holds goal, velocity, setpoint error and
ranges only, never an obstacle's coordinates.

Randomness: each :meth:`ClutterTask.reset` takes one generator (the env's
``np_random``), draws one integer from it and spawns three independent streams from
that seed: layout, disturbances (mass, thrust, wind), sensor noise. So the layouts of
a seed are the same whatever the disturbance and noise options, and a seed gives the
same bytes every time.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from sim.clutter.config import ClutterConfig
from sim.clutter.kernels import fill_observation
from sim.clutter.layouts import draw_solvable, task_lattice
from sim.clutter.vehicles import make_vehicle
from sim.core.lattice import THESIS_MOVES
from sim.core.scene import Scene
from sim.core.world import World
from sim.sensing.latency import ActuationDelay
from sim.sensing.rays import RangeSensor, Scan, fan_directions
from sim.sensing.wind import WindProcess, wind_wrench

#: clip bounds of the observation's vector parts (m, m/s); never reached in flight
GOAL_BOUND = 10.0
SPEED_BOUND = 5.0
SETPOINT_BOUND = 2.0


class StepResult(NamedTuple):
    """What one task step produced (the reward terms sum to ``reward``)."""

    reward: float
    terminated: bool
    truncated: bool
    collided: bool
    success: bool
    progress: float
    step_cost: float
    collision: float
    goal: float


class ClutterTask:
    """The clutter task's state and rules (see the module docstring).

    Attributes exposed for baselines (what learning.evaluation.clutter_baselines reads):
        lattice_shape: ``(nx, ny, nz)``; cell: lattice step (m); origin: ``(3,)``
        world centre of cell (0, 0, 0) (m); setpoint_index, goal_index: ``(3,)`` int;
        position: ``(3,)`` vehicle centre (m); max_range (m); last_scan (:class:`Scan`);
        :meth:`edge_free`.
    """

    def __init__(self, config: ClutterConfig) -> None:
        self.cfg = config
        self.lattice = task_lattice(config)
        self.lattice_shape = self.lattice.shape
        self.cell = float(config.cell)
        self.origin = np.asarray(self.lattice.origin, dtype=np.float64)
        self.max_range = float(config.max_range)
        capacity = (config.n_obstacles, config.n_obstacles)
        self.vehicle = make_vehicle(config.vehicle, capacity)
        self.sensor = RangeSensor(
            self.vehicle.model,
            self.vehicle.body_name,
            fan_directions(config.n_azimuth, config.elevations_deg),
            config.max_range,
            config.range_noise,
            config.dropout,
        )
        self.n_rays = self.sensor.n_rays
        self.obs_size = 9 + self.n_rays
        self.wind = WindProcess(config.wind, config.control_dt)
        self.delay = ActuationDelay(config.latency)
        self.world: World | None = None
        self.scene: Scene | None = None
        self.setpoint_index = np.zeros(3, dtype=np.int64)
        self.goal_index = np.zeros(3, dtype=np.int64)
        self.steps = 0
        self.mass_factor = 1.0
        self.thrust_factors = np.ones(4)
        # the latest reading, kept in place; last_scan builds a Scan of it on demand
        self._ranges = np.full(self.n_rays, self.max_range)
        self._hits = np.zeros(self.n_rays, dtype=bool)
        self._dirs = np.zeros((self.n_rays, 3))  # world directions of the last scan
        self._scan_origin = np.zeros(3)
        self._yaw = 0.0  # heading at the last scan (rad)
        self._scan_dirs = self.sensor.directions
        self._distance = 0.0
        # hot-path caches: positions of the setpoint and goal cells (kept equal to
        # lattice.position of their indices), observation bounds, a still-air wrench
        self._setpoint = np.zeros(3)
        self._goal = np.zeros(3)
        self._low, self._high = self.observation_bounds()
        self._still = np.zeros(6)
        self._still.flags.writeable = False
        self._inv_range = 1.0 / self.max_range
        self._shape = tuple(int(n) for n in self.lattice_shape)
        self._rng_dist: np.random.Generator | None = None
        self._rng_sensor: np.random.Generator | None = None

    # -- contract ---------------------------------------------------------------
    @property
    def position(self) -> np.ndarray:
        """Vehicle centre ``(3,)`` (m)."""
        return self.vehicle.position

    @property
    def goal_position(self) -> np.ndarray:
        """Goal ``(3,)`` (m): the centre of cell ``goal_index``."""
        return self._goal.copy()

    @property
    def setpoint(self) -> np.ndarray:
        """Commanded setpoint ``(3,)`` (m): the centre of cell ``setpoint_index``."""
        return self._setpoint.copy()

    def edge_free(self) -> np.ndarray:
        """Privileged truth ``(nx, ny, nz, 6)`` bool, moves in action order.

        True where the move from that cell stays on the lattice and the sphere of
        radius vehicle radius + ``edge_margin`` swept along the segment touches no
        obstacle (MuJoCo collision on :class:`sim.core.world.World`).
        """
        return self.world.edges_free(THESIS_MOVES)

    # -- episode ----------------------------------------------------------------
    def reset(self, rng: np.random.Generator) -> np.ndarray:
        """A new layout, disturbances and the vehicle at rest at the start; the observation."""
        layout_rng = self._streams(rng)
        scene, self.world = draw_solvable(self.cfg, self.vehicle.radius, layout_rng, self.world)
        return self._begin(scene)

    def reset_to(self, scene: Scene, rng: np.random.Generator) -> np.ndarray:
        """Start an episode on a given layout (tests, fixed benchmark layouts).

        ``scene`` must be over the task's workspace and cell, with start and goal on
        lattice points and at most ``n_obstacles`` boxes and as many cylinders; its
        ``robot_radius`` is replaced by the vehicle's plus ``edge_margin``.
        Disturbances and noise are drawn from ``rng`` as in :meth:`reset`.
        """
        self._streams(rng)
        scene = replace(scene, robot_radius=self.vehicle.radius + self.cfg.edge_margin)
        if scene.workspace != tuple(self.cfg.workspace) or scene.delta != self.cfg.cell:
            raise ValueError("scene: workspace and delta must be the task's workspace and cell")
        if self.world is None:
            capacity = (self.cfg.n_obstacles, self.cfg.n_obstacles)
            self.world = World(scene, capacity=capacity)
        else:
            self.world.set_obstacles(scene)
        return self._begin(scene)

    def _streams(self, rng: np.random.Generator) -> np.random.Generator:
        """Spawn the disturbance and sensor streams; returns the layout stream."""
        seed = int(rng.integers(2**63))
        layout_rng, self._rng_dist, self._rng_sensor = (
            np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)
        )
        return layout_rng

    def _begin(self, scene: Scene) -> np.ndarray:
        self.scene = scene
        self.vehicle.place(self.scene)
        self.setpoint_index = self.lattice.index(self.scene.start)
        self.goal_index = self.lattice.index(self.scene.goal)
        self._setpoint = self.lattice.position(self.setpoint_index)
        self._goal = self.lattice.position(self.goal_index)
        cfg = self.cfg
        e = cfg.mass_error
        self.mass_factor = 1.0 + (self._rng_dist.uniform(-e, e) if e > 0 else 0.0)
        e = cfg.thrust_error
        self.thrust_factors = 1.0 + (
            self._rng_dist.uniform(-e, e, size=4) if e > 0 else np.zeros(4)
        )
        self.vehicle.randomize(self.mass_factor, self.thrust_factors, cfg.wind > 0)
        self.wind.reset(self._rng_dist)
        start = self.setpoint
        self.vehicle.reset(start)
        self.delay.reset(start)
        self.steps = 0
        self._distance = float(np.linalg.norm(self._goal - start))
        self._read()
        return self.observation()

    @property
    def last_scan(self) -> Scan:
        """The reading the last observation holds: origin ``(3,)`` (m), world directions
        ``(R, 3)``, distances ``(R,)`` (m, ``max_range`` where no return), hit ``(R,)``."""
        return Scan(
            self._scan_origin.copy(), self._scan_dirs.copy(), self._ranges.copy(), self._hits.copy()
        )

    def _read(self) -> None:
        v = self.vehicle
        a = v.qpos_adr
        self._scan_origin[:] = v.data.qpos[a : a + 3]
        self._yaw = v.yaw  # the observation's frame too (_fill), read once per interval
        self._scan_dirs = self.sensor.read_into(
            v.data, self._scan_origin, self._yaw, self._ranges, self._hits, self._dirs
        )
        self.sensor.corrupt_into(self._ranges, self._hits, self._rng_sensor)

    def move_setpoint(self, action: int) -> np.ndarray:
        """Apply ``action`` to the setpoint index; returns the setpoint to fly (after latency)."""
        a = int(action)
        if not 0 <= a < 6:
            raise ValueError(f"action: must be in 0..5, got {action!r}")
        axis, sign = 2 - a // 2, 1 - 2 * (a % 2)  # 0, 1 -> z; 2, 3 -> y; 4, 5 -> x
        new = int(self.setpoint_index[axis]) + sign
        if 0 <= new < self._shape[axis]:
            index = self.setpoint_index.copy()  # a new array: a caller's old reference stays put
            index[axis] = new
            self.setpoint_index = index
            # the arithmetic of Lattice.position, so the same float
            self._setpoint[axis] = self.origin[axis] + self.lattice.delta * float(new)
        return self.delay.push(self._setpoint)

    def wrench(self) -> np.ndarray:
        """The wind's body wrench ``(6,)`` over this interval (zeros in still air)."""
        if self.cfg.wind == 0:
            return self._still
        return wind_wrench(self.wind.velocity, self.vehicle.drag)

    def step(self, action: int) -> tuple[np.ndarray, StepResult]:
        """One control interval; returns the observation and the :class:`StepResult`."""
        setpoint = self.move_setpoint(action)
        collided = self.vehicle.fly(setpoint, self.wrench(), self.cfg.substeps)
        return self.observation_after(collided)

    def hold(self) -> tuple[np.ndarray, StepResult]:
        """One control interval with the setpoint kept (not an env action: for tests and
        planners that wait for the vehicle to settle)."""
        collided = self.vehicle.fly(
            self.delay.push(self.setpoint), self.wrench(), self.cfg.substeps
        )
        return self.observation_after(collided)

    def observation_after(
        self, collided: bool, out: np.ndarray | None = None
    ) -> tuple[np.ndarray, StepResult]:
        """Everything after the flight: wind advance, rays, reward, episode end.

        The observation is written into ``out`` (a batch's row) when given, else a new array.
        """
        cfg = self.cfg
        self.wind.advance(self._rng_dist)
        self.steps += 1
        self._read()
        obs = np.empty(self.obs_size, dtype=np.float32) if out is None else out
        distance = self._fill(obs)
        success = (not collided) and distance <= cfg.goal_tolerance
        progress = cfg.progress_weight * (self._distance - distance) / self.cell
        self._distance = distance
        collision = -cfg.collision_penalty if collided else 0.0
        goal = cfg.goal_bonus if success else 0.0
        terminated = collided or success
        truncated = (not terminated) and self.steps >= cfg.max_steps
        reward = progress - cfg.step_penalty + collision + goal
        result = StepResult(
            reward, terminated, truncated, collided, success, progress, -cfg.step_penalty,
            collision, goal,
        )  # fmt: skip
        return obs, result

    def observation(self) -> np.ndarray:
        """float32 ``(9 + R,)``: goal, velocity, setpoint error (yaw frame), ranges / max_range."""
        out = np.empty(self.obs_size, dtype=np.float32)
        self._fill(out)
        return out

    def _fill(self, out: np.ndarray) -> float:
        """Write the observation into ``out``; returns the distance to the goal (m)."""
        v = self.vehicle
        return fill_observation(
            v.data.qpos, v.qpos_adr, v.data.qvel, v.dof_adr, self._goal, self._setpoint,
            self._yaw, self._ranges, self._inv_range, self._low, self._high, out,
        )  # fmt: skip

    def observation_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` float32 ``(9 + R,)`` of :meth:`observation`."""
        high = np.concatenate(
            [[GOAL_BOUND] * 3, [SPEED_BOUND] * 3, [SETPOINT_BOUND] * 3, np.ones(self.n_rays)]
        ).astype(np.float32)
        low = -high
        low[9:] = 0.0
        return low, high
