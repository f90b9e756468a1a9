"""``mjpath/ArmReach-v0`` and ``ArmReachObstacles-v0``: the thesis' 3-DOF arm (experiment C).

Move the end-effector ``ee`` of the arm in ``models/arm3`` (base yaw, shoulder,
elbow) to a goal by discrete joint increments (table 3.3, eq. 3.3). Geometry is
:class:`sim.arm.ArmWorld` (MuJoCo kinematics and contacts); the joints move
kinematically, no dynamics are stepped. ``ArmReachObstacles-v0`` adds ``n_boxes``
random boxes (3) and shows them in the observation.

Actions (``Discrete(8)``, table 3.3), with increment ``delta`` (rad):

==  ===================  ===========================================
id  name                 joint change (base_yaw, shoulder, elbow)
==  ===================  ===========================================
0   increase joint 1     (+delta, 0, 0)
1   decrease joint 1     (-delta, 0, 0)
2   increase joint 2     (0, +delta, 0)
3   decrease joint 2     (0, -delta, 0)
4   increase joint 3     (0, 0, +delta)
5   decrease joint 3     (0, 0, -delta)
6   increase all joints  (+delta, +delta, +delta)
7   decrease all joints  (-delta, -delta, -delta)
==  ===================  ===========================================

A move that would leave the joint limits (``info["out_of_limits"]``) or put any
arm geom in contact -- with an obstacle, the floor, or the forearm with the base
column (``ArmWorld.collides_arm``; ``info["collision"]``, counted in
``info["collisions"]``) -- is refused: the arm stays. Contacts are checked at
the new configuration only (one step turns a joint by ``delta`` = 0.05 rad).

Observation (``Box``, float32, metres; table 3.3 gives no bounds, the space uses
the arm's reach ``R`` = 0.55 m around the shoulder ``s`` = (0, 0, 0.2)):

=====  ==================================  ====================================
index  name                                range
=====  ==================================  ====================================
0-2    goal g (x, y, z)                    x, y in [-R, R], z in s_z + [-R, R]
3-5    end-effector e (x, y, z)            same
6      distance d = |e - g|                [0, 2 R]
7-12   (Obstacles only) box 1 centre (3),  centre x, y in [-0.5, 0.5], z in
       half extents (3); then box 2, ...   [0, 0.6]; half extents [0.025, 0.075]
then   (``observe_joints=True``) joint     the joint limits
3      angles q (rad)
last   (``observe_offset=True``) goal      [-4, 4]
3      offset (g - e) / (delta R), each
       axis clipped to +-4
=====  ==================================  ====================================

The thesis' observation has no joint angles, and the end-effector position does not
determine them (elbow up or down, yaw flipped over the top), so the effect of a
joint increment is not a function of the thesis observation; ``observe_joints``
appends them (what an arm's encoders read). ``observe_offset`` appends the goal offset
in units of the largest end-effector move of one step, clipped to four steps: near the
goal, where the last one or two moves decide success, the absolute positions (scaled to
the whole reach) resolve the offset too coarsely for a network to tell which move
enters sigma.

Reward (eq. 3.3, ``info["reward_reach"]``): ``+1`` if d_t < sigma (and the episode
terminates, ``info["is_success"]``), else ``-1`` if d_t >= d_{t-1} (a refused move
counts as not closer), else ``0``. ``reward_mode="progress"`` pays instead the
drop in distance in units of the largest end-effector move of one step,
``(d_{t-1} - d_t) / (delta * R)`` (``info["reward_progress"]``), minus 0.01 per step,
minus 1 for a refused move (``info["reward_refused"]``), plus 10 at the goal
(``info["reward_goal"]``); the terms sum to the reward (``reward_reach`` is 0).

Start: the ``home`` configuration (0, 0.6, 1.2) rad every episode (the thesis'
fixed initial configuration). Goal: the ee position of a collision-free joint
configuration uniform within the limits (``ArmWorld.sample_configuration``, i.e.
``ArmWorld.sample_reachable_goal`` keeping the joint angles, in
``info["goal_q"]``), from ``self.np_random``. With sigma = 0.05 m and delta = 0.05
rad some configuration on the start's delta-lattice lies within sigma of every
goal (a half-step error moves the ee by at most ~0.035 m). Obstacles: each box
has edges uniform in [0.05, 0.15] m, centre at a horizontal distance from the
base in [0.15, 0.5] m and height in [half edge, 0.6] m, redrawn until the home
configuration is free; the goal is free of them too, but a collision-free path is
not guaranteed. :meth:`ArmReachEnv.optimal_steps` is the fewest moves from the start
to within sigma of the goal (breadth-first search on the joint lattice, on demand): the
yardstick of path length that A* is for the UAV.

Episode end: terminated at d < sigma; truncated after ``max_steps`` (300).

Arguments: ``delta`` (0.05 rad, training T3 of table 3.5; T1/T2 use 0.01),
``sigma`` (0.05 m; the thesis gives none), ``max_steps``, ``n_boxes`` (0 for
ArmReach-v0), ``observe_joints`` (False), ``observe_offset`` (False), ``reward_mode`` (``"thesis"`` or
``"progress"``), ``render_mode`` (None or ``"rgb_array"``).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np

from sim.arm import ArmConfig, ArmWorld
from sim.arm_lattice import MOVES, lattice_for
from sim.envs._common import RenderHook
from sim.scene import Box

_MOVES = MOVES.astype(np.float64)
_BOX_EDGE = (0.05, 0.15)  # m
_BOX_RADIUS = (0.15, 0.5)  # m, horizontal distance of a box centre from the base axis
_BOX_TOP = 0.6  # m, highest box centre
_OFFSET_CLIP = 4.0  # observe_offset: steps of the largest end-effector move


class ArmReachEnv(gym.Env):
    """See the module docstring (the spec)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        *,
        delta: float = 0.05,
        sigma: float = 0.05,
        max_steps: int = 300,
        n_boxes: int = 0,
        observe_joints: bool = False,
        observe_offset: bool = False,
        reward_mode: str = "thesis",
        render_mode: str | None = None,
    ) -> None:
        if not delta > 0 or not sigma > 0:
            raise ValueError(f"delta and sigma must be > 0, got delta={delta}, sigma={sigma}")
        if max_steps < 1 or n_boxes < 0:
            raise ValueError(f"max_steps >= 1 and n_boxes >= 0, got {max_steps}, {n_boxes}")
        self.delta, self.sigma, self.max_steps, self.n_boxes = delta, sigma, max_steps, n_boxes
        self.observe_joints, self.observe_offset = bool(observe_joints), bool(observe_offset)
        if reward_mode not in ("thesis", "progress"):
            raise ValueError(f"reward_mode: expected 'thesis' or 'progress', got {reward_mode!r}")
        self.reward_mode = reward_mode
        self.arm = ArmWorld((), ArmConfig(obstacle_slots=n_boxes))
        m = self.arm.model
        self._limits = self.arm.joint_limits
        self.home = self.arm.home
        self._data = mujoco.MjData(m)  # a copy for rendering only
        # the shoulder sits on the yaw axis; at q = 0 the arm points straight up
        s_z = float(m.body("upper_arm").pos[2])
        reach = float(self.arm.ee_position(np.zeros(3))[2]) - s_z
        self._progress_scale = delta * reach  # the ee moves at most about this per step
        lo = [-reach, -reach, s_z - reach] * 2 + [0.0]
        hi = [reach, reach, s_z + reach] * 2 + [2 * reach]
        r_max, half = _BOX_RADIUS[1], (_BOX_EDGE[0] / 2, _BOX_EDGE[1] / 2)
        for _ in range(n_boxes):
            lo += [-r_max, -r_max, half[0], half[0], half[0], half[0]]
            hi += [r_max, r_max, _BOX_TOP, half[1], half[1], half[1]]
        if self.observe_joints:
            lo += self._limits[:, 0].tolist()
            hi += self._limits[:, 1].tolist()
        if self.observe_offset:
            lo += [-_OFFSET_CLIP] * 3
            hi += [_OFFSET_CLIP] * 3
        self.action_space = gym.spaces.Discrete(8)
        self.observation_space = gym.spaces.Box(
            np.array(lo, dtype=np.float32), np.array(hi, dtype=np.float32), dtype=np.float32
        )
        self.render_mode = render_mode
        self._render = RenderHook(render_mode, camera="three_quarter")
        self.q = self.home.copy()
        self._box_obs: list[float] = []

    def _draw_boxes(self) -> None:
        rng, boxes = self.np_random, []
        for _ in range(100 * max(1, self.n_boxes)):
            if len(boxes) == self.n_boxes:
                break
            edge = rng.uniform(*_BOX_EDGE, size=3)
            radius, angle = rng.uniform(*_BOX_RADIUS), rng.uniform(-math.pi, math.pi)
            z = rng.uniform(edge[2] / 2, _BOX_TOP)
            box = Box((radius * math.cos(angle), radius * math.sin(angle), z), tuple(edge))
            self.arm.set_boxes((*boxes, box))
            if self.arm.collides_arm(self.home):
                continue
            boxes.append(box)
        if len(boxes) < self.n_boxes:
            raise RuntimeError(f"could not place {self.n_boxes} boxes clear of the home pose")
        self.arm.set_boxes(boxes)
        self._box_obs = [v for b in boxes for v in (*b.center, *b.half_extents)]

    def _obs(self) -> np.ndarray:
        joints = self.q if self.observe_joints else ()
        offset = ()
        if self.observe_offset:
            offset = np.clip(
                (self.goal - self.ee) / self._progress_scale, -_OFFSET_CLIP, _OFFSET_CLIP
            )
        return np.array(
            [*self.goal, *self.ee, self.distance, *self._box_obs, *joints, *offset],
            dtype=np.float32,
        )

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if self.n_boxes:
            self._draw_boxes()
        self.goal_q = self.arm.sample_configuration(self.np_random)
        self.goal = self.arm.ee_position(self.goal_q)
        self.q = self.home.copy()
        self.ee = self.arm.ee_position(self.q)
        self.distance = float(np.linalg.norm(self.ee - self.goal))
        self._steps, self.collisions = 0, 0
        self._optimal: int | None = None
        return self._obs(), {"distance": self.distance, "goal_q": self.goal_q.copy()}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = int(action)
        if not 0 <= a < 8:
            raise ValueError(f"action: expected 0..7, got {action!r}")
        q = self.q + self.delta * _MOVES[a]
        out_of_limits = bool(np.any(q < self._limits[:, 0]) or np.any(q > self._limits[:, 1]))
        collision = not out_of_limits and self.arm.collides_arm(q)
        if not (out_of_limits or collision):
            self.q = q
            self.ee = self.arm.ee_position(q)
        self.collisions += collision
        self._steps += 1
        previous, d = self.distance, float(np.linalg.norm(self.ee - self.goal))
        self.distance = d
        success = d < self.sigma
        reach = progress = refused = goal = 0.0
        if self.reward_mode == "thesis":
            reach = 1.0 if success else (-1.0 if d >= previous else 0.0)
        else:
            progress = (previous - d) / self._progress_scale - 0.01
            refused = -1.0 if (out_of_limits or collision) else 0.0
            goal = 10.0 if success else 0.0
        reward = reach + progress + refused + goal
        truncated = not success and self._steps >= self.max_steps
        info = {
            "distance": d,
            "collision": collision,
            "out_of_limits": out_of_limits,
            "collisions": self.collisions,
            "is_success": success,
            "reward_reach": reach,
            "reward_progress": progress,
            "reward_refused": refused,
            "reward_goal": goal,
        }
        return self._obs(), reward, success, truncated, info

    def optimal_steps(self) -> int | None:
        """Fewest moves from this episode's start (home) to within sigma of the goal, on the
        joint lattice (:mod:`sim.arm_lattice`; -1 if none); None with obstacles, which the
        lattice does not model. Computed on demand (~10 ms), once per episode."""
        if self.n_boxes:
            return None
        if self._optimal is None:
            lattice = lattice_for(self.arm, self.delta)
            self._optimal = lattice.steps_to_goal(self.home, self.goal, self.sigma)
        return self._optimal

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        m = self.arm.model
        for name, value in zip(("base_yaw", "shoulder", "elbow"), self.q, strict=True):
            self._data.joint(name).qpos[0] = value
        mujoco.mj_forward(m, self._data)
        return self._render.frame(m, self._data)

    def close(self) -> None:
        self._render.close()
        super().close()
