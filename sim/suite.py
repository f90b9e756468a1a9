"""dm_control tasks on the same MuJoCo models and the same task rules as the gymnasium envs.

``sim.suite.load(domain, task)`` returns a :class:`dm_control.rl.control.Environment`
built the dm_control way, from a Physics and a Task:

* the **Physics** wraps the very compiled model the gymnasium env uses -- for the
  UAV the task's own :class:`sim.core.world.World` ``model`` *and* ``data``
  (``Physics(wrapper.MjData(world.data))``, so a dynamic-mode flight is the
  Physics' state), for the arm ``Physics.from_model`` on
  :attr:`sim.arm.world.ArmWorld.model` (a fresh ``MjData`` showing the task's pose);
* the **Task** is a thin dm_control face on the rules the gymnasium env runs,
  :class:`sim.uav.task.UavGridTask` (observations
  :mod:`sim.uav.obs`) and :class:`sim.arm.task.ArmReachTask`:
  no rule is written twice, so a seeded episode here equals the gymnasium one step
  for step (``tests/test_suite.py``).

One action is a whole waypoint move (UAV) or joint increment (arm), which the
Task makes in ``before_step``: kinematically, or for ``mode="dynamic"`` by flying
``flight_time`` s through :class:`sim.uav.control.UavController` with ``mj_step``.
The Physics' ``step`` therefore integrates nothing; it recomputes the derived
quantities (``mj_forward``) of the pose the Task set, and ``n_sub_steps`` is 1.

=======  ===================  ==============================================  ======
domain   task                 gymnasium twin                                  steps
=======  ===================  ==============================================  ======
uav      d1, d2, d3, d4       ``mjpath/UavGrid-D1-v0`` .. ``D4-v0``            100/300
uav      d4t1                 ``mjpath/UavGrid-D4T1-v0``                       300
uav      sensor               ``mjpath/UavSensor-v0``                          300
uav      clutter              ``mjpath/UavClutter-v0``                         400
arm      reach                ``mjpath/ArmReach-v0``                           300
arm      reach_obstacles      ``mjpath/ArmReachObstacles-v0``                  300
=======  ===================  ==============================================  ======

``observation_spec()``: an ordered dict of float32 ``BoundedArraySpec`` whose
concatenation (``flat_observation=True``, or
:func:`dm_control.rl.control.flatten_observation`) is the gymnasium observation,
with the same bounds. The parts, in order (index tables and units: ``help()`` of the
gymnasium env class):

* uav, thesis / relative obs: ``agent`` (3), ``goal`` (3), ``obstacles`` (D3: 6, D4:
  3 per cylinder; absent for D1/D2), ``blocked`` (6, with ``observe_blocked``);
* uav, sensor: ``goal`` (3), ``occupancy`` (27), ``rays`` (14);
* uav, clutter: ``goal`` (3), ``velocity`` (3), ``setpoint`` (3), ``ranges`` (R, 50 by
  default); its Physics wraps the task's vehicle model and data
  (:class:`sim.clutter.task.ClutterTask`), which the Task flies in ``before_step``;
* arm: ``goal`` (3), ``end_effector`` (3), ``distance`` (1), ``boxes`` (6 per box),
  ``joints`` (3, ``observe_joints``), ``offset`` (3, ``observe_offset``).

``action_spec()``: ``DiscreteArray(6)`` (uav: up, down, left, right, forward,
backward) or ``DiscreteArray(8)`` (arm: +-delta per joint, +-delta on all joints).

Reward: the gymnasium env's, per step. Discount: 0.0 on the step that reaches the
goal (gymnasium's ``terminated``), 1.0 on the step that reaches ``max_steps``
(``truncated``: a time limit, not a terminal state), else 1.0 on a MID step; the
episode ends in both cases (``StepType.LAST``) and the next ``step`` starts a new
one, as dm_env prescribes.

``task_kwargs``: ``random`` (an int seed, a ``np.random.Generator`` or None) and any
field of the task's config (:class:`~sim.uav.config.UavGridConfig`,
:class:`~sim.arm.reach_config.ArmReachConfig`, :class:`~sim.clutter.config.ClutterConfig`). A seed ``s`` draws the episodes
gymnasium's ``reset(seed=s)`` followed by unseeded resets would draw.
``environment_kwargs`` go to :class:`dm_control.rl.control.Environment` (e.g.
``flat_observation=True``); its timing arguments (``time_limit``,
``control_timestep``, ``n_sub_steps``) are refused: the episode length is the
task's ``max_steps``.
"""

from __future__ import annotations

import collections
import functools
from dataclasses import replace
from typing import Any

import numpy as np
from dm_control.mujoco import Physics, wrapper
from dm_control.rl import control
from dm_env import specs

from sim.arm.reach_config import ArmReachConfig
from sim.arm.task import ArmReachTask
from sim.arm.world import ARM_JOINTS, EE_SITE
from sim.clutter.config import ClutterConfigError, config_from
from sim.clutter.task import ClutterTask, StepResult
from sim.uav.config import PRESETS, StepMode, UavGridConfig
from sim.uav.obs import observation_for
from sim.uav.task import UavGridTask, UavStep

_UAV_TASKS = {"d1": "D1", "d2": "D2", "d3": "D3", "d4": "D4", "d4t1": "D4T1", "sensor": "SENSOR"}
_ARM_TASKS: dict[str, dict[str, Any]] = {"reach": {}, "reach_obstacles": {"n_boxes": 3}}

#: Every ``(domain, task)`` that :func:`load` accepts.
ALL_TASKS: tuple[tuple[str, str], ...] = (
    *(("uav", t) for t in _UAV_TASKS),
    *(("arm", t) for t in _ARM_TASKS),
    ("uav", "clutter"),
)


class PosedPhysics(Physics):
    """A Physics whose pose is set by its Task, one whole move per action.

    :meth:`step` integrates nothing: it recomputes the derived quantities
    (``mj_forward``: positions of bodies and sites, contacts) of the pose the Task
    set in ``before_step``. Time advances only where the Task steps the dynamics
    itself (the UAV's dynamic mode).
    """

    def step(self, nstep: int = 1) -> None:
        self.forward()


class UavPhysics(PosedPhysics):
    """The UAV scene (``models/uav`` plus the obstacle slots), read by name."""

    @functools.cached_property
    def _xyz(self) -> tuple[np.ndarray, np.ndarray]:
        # the x, y, z slide joints' qpos and dof addresses, looked up by name once
        # (named indexing on every step would cost more than the step itself)
        names = ["x", "y", "z"]
        return self.named.model.jnt_qposadr[names], self.named.model.jnt_dofadr[names]

    def uav_position(self) -> np.ndarray:
        """``(3,)`` the UAV's position (m): its ``x``, ``y``, ``z`` slide joints."""
        return self.data.qpos[self._xyz[0]].copy()

    def place_uav(self, position: tuple[float, float, float]) -> None:
        """Put the UAV at ``position`` (m), at rest (a kinematic move)."""
        qpos, dof = self._xyz
        self.data.qpos[qpos] = position
        self.data.qvel[dof] = 0.0


class ArmPhysics(PosedPhysics):
    """The arm scene (``models/arm3`` plus the box slots), read by name."""

    @functools.cached_property
    def _joints(self) -> tuple[np.ndarray, np.ndarray]:
        names = list(ARM_JOINTS)
        return self.named.model.jnt_qposadr[names], self.named.model.jnt_dofadr[names]

    def end_effector(self) -> np.ndarray:
        """``(3,)`` world position (m) of the ``ee`` site."""
        return self.named.data.site_xpos[EE_SITE].copy()

    def set_joints(self, q: np.ndarray) -> None:
        """Joint angles ``(3,)`` (rad) in :data:`sim.arm.world.ARM_JOINTS` order, at rest."""
        qpos, dof = self._joints
        self.data.qpos[qpos] = q
        self.data.qvel[dof] = 0.0


def _rng(random: int | np.random.Generator | None) -> np.random.Generator:
    if isinstance(random, np.random.Generator):
        return random
    return np.random.default_rng(random)


def _specs(
    sections: tuple[tuple[str, int], ...], low: np.ndarray, high: np.ndarray
) -> collections.OrderedDict[str, specs.BoundedArray]:
    out, at = collections.OrderedDict(), 0
    for name, size in sections:
        out[name] = specs.BoundedArray(
            (size,), np.float32, low[at : at + size], high[at : at + size], name=name
        )
        at += size
    return out


def _named(
    flat: np.ndarray, sections: tuple[tuple[str, int], ...]
) -> collections.OrderedDict[str, np.ndarray]:
    out, at = collections.OrderedDict(), 0
    for name, size in sections:
        out[name] = flat[at : at + size]
        at += size
    return out


def _discount(success: bool, truncated: bool) -> float | None:
    """dm_env's episode end: 0.0 at a terminal state, 1.0 at the time limit, else None."""
    if success:
        return 0.0
    return 1.0 if truncated else None


class UavTask(control.Task):
    """The UAV waypoint task for dm_control: :class:`UavGridTask` behind dm_control's API.

    Args:
        config: the task parameters (a preset of :mod:`sim.uav.config`).
        random: seed or generator of every episode draw.
    """

    def __init__(self, config: UavGridConfig, random: int | np.random.Generator | None = None):
        self.rules = UavGridTask(config)
        self.observe = observation_for(config)
        self.random = _rng(random)
        self.last: UavStep | None = None

    def _show(self, physics: UavPhysics) -> None:
        if physics.data.ptr is not self.rules.world.data:
            raise RuntimeError("the UAV World recompiled its model; load the task again")
        if self.rules.config.mode is StepMode.KINEMATIC:
            physics.place_uav(self.rules.position)

    def initialize_episode(self, physics: UavPhysics) -> None:
        self.rules.reset(self.random)
        self.observe.start_episode(self.rules)
        self.last = None
        self._show(physics)

    def before_step(self, action: Any, physics: UavPhysics) -> None:
        self.last = self.rules.step(int(np.asarray(action).item()))
        self._show(physics)

    def get_observation(self, physics: UavPhysics) -> collections.OrderedDict:
        return _named(self.observe(self.rules), self.observe.sections)

    def get_reward(self, physics: UavPhysics) -> float:
        return self.last.reward

    def get_termination(self, physics: UavPhysics) -> float | None:
        return _discount(self.last.success, self.last.truncated)

    def action_spec(self, physics: UavPhysics) -> specs.DiscreteArray:
        """``DiscreteArray(6)``: 0 up, 1 down, 2 left, 3 right, 4 forward, 5 backward."""
        return specs.DiscreteArray(6, dtype=np.int64, name="action")

    def observation_spec(self, physics: UavPhysics) -> collections.OrderedDict:
        """float32 bounded arrays ``agent``, ``goal``, ``obstacles``, ``blocked`` (thesis
        and relative modes, the ones the config has) or ``goal``, ``occupancy``,
        ``rays`` (sensor); concatenated, the gymnasium observation and its bounds."""
        return _specs(self.observe.sections, *self.observe.bounds())


class ClutterSuiteTask(control.Task):
    """The clutter task for dm_control: :class:`ClutterTask` behind dm_control's API.

    The vehicle flies its control interval inside ``before_step``; the Physics wraps the
    vehicle's own model and data, so it shows the flight's state.

    Args:
        rules: the task (its config is the gymnasium env's).
        random: seed or generator of every episode draw.
    """

    def __init__(self, rules: ClutterTask, random: int | np.random.Generator | None = None):
        self.rules = rules
        self.random = _rng(random)
        self.last: StepResult | None = None
        r = rules.n_rays
        self.sections = (("goal", 3), ("velocity", 3), ("setpoint", 3), ("ranges", r))

    def initialize_episode(self, physics: Physics) -> None:
        self.rules.reset(self.random)
        self.last = None

    def before_step(self, action: Any, physics: Physics) -> None:
        self.last = self.rules.step(int(np.asarray(action).item()))[1]

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        return _named(self.rules.observation(), self.sections)

    def get_reward(self, physics: Physics) -> float:
        return self.last.reward

    def get_termination(self, physics: Physics) -> float | None:
        if self.last.terminated:
            return 0.0
        return 1.0 if self.last.truncated else None

    def action_spec(self, physics: Physics) -> specs.DiscreteArray:
        """``DiscreteArray(6)``: 0 up, 1 down, 2 left, 3 right, 4 forward, 5 backward."""
        return specs.DiscreteArray(6, dtype=np.int64, name="action")

    def observation_spec(self, physics: Physics) -> collections.OrderedDict:
        """float32 bounded arrays ``goal``, ``velocity``, ``setpoint`` (m, m/s, yaw frame),
        ``ranges`` (/ max_range); concatenated, the gymnasium observation and its bounds."""
        return _specs(self.sections, *self.rules.observation_bounds())


class ArmReachSuiteTask(control.Task):
    """The arm reach task for dm_control: :class:`ArmReachTask` behind dm_control's API.

    Args:
        config: the task parameters.
        random: seed or generator of every episode draw.
    """

    def __init__(self, config: ArmReachConfig, random: int | np.random.Generator | None = None):
        self.rules = ArmReachTask(config)
        self.random = _rng(random)
        self.last = None

    def initialize_episode(self, physics: ArmPhysics) -> None:
        self.rules.reset(self.random)
        self.last = None
        physics.set_joints(self.rules.q)

    def before_step(self, action: Any, physics: ArmPhysics) -> None:
        self.last = self.rules.step(int(np.asarray(action).item()))
        physics.set_joints(self.rules.q)

    def get_observation(self, physics: ArmPhysics) -> collections.OrderedDict:
        return _named(self.rules.observation(), self.rules.sections)

    def get_reward(self, physics: ArmPhysics) -> float:
        return self.last.reward

    def get_termination(self, physics: ArmPhysics) -> float | None:
        return _discount(self.last.success, self.last.truncated)

    def action_spec(self, physics: ArmPhysics) -> specs.DiscreteArray:
        """``DiscreteArray(8)``: +-delta on joint 1, 2, 3 (0-5), +-delta on all (6, 7)."""
        return specs.DiscreteArray(8, dtype=np.int64, name="action")

    def observation_spec(self, physics: ArmPhysics) -> collections.OrderedDict:
        """float32 bounded arrays ``goal``, ``end_effector`` (m), ``distance`` (m),
        ``boxes`` (m), ``joints`` (rad), ``offset`` (steps), the ones the config has;
        concatenated, the gymnasium observation and its bounds."""
        return _specs(self.rules.sections, *self.rules.bounds())


def load(
    domain: str,
    task: str,
    task_kwargs: dict[str, Any] | None = None,
    environment_kwargs: dict[str, Any] | None = None,
) -> control.Environment:
    """A dm_control environment of ``(domain, task)`` (one of :data:`ALL_TASKS`).

    Args:
        domain: ``"uav"`` or ``"arm"``.
        task: see the module table (e.g. ``"d4"``, ``"reach"``).
        task_kwargs: ``random`` (seed or generator) and overrides of the task config.
        environment_kwargs: keyword arguments of ``control.Environment``.

    Raises:
        ValueError: an unknown domain, task or config field, or a timing argument in
            ``environment_kwargs`` (one line naming it).
    """
    kwargs = dict(task_kwargs or {})
    random = kwargs.pop("random", None)
    env_kwargs = dict(environment_kwargs or {})
    timing = sorted({"time_limit", "control_timestep", "n_sub_steps"} & set(env_kwargs))
    if timing:
        raise ValueError(
            f"sim.suite.load: environment_kwargs {timing}: one action is one whole move here; "
            "set the episode length with task_kwargs={'max_steps': n}"
        )
    if (domain, task) not in ALL_TASKS:
        known = ", ".join(f"{d}/{t}" for d, t in ALL_TASKS)
        raise ValueError(f"sim.suite.load: unknown task {domain}/{task}; known: {known}")
    if (domain, task) == ("uav", "clutter"):
        try:
            rules = ClutterTask(config_from(None, **kwargs))
        except ClutterConfigError as exc:
            raise ValueError(f"sim.suite.load({domain!r}, {task!r}): task_kwargs: {exc}") from None
        clutter = ClutterSuiteTask(rules, random)
        physics = PosedPhysics(wrapper.MjData(rules.vehicle.data))
        return control.Environment(physics, clutter, n_sub_steps=1, **env_kwargs)
    try:
        if domain == "uav":
            config = replace(PRESETS[_UAV_TASKS[task]], **kwargs)
            suite_task: control.Task = UavTask(config, random)
            world = suite_task.rules.world
            # the World's own model and data: the one the step rule and flights use
            physics: PosedPhysics = UavPhysics(wrapper.MjData(world.data))
        else:
            config = ArmReachConfig(**{**_ARM_TASKS[task], **kwargs})
            suite_task = ArmReachSuiteTask(config, random)
            physics = ArmPhysics.from_model(wrapper.MjModel(suite_task.rules.arm.model))
    except TypeError as exc:  # an unknown config field
        raise ValueError(f"sim.suite.load({domain!r}, {task!r}): task_kwargs: {exc}") from None
    return control.Environment(physics, suite_task, n_sub_steps=1, **env_kwargs)
