"""The ``info`` dicts of :class:`sim.envs.uav_grid_vector.UavGridVectorEnv`.

gymnasium's vector convention, as ``SyncVectorEnv`` merges its sub-envs' ``info``:
a dict of ``(N,)`` arrays, one fresh array per key, with a bool mask ``_key`` of the
envs that reported ``key``. Step keys are those of
:class:`sim.envs.uav_grid.UavGridEnv` (:data:`INFO_KEYS`, read off the output rows of
:func:`sim.uav.batch.step_batch`); ``optimal_steps`` and ``optimal_length``
only where an episode ended; a reset reports ``distance`` and ``collisions`` only.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.uav import batch as kernel

#: info keys of step_batch's output rows: float rows O_DISTANCE..O_TERMS + 4, bool rows
#: B_COLLISION..B_SUCCESS, then the collision count
INFO_KEYS = (
    "distance",
    "path_length",
    *kernel.TERMS,
    "collision",
    "out_of_bounds",
    "is_success",
    "collisions",
)
INFO_MASKS = tuple(f"_{key}" for key in INFO_KEYS)
INFO_KEYS_AND_MASKS = INFO_KEYS + INFO_MASKS


def step_info(
    out_f: np.ndarray,
    out_b: np.ndarray,
    collisions: np.ndarray,
    stepped: np.ndarray | None,
) -> dict[str, Any]:
    """The step ``info`` of the envs in the bool mask ``stepped`` (None: all); empty when
    no env stepped.

    Args:
        out_f, out_b, collisions: ``step_batch``'s float ``(8, N)``, bool ``(5, N)``
            and int64 ``(N,)`` outputs, zero outside ``stepped`` (as ``step_batch``
            leaves the envs it did not step; :func:`only` zeroes the others).
        stepped: bool ``(N,)``, or None when every env stepped.
    """
    num_envs = len(collisions)
    if stepped is None:  # the common case: every env stepped
        masks = list(np.ones((len(INFO_KEYS), num_envs), bool))
    elif not stepped.any():
        return {}
    else:
        masks = list(np.repeat(stepped[None], len(INFO_KEYS), axis=0))
    # rows of fresh arrays: each key gets its own (N,) array, as SyncVectorEnv's info
    values = [*out_f[: kernel.O_REWARD], *out_b[kernel.B_COLLISION :], collisions]
    return dict(zip(INFO_KEYS_AND_MASKS, values + masks, strict=True))


def only(
    out_f: np.ndarray, out_b: np.ndarray, collisions: np.ndarray, envs: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``step_batch``'s outputs with every env outside the bool mask ``envs`` zeroed
    (copies), for :func:`step_info`."""
    return np.where(envs, out_f, 0.0), np.where(envs, out_b, False), np.where(envs, collisions, 0)


def add_optimal(info: dict[str, Any], ended: np.ndarray, optimal: np.ndarray, delta: float) -> None:
    """Put ``optimal_steps`` / ``optimal_length`` (m) of the envs whose episode ended
    (bool mask ``ended`` ``(N,)``) into ``info``, zero elsewhere; ``optimal`` is every
    env's fewest moves (int ``(N,)``) and ``delta`` the lattice spacing (m)."""
    steps = np.where(ended, optimal, 0)
    info["optimal_steps"], info["_optimal_steps"] = steps, ended.copy()
    info["optimal_length"], info["_optimal_length"] = steps * delta, ended.copy()


def merge_reset_info(info: dict[str, Any], envs: np.ndarray, distance: np.ndarray) -> None:
    """Put the reset ``info`` of the bool mask ``envs`` ``(N,)`` into ``info``: their
    ``distance`` (m, ``(N,)`` of every env) and zero ``collisions``. Their step keys
    stay absent, as when SyncVectorEnv merges a sub-env's reset info."""
    n = len(envs)
    dist = info.setdefault("distance", np.zeros(n))
    collisions = info.setdefault("collisions", np.zeros(n, np.int64))
    dist[envs] = distance[envs]
    collisions[envs] = 0
    info["_distance"] = info.get("_distance", np.zeros(n, bool)) | envs
    info["_collisions"] = info.get("_collisions", np.zeros(n, bool)) | envs
