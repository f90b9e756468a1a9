"""The one gate from an env id to an env: an id read from a file is data, never code.

``gymnasium.make("module:Env-v0")`` imports ``module`` before it looks ``Env-v0`` up,
so an id taken from a checkpoint header, a resume state, a preset file, a sweep grid,
a search space or a ``config.json`` would run whatever ``module.py`` sits on
``sys.path`` (the working directory, for ``python -m mjpath``). Every id the project
turns into an env therefore passes :func:`check_env_id` first: a string, no
``module:`` prefix, and already in gymnasium's registry (with the ``mjpath/`` ids
registered by importing :mod:`sim.envs`, which is this package's own code). Only
then does :func:`make_env` or :func:`make_vec_env` call gymnasium.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym

#: the longest id quoted back in an error message
_SHOWN = 80


class EnvIdError(ValueError):
    """An env id that is not a registered gymnasium id (the message names the field)."""


def registered_ids() -> list[str]:
    """Every id gymnasium can make here, the ``mjpath/`` ones included, sorted."""
    _register_mjpath()
    return sorted(gym.registry)


def check_env_id(env_id: Any, field: str = "env_id") -> str:
    """``env_id`` when it is a registered id that names no module; else EnvIdError.

    Args:
        env_id: the value read from a file or a command line.
        field: where it came from, e.g. ``"run/checkpoint.safetensors: env_id"``; the
            message starts with it.
    """
    if not isinstance(env_id, str):
        raise EnvIdError(f"{field}: expected an env id string, got {type(env_id).__name__}")
    shown = repr(env_id if len(env_id) <= _SHOWN else env_id[:_SHOWN] + "...")
    if ":" in env_id:
        raise EnvIdError(
            f"{field} = {shown}: an id with a 'module:' prefix is refused (gymnasium would "
            "import that module); give a registered id such as mjpath/UavGrid-D4-v0"
        )
    _register_mjpath()
    if env_id not in gym.registry:
        mjpath = ", ".join(i for i in sorted(gym.registry) if i.startswith("mjpath/"))
        raise EnvIdError(f"{field} = {shown} is not a registered env id (mjpath's: {mjpath})")
    return env_id


def make_env(
    env_id: str, env_kwargs: Mapping[str, Any] | None = None, *, field: str = "env_id"
) -> gym.Env:
    """``gymnasium.make(env_id, **env_kwargs)`` once :func:`check_env_id` accepts the id."""
    return gym.make(
        check_env_id(env_id, field), **check_env_kwargs(env_kwargs, f"env_kwargs of {field}")
    )


def make_vec_env(
    env_id: str,
    num_envs: int,
    env_kwargs: Mapping[str, Any] | None = None,
    *,
    field: str = "env_id",
    mode: str = "vector_entry_point",
    **vec_kwargs: Any,
) -> gym.vector.VectorEnv:
    """``gymnasium.make_vec`` of a checked id: its batched ``vector_entry_point``, or
    ``mode="sync"`` (``SyncVectorEnv``, any id).

    ``vec_kwargs`` are ``make_vec``'s own (``vector_kwargs``, or the vector entry point's
    ``autoreset_mode``); ``env_kwargs`` go to the env.
    """
    return gym.make_vec(
        check_env_id(env_id, field),
        num_envs,
        vectorization_mode=mode,
        **vec_kwargs,
        **check_env_kwargs(env_kwargs, f"env_kwargs of {field}"),
    )


def check_env_kwargs(env_kwargs: Any, field: str = "env_kwargs") -> dict[str, Any]:
    """``env_kwargs`` as a dict when it is an object with string keys (None: ``{}``);
    else EnvIdError naming ``field``. Each env validates the values itself."""
    if env_kwargs is None:
        return {}
    if not isinstance(env_kwargs, Mapping) or not all(isinstance(k, str) for k in env_kwargs):
        raise EnvIdError(f"{field}: expected an object with string keys")
    return dict(env_kwargs)


def _register_mjpath() -> None:
    """Register the ``mjpath/`` ids (importing our own envs module; idempotent)."""
    import sim.envs  # noqa: F401
