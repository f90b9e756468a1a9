"""``mjpath/ArmReach-v0`` and ``ArmReachObstacles-v0``: the gymnasium adapter of the arm reach task.

The spec is the docstring of :class:`ArmReachEnv` (``help(env.unwrapped)``); the rules
are :class:`sim.arm.task.ArmReachTask`; the dm_control twin is
``sim.suite.load("arm", "reach")``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np

from sim.arm.reach_config import ArmReachConfig
from sim.arm.task import ArmReachTask
from sim.arm.world import ARM_JOINTS
from sim.envs._common import RenderHook


def _of_task(name: str, doc: str) -> property:
    return property(lambda self: getattr(self.task, name), doc=doc)


def _of_config(name: str) -> property:
    return property(lambda self: getattr(self.config, name), doc=f"``config.{name}``")


class ArmReachEnv(gym.Env):
    """The thesis' 3-DOF arm reach (experiment C): ``mjpath/ArmReach-v0``, ``ArmReachObstacles-v0``.

    Move the end-effector ``ee`` of the arm in ``models/arm3`` (base yaw, shoulder,
    elbow) to a goal by discrete joint increments (table 3.3, eq. 3.3). Geometry is
    :class:`sim.arm.world.ArmWorld` (MuJoCo kinematics and contacts); the joints move
    kinematically, no dynamics are stepped. ``ArmReachObstacles-v0`` adds ``n_boxes``
    random boxes (3) and shows them in the observation.

    Action Space
    ------------
    ``Discrete(8)``, table 3.3, with increment ``delta`` (rad):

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
    ``info["collisions"]``) -- is refused: the arm stays. Contacts are checked at the
    new configuration only (one step turns a joint by ``delta`` = 0.05 rad), unless
    ``swept_clearance`` is set: then the whole straight motion must keep that clearance
    from the boxes too.

    Observation Space
    -----------------
    ``Box``, float32; table 3.3 gives no bounds, the space uses the arm's reach
    ``R`` = 0.55 m around the shoulder ``s`` = (0, 0, 0.2):

    =====  ==================================  ====  ====================================
    index  name                                unit  range
    =====  ==================================  ====  ====================================
    0-2    goal g (x, y, z)                    m     x, y in [-R, R], z in s_z + [-R, R]
    3-5    end-effector e (x, y, z)            m     same
    6      distance d = |e - g|                m     [0, 2 R]
    7-12   (Obstacles only) box 1 centre (3),  m     centre x, y in [-0.5, 0.5], z in
           half extents (3); then box 2, ...         [0, 0.6]; half extents [0.025, 0.075]
    then   (``observe_joints=True``) joint     rad   the joint limits
    3      angles q
    next   (``observe_offset=True``) goal      1     [-4, 4]
    3      offset (g - e) / (delta R), each
           axis clipped to +-4
    next   (``observe_blocked=True``) per      1     {0, 1}
    8      action, 1 when its move would be
           refused now (limits or contact)
    last   (``observe_last_move=True``) the    1     {0, 1}
    8      previous action one-hot (zeros at
           the start)
    =====  ==================================  ====  ====================================

    The thesis' observation has no joint angles, and the end-effector position does
    not determine them (elbow up or down, yaw flipped over the top), so the effect of a
    joint increment is not a function of the thesis observation; ``observe_joints``
    appends them (what an arm's encoders read). ``observe_offset`` appends the goal
    offset in units of the largest end-effector move of one step, clipped to four
    steps: near the goal the absolute positions (scaled to the whole reach) resolve
    the offset too coarsely for a network to tell which move enters sigma. The
    dm_control twin names the parts ``goal``, ``end_effector``, ``distance``,
    ``boxes``, ``joints``, ``offset``.

    Rewards
    -------
    Eq. 3.3 (``info["reward_reach"]``): ``+1`` if d_t < sigma, else ``-1`` if
    d_t >= d_{t-1} (a refused move counts as not closer), else ``0``.
    ``reward_mode="progress"`` pays instead the drop in distance in units of the
    largest end-effector move of one step, ``(d_{t-1} - d_t) / (delta * R)``
    (``info["reward_progress"]``), minus 0.01 per step, minus ``refused_penalty`` (1) for a
    refused move (``info["reward_refused"]``), plus 10 at the goal (``info["reward_goal"]``); the
    terms sum to the reward (``reward_reach`` is 0).

    Starting State
    --------------
    The ``home`` configuration (0, 0.6, 1.2) rad every episode (the thesis' fixed
    initial configuration). Goal: the ee position of a collision-free joint
    configuration uniform within the limits (``ArmWorld.sample_configuration``, in
    ``info["goal_q"]``), from ``self.np_random``. With sigma = 0.05 m and delta = 0.05
    rad some configuration on the start's delta-lattice lies within sigma of every goal
    (a half-step error moves the ee by at most ~0.035 m). Obstacles: each box has edges
    uniform in [0.05, 0.15] m, centre at a horizontal distance from the base in
    [0.15, 0.5] m and height in [half edge, 0.6] m, redrawn until the home
    configuration is free (with ``swept_clearance`` s: more than s from every box, else
    the swept rule would refuse every first move); the goal is free of them too, but a collision-free path is
    not guaranteed. :meth:`optimal_steps` is the fewest moves from the start to within
    sigma of the goal (breadth-first search on the joint lattice, on demand; among boxes
    on the box-aware lattice whose moves are certified free over their whole swept
    motion, built once per box layout in seconds, :mod:`sim.arm.lattice`). The kinematic
    step rule checks the new configuration only, as before; ``mode="dynamic"`` and
    ``mjpath evaluate --mode dynamic`` see what happens between configurations.

    Episode End
    -----------
    Terminated at d < sigma (``info["is_success"]``); truncated after ``max_steps``
    (300) actions.

    Arguments
    ---------
    ``delta`` (rad; 0.05, training T3 of table 3.5; T1/T2 use 0.01), ``sigma`` (m;
    0.05, the thesis gives none), ``max_steps`` (300), ``n_boxes`` (0 for
    ArmReach-v0, 3 for ArmReachObstacles-v0), ``observe_joints`` (False),
    ``observe_offset`` (False), ``reward_mode`` (``"thesis"`` or ``"progress"``),
    ``observe_blocked`` (False), ``layout_episodes`` (1: among boxes, episodes one
    box layout serves, new goals in between; a seeded reset draws new boxes),
    ``swept_clearance`` (None: contacts checked at the new configuration only; a
    number s in m: a move is refused too unless its whole straight joint motion is
    certified to stay s from every box, :func:`sim.arm.sweep.motion_free`; the bump
    sensor follows the same rule), ``observe_last_move`` (False: the previous action
    one-hot appended), ``refused_penalty`` (1: what a refused move costs in
    ``progress`` mode), ``render_mode`` (None or ``"rgb_array"``), ``mode`` (``"kinematic"`` or
    ``"dynamic"``: each increment executed by the position servos in MuJoCo dynamics
    for ``step_time`` s, any contact a collision), ``step_time``; the fields of
    :class:`sim.arm.reach_config.ArmReachConfig`.

    Version History
    ---------------
    * v0 (arm among boxes): ``refused_penalty`` (1 by default, the cost it always had): what a refused
      move costs in ``progress`` mode.
    * v0 (arm among boxes): ``observe_last_move`` (off by default): the previous action in the
      observation, against a memoryless policy's 2-cycles next to boxes.
    * v0 (arm among boxes): ``swept_clearance`` (off by default): the step rule certifies the
      swept motion, so no accepted move grazes a box between configurations.
    * v0 (arm among boxes): ``observe_blocked`` and ``layout_episodes`` (off by default; the
      ``best-c-boxes`` preset's), and ``mode="dynamic"`` (off by default): the servos execute each
      increment in MuJoCo dynamics; kinematic episodes are unchanged.
    * v0 (the env-spec clean-up): the spec moved onto this class and the rules into
      :class:`sim.arm.task.ArmReachTask` (shared with ``sim.suite``);
      observations, rewards and episodes are unchanged.
    * v0: initial release. Added since, all off by default: ``observe_joints``,
      ``observe_offset``, ``reward_mode="progress"``, ``optimal_steps``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 20}

    # read-only views of the task and its config (the attributes this env always had)
    arm = _of_task("arm", "The :class:`sim.arm.world.ArmWorld` (MuJoCo geometry).")
    home = _of_task("home", "``(3,)`` start joint angles (rad).")
    q = _of_task("q", "``(3,)`` joint angles (rad) now.")
    ee = _of_task("ee", "``(3,)`` end-effector position (m) now.")
    goal = _of_task("goal", "``(3,)`` goal position (m).")
    goal_q = _of_task("goal_q", "``(3,)`` joint angles (rad) the goal was drawn at.")
    distance = _of_task("distance", "``|ee - goal|`` (m) now.")
    collisions = _of_task("collisions", "Refused moves into contact this episode.")
    delta, sigma, max_steps = _of_config("delta"), _of_config("sigma"), _of_config("max_steps")
    n_boxes, reward_mode = _of_config("n_boxes"), _of_config("reward_mode")
    observe_joints, observe_offset = _of_config("observe_joints"), _of_config("observe_offset")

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
        mode: str = "kinematic",
        step_time: float = 0.3,
        observe_blocked: bool = False,
        layout_episodes: int = 1,
        swept_clearance: float | None = None,
        observe_last_move: bool = False,
        refused_penalty: float = 1.0,
    ) -> None:
        self.config = ArmReachConfig(
            delta, sigma, max_steps, n_boxes, observe_joints, observe_offset, reward_mode,
            mode, step_time, observe_blocked, layout_episodes, swept_clearance,
            observe_last_move, refused_penalty,
        )  # fmt: skip
        self.task = ArmReachTask(self.config)
        self.action_space = gym.spaces.Discrete(8)
        self.observation_space = gym.spaces.Box(*self.task.bounds(), dtype=np.float32)
        self.render_mode = render_mode
        self._render = RenderHook(render_mode, camera="three_quarter")
        self._data = mujoco.MjData(self.task.arm.model)  # a copy for rendering only

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        task = self.task
        task.reset(self.np_random, new_layout=seed is not None)
        return task.observation(), {"distance": task.distance, "goal_q": task.goal_q.copy()}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = int(action)
        if not 0 <= a < 8:
            raise ValueError(f"action: expected 0..7, got {action!r}")
        task = self.task
        out = task.step(a)
        info = {
            "distance": out.distance,
            "collision": out.collision,
            "out_of_limits": out.out_of_limits,
            "collisions": task.collisions,
            "is_success": out.success,
            "reward_reach": out.reach,
            "reward_progress": out.progress,
            "reward_refused": out.refused,
            "reward_goal": out.goal,
        }
        return task.observation(), out.reward, out.success, out.truncated, info

    def optimal_steps(self) -> int | None:
        """Fewest moves from home to within sigma of the goal (-1: none); among boxes on the
        box-aware lattice (swept moves certified free), which costs seconds per episode."""
        return self.task.optimal_steps()

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        m = self.task.arm.model
        q = self.task.stepper.q if self.task.stepper is not None else self.task.q
        for name, value in zip(ARM_JOINTS, q, strict=True):
            self._data.joint(name).qpos[0] = value
        mujoco.mj_forward(m, self._data)
        return self._render.frame(m, self._data)

    def close(self) -> None:
        self._render.close()
        super().close()
