"""Gymnasium task adapters, one file per task, registered under the ``mjpath/`` namespace.

``import sim`` (or ``import sim.envs``) registers every id below, so that
``gymnasium.make("mjpath/UavGrid-D4-v0")`` works; without importing first, use
gymnasium's module prefix: ``gymnasium.make("sim.envs:mjpath/UavGrid-D4-v0")``
(gymnasium 1.x has no entry-point plugins any more). Keyword arguments of
``make`` reach the env's constructor (e.g. ``delta=0.1``, ``obs_mode="relative"``).

==============================  ===========================  ==========================
id                              entry point                  task
==============================  ===========================  ==========================
mjpath/CartPole-v0              sim.envs.cartpole            thesis A: cart-pole
mjpath/Cubli-v0                 sim.envs.cubli               thesis B: one-wheel Cubli
mjpath/ArmReach-v0              sim.envs.arm_reach           thesis C: 3-DOF arm reach
mjpath/ArmReachObstacles-v0     sim.envs.arm_reach           arm reach among boxes
mjpath/UavGrid-D1-v0 .. D4-v0   sim.envs.uav_grid            thesis D.1-D.4 (D4: delta 0.5)
mjpath/UavGrid-D4T1-v0          sim.envs.uav_grid            D.4 training T1 (delta 0.1)
mjpath/UavSensor-v0             sim.envs.uav_sensor          UAV in clutter, sensor obs
mjpath/GridNav-v0               sim.envs.gridnav             seed 2-D navigator
mjpath/UavClutter-v0            sim.envs.uav_clutter         fly through clutter by rays
==============================  ===========================  ==========================

The UavGrid ids also have a vector entry point, :class:`sim.envs.uav_grid_vector.UavGridVectorEnv`:
``gymnasium.make_vec("mjpath/UavGrid-D4-v0", num_envs=24, vectorization_mode="vector_entry_point")``.

Episode lengths are the envs' own ``max_steps`` arguments (they truncate
themselves), so the specs carry no ``max_episode_steps``.

Each env class docstring is its spec (``help(gymnasium.make(id).unwrapped)``: action
and observation tables, rewards, start, episode end, arguments, version history).
Where a task has rules of its own they live beside the adapter
(``uav_grid_task.py`` with ``uav_grid_config.py`` and ``uav_grid_obs.py``,
``arm_reach_task.py``), so :mod:`sim.suite` serves the same tasks to dm_control.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

NAMESPACE = "mjpath"

_ENVS: dict[str, tuple[str, dict]] = {
    "CartPole-v0": ("sim.envs.cartpole:CartPoleEnv", {}),
    "Cubli-v0": ("sim.envs.cubli:CubliEnv", {}),
    "ArmReach-v0": ("sim.envs.arm_reach:ArmReachEnv", {}),
    "ArmReachObstacles-v0": ("sim.envs.arm_reach:ArmReachEnv", {"n_boxes": 3}),
    "UavGrid-D1-v0": ("sim.envs.uav_grid:UavGridEnv", {"preset": "D1"}),
    "UavGrid-D2-v0": ("sim.envs.uav_grid:UavGridEnv", {"preset": "D2"}),
    "UavGrid-D3-v0": ("sim.envs.uav_grid:UavGridEnv", {"preset": "D3"}),
    "UavGrid-D4-v0": ("sim.envs.uav_grid:UavGridEnv", {"preset": "D4"}),
    "UavGrid-D4T1-v0": ("sim.envs.uav_grid:UavGridEnv", {"preset": "D4T1"}),
    "UavSensor-v0": ("sim.envs.uav_sensor:UavSensorEnv", {}),
    "GridNav-v0": ("sim.envs.gridnav:GridNavEnv", {}),
    "UavClutter-v0": ("sim.envs.uav_clutter:UavClutterEnv", {}),
}


def env_ids() -> list[str]:
    """Every registered mjpath id, e.g. ``"mjpath/UavGrid-D4-v0"``."""
    return [f"{NAMESPACE}/{name}" for name in _ENVS]


#: ids that also have a batched ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``
_VECTOR_ENTRY = "sim.envs.uav_grid_vector:UavGridVectorEnv"
_VECTOR = {name for name, (entry, _) in _ENVS.items() if entry == "sim.envs.uav_grid:UavGridEnv"}

for _name, (_entry, _kwargs) in _ENVS.items():
    if f"{NAMESPACE}/{_name}" not in registry:
        register(
            id=f"{NAMESPACE}/{_name}",
            entry_point=_entry,
            vector_entry_point=_VECTOR_ENTRY if _name in _VECTOR else None,
            kwargs=dict(_kwargs),
        )
